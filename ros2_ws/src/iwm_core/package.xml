<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iwm_core</name>
  <version>0.1.0</version>
  <description>Pure IWM-suspension science (SRM radial force, 3-DOF/5-DOF models, ISO 8608 roads, fixed-step integrator, metrics, control laws, optimisers; imports no rclpy) and the offline commands simulate, optimize, tune, sweep, ceiling and table5.</description>
  <maintainer email="iwm.suspension.team@gmail.com">IWM suspension team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
    <!-- imported, but with no rosdep key: installed from PyPI (requirements.lock) -->
    <pip_requirements>pymoo distributed pyarrow</pip_requirements>
  </export>
</package>
