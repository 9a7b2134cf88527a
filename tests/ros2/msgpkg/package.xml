<?xml version="1.0"?>
<package format="3">
  <name>ribbon_actuator</name>
  <version>0.1.0</version>
  <description>Messages of the ribbon_actuator simulated soft actuator (SnapEvent, RibbonState).</description>
  <maintainer email="maintainers@ribbon-actuator.example.org">ribbon-actuator</maintainer>
  <license>MIT OR Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
