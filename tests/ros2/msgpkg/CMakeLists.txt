# The node's own messages (msg/*.msg) as a ROS 2 interface package, so that rclpy can import
# ribbon_actuator.msg.SnapEvent and RibbonState. Built by tests/ros2/build-msgs with the
# rosidl generators installed from the Python package index (no ROS installation).
cmake_minimum_required(VERSION 3.16)
project(ribbon_actuator)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

# The wheels were built under /opt/python/...: their exported Python type-support target
# names include directories that do not exist here. Point them at this interpreter's.
foreach(target builtin_interfaces::builtin_interfaces__rosidl_generator_py)
  if(TARGET ${target})
    set_target_properties(${target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${RIBBON_PYTHON_INCLUDE};${RIBBON_NUMPY_INCLUDE}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SnapEvent.msg"
  "msg/RibbonState.msg"
  DEPENDENCIES builtin_interfaces)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
