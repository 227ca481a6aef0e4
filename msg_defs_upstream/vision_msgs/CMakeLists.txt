# vision_msgs 4.1.1 (ros-perception/vision_msgs, tag 4.1.1, commit e77fa2d), built by tools/setup_env.sh only when
# no vision_msgs is installed. The msg/ files and package.xml are upstream's, byte for byte, so the type hashes
# match a real ROS graph. Left out from upstream's CMakeLists: the C++ helper header create_aabb.hpp, the gtest
# and the linter tests (nothing here uses them; they change no interface).
cmake_minimum_required(VERSION 3.5)
project(vision_msgs)

find_package(ament_cmake REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(rosidl_default_generators REQUIRED)

set(msg_files
  msg/BoundingBox2D.msg
  msg/BoundingBox2DArray.msg
  msg/BoundingBox3D.msg
  msg/BoundingBox3DArray.msg
  msg/Classification.msg
  msg/Detection2DArray.msg
  msg/Detection2D.msg
  msg/Detection3DArray.msg
  msg/Detection3D.msg
  msg/LabelInfo.msg
  msg/ObjectHypothesis.msg
  msg/ObjectHypothesisWithPose.msg
  msg/VisionClass.msg
  msg/Point2D.msg
  msg/Pose2D.msg
  msg/VisionInfo.msg
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
