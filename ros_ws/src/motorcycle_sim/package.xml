<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>motorcycle_sim</name>
  <version>0.1.0</version>
  <description>Reference engine (engine_sim) and longitudinal motorcycle (vehicle_sim) models that close the loop around chain_drive's coupled mode; ROS-free physics in motorcycle_sim.engine and motorcycle_sim.vehicle.</description>
  <maintainer email="maintainers@chain-drive.org">chain_drive maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>chain_drive</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>chain_model_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>
  <!-- Dask (dask, distributed), for sweeps and folders of bags only, is pip-installed (see README). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>ament_index_python</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
