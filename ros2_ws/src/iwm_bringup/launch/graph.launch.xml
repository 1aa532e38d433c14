<!-- The graph as the README's separate terminals start it, for a real Jazzy install:
       ros2 launch iwm_bringup graph.launch.xml duration:=30.0 controller:=hybrid bag:=bags/run
     (here, with no ros2 CLI, scripts/graph does the same). The run ends with the plant
     (on_exit: the others are stopped, the recorder closing its bag); then score the bag
     as the README says (ros2 run iwm_core score bags/run, with its segment and timing options). -->
<launch>
  <arg name="duration" default="30.0" description="sim seconds the plant runs (s)"/>
  <arg name="controller" default="hybrid" description="the controller's law (controller_node --help lists them)"/>
  <arg name="mode" default="realtime" description="realtime (steady-clock deadlines) or lockstep (deterministic)"/>
  <arg name="bag" default="bags/run" description="the bag folder the recorder creates (never overwritten)"/>
  <arg name="design" default="table3" description="the passive design: table3 (the paper's Table 5 setting) or table1"/>

  <node pkg="iwm_bag" exec="recorder" name="iwm_recorder" output="screen">
    <param name="output" value="$(var bag)"/>
  </node>
  <node pkg="iwm_road" exec="road_node" name="iwm_road" output="screen">
    <param from="$(find-pkg-share iwm_road)/config/road.yaml"/>
  </node>
  <node pkg="iwm_controller" exec="controller_node" name="iwm_controller" output="screen">
    <param from="$(find-pkg-share iwm_controller)/config/controller.yaml"/>
    <param name="design" value="$(var design)"/>
    <param name="controller" value="$(var controller)"/>
  </node>
  <node pkg="iwm_plant" exec="plant_node" name="iwm_plant" output="screen" on_exit="shutdown">
    <param from="$(find-pkg-share iwm_plant)/config/plant.yaml"/>
    <param name="duration" value="$(var duration)"/>
    <param name="wait_subscribers" value="1"/>
    <param name="design" value="$(var design)"/>
    <param name="mode" value="$(var mode)"/>
  </node>
</launch>
