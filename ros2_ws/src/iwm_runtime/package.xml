<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iwm_runtime</name>
  <version>0.1.0</version>
  <description>What every node process of the graph shares besides its messages: parameters declared from one table, the run loop and its signals, process settings (SCHED_FIFO, CPU, GC), throttled logs, light entry points, the DDS environment and profile, the latched configuration.</description>
  <maintainer email="iwm.suspension.team@gmail.com">IWM suspension team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>iwm_core</exec_depend>
  <exec_depend>iwm_msgs_py</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
