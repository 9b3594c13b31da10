cmake_minimum_required(VERSION 3.8)
project(racoon_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ServicerState.msg"
  "msg/TargetState.msg"
  "msg/JointCommand.msg"
  "msg/Telecommand.msg"
  "msg/TelecommandAck.msg"
  "msg/Telemetry.msg"
  "msg/MissionStatus.msg"
  "msg/ControllerStatus.msg"
  "msg/LinkStatus.msg"
  "msg/CollisionStatus.msg"
  "msg/GripperState.msg"
  "msg/ContactSensing.msg"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
