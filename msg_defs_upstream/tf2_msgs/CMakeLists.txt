# tf2_msgs 0.36.x (ros2/geometry2, branch jazzy, commit 646342c), built by tools/setup_env.sh only when no tf2_msgs
# is installed. The msg/, srv/, action/ files and package.xml are upstream's, byte for byte, so the type hashes match
# a real ROS graph. Left out from upstream's CMakeLists: the compiler warning flags and the linter tests.
cmake_minimum_required(VERSION 3.5)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  "action/LookupTransform.action"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

install(
  FILES tfmessage_bridge_mapping_rule.yaml
  DESTINATION share/${PROJECT_NAME}
)

ament_package()
