cmake_minimum_required(VERSION 3.8)
project(zone_group_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ImageBox.msg"
  "msg/GroundPoint.msg"
  "msg/Pedestrian.msg"
  "msg/PedestrianArray.msg"
  "msg/Group.msg"
  "msg/GroupArray.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
