cmake_minimum_required(VERSION 3.8)
project(formation_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AgentPose.msg"
  "msg/AgentStatus.msg"
  "msg/AgentState.msg"
  "msg/FormationDesign.msg"
  "msg/FormationState.msg"
  "msg/ManeuverGoal.msg"
  "msg/ManeuverState.msg"
  "msg/ManeuverWaypoint.msg"
  "msg/Mission.msg"
  "msg/Obstacle.msg"
  "msg/ObstacleArray.msg"
  "msg/PlannerStatus.msg"
  "msg/PlatformCommand.msg"
  "msg/RelativeState.msg"
  "msg/RelativeStates.msg"
  "msg/SweepMessage.msg"
  "action/Maneuver.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces action_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()
