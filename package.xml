<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>zone_group_ros</name>
  <version>0.1.0</version>
  <description>
    Pedestrian group detection and tracking for vehicles: zone-based clustering (Z-KMeans, Z-DBSCAN;
    Chen, Banitaan and Maleki, IEEE Access 2023) of detected pedestrians, CSRT tracking of the groups
    between detection keyframes, and dataset bag tools.
  </description>
  <maintainer email="maintainers@zone-group-ros.dev">zone_group_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rosgraph_msgs</depend>
  <depend>zone_group_msgs</depend>
  <depend>vision_msgs</depend>
  <depend>tf2_msgs</depend>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Not in rosdep's base keys: install with pip (see requirements.txt). -->
  <!-- rosbags, mcap, onnxruntime, opencv-contrib-python-headless (for CSRT) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
