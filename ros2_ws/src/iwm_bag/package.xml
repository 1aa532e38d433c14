<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iwm_bag</name>
  <version>0.1.0</version>
  <description>Bags: the MCAP recorder of the graph (gap checks, crash-safe writing, the live feed), replay like ros2 bag play, the Foxglove live view, and the offline bag tools without rclpy (read, write, timing, recovery, metadata checks) with the commands score and recover.</description>
  <maintainer email="iwm.suspension.team@gmail.com">IWM suspension team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>iwm_core</exec_depend>
  <exec_depend>iwm_msgs_py</exec_depend>
  <exec_depend>iwm_runtime</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-websockets</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
    <!-- imported, but with no rosdep key: installed from PyPI (requirements.lock) -->
    <pip_requirements>mcap rosbags foxglove-sdk</pip_requirements>
  </export>
</package>
