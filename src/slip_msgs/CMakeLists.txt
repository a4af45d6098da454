cmake_minimum_required(VERSION 3.16)
project(slip_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ImuSample.msg"
  "msg/LegImu.msg"
  "msg/PressureArray.msg"
  "msg/SmartShoe.msg"
  "msg/GaitEvent.msg"
  "msg/SlipState.msg"
  "msg/ContactPatch.msg"
  "msg/RecoveryTarget.msg"
  "msg/AssistCommand.msg"
  "msg/RokadState.msg"
  "msg/GroundTruthSlip.msg"
  "msg/GroundTruthBody.msg"
  "msg/GroundTruthContact.msg"
  "srv/RokadRequest.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
