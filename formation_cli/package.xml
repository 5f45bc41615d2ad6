<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A colcon package (build type ament_cargo: colcon-ros-cargo + cargo-ament-build); tools/setup_colcon.sh
     builds it into .ros/install/formation_cli, executables in lib/formation_cli/ where `ros2 run` looks. -->
<package format="3">
  <name>formation_cli</name>
  <version>0.1.0</version>
  <description>The formation command line (executable formation): design checks, per-agent parameters, the centralized reference simulation and plots.</description>
  <maintainer email="formation@example.com">Formation team</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
