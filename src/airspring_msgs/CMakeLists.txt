cmake_minimum_required(VERSION 3.8)
project(airspring_msgs)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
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

set(srv_files
  "srv/OperatorRequest.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES std_msgs
)

# The one rclpy helper (QoS and parameter specs of airspring_core as rclpy objects, node main):
# installed here because every ROS package of airspring already depends on this one.
ament_python_install_module(python/airspring_ros.py)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
