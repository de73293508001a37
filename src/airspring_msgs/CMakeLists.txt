cmake_minimum_required(VERSION 3.8)
project(airspring_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

set(msg_files
  "msg/DisplacementCommand.msg"
  "msg/ReactionMeasurement.msg"
  "msg/PressureSetpoint.msg"
  "msg/PressureMeasurement.msg"
  "msg/TestStatus.msg"
  "msg/LimitEvent.msg"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
