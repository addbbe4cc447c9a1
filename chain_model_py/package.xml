<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>chain_model_py</name>
  <version>0.1.0</version>
  <description>Phenomenological efficiency and tension model of a roller-chain final drive (pure Python, no ROS at run time).</description>
  <maintainer email="maintainers@chain-drive.org">chain_drive maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- chain-model fit and map only -->
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pythonfmu, for chain-model fmu only, is pip-installed (see README); the FMU's C entry points need a C compiler. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
