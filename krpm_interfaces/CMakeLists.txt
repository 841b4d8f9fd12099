cmake_minimum_required(VERSION 3.20)
# C and C++ (the default languages) are needed: the generators build
# typesupport libraries and the Python C extension.
project(krpm_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(shape_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Status.msg"
  "msg/CollisionObject.msg"
  "srv/MoveTo.srv"
  "srv/ResetJoints.srv"
  "action/MoveTo.action"
  DEPENDENCIES std_msgs geometry_msgs trajectory_msgs shape_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
