<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A colcon package (build type ament_cargo: colcon-ros-cargo + cargo-ament-build); tools/setup_colcon.sh
     builds it into .ros/install/agent_node, executables in lib/agent_node/ where `ros2 run` looks. -->
<package format="3">
  <name>agent_node</name>
  <version>0.1.0</version>
  <description>One follower of the formation as a ROS 2 node (executable agent_node): its neighbours' relative measurements and sweep inputs in, cmd_vel out.</description>
  <maintainer email="formation@example.com">Formation team</maintainer>
  <license>Apache-2.0</license>

  <depend>formation_msgs</depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
