<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iwm_plant</name>
  <version>0.1.0</version>
  <description>Plant node (IWM-suspension and SRM air-gap dynamics at 1 kHz on steady-clock deadlines, or lockstep).</description>
  <maintainer email="iwm.suspension.team@gmail.com">IWM suspension team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>iwm_core</exec_depend>
  <exec_depend>iwm_msgs_py</exec_depend>
  <exec_depend>iwm_runtime</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
