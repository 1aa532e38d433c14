<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iwm_bringup</name>
  <version>0.1.0</version>
  <description>The whole graph started together: the launch file (ros2 launch iwm_bringup graph.launch.xml) and the in-process pytest harness (iwm_bringup.harness.InProcessGraph).</description>
  <maintainer email="iwm.suspension.team@gmail.com">IWM suspension team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>iwm_core</exec_depend>
  <exec_depend>iwm_plant</exec_depend>
  <exec_depend>iwm_road</exec_depend>
  <exec_depend>iwm_controller</exec_depend>
  <exec_depend>iwm_bag</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
