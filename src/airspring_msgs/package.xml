<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>airspring_msgs</name>
  <version>0.1.0</version>
  <description>Interfaces of the airspring pseudo-dynamic test loop: displacement commands, measured
    reactions, pressure setpoints and measurements, test status and limit events; and the
    airspring_ros helper module that turns the core's QoS and parameter specs into rclpy objects.</description>
  <maintainer email="maintainers@airspring.dev">airspring maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>

  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <!-- for the airspring_ros helper module -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
