"""Camera geometry (ROS-free): pinhole model + mounting, ground positions of boxes, self-calibration."""

from zone_group_ros.geometry.calibrate import Calibration, self_calibrate
from zone_group_ros.geometry.camera import CameraModel, Mounting, camera_from_kitti, mounting_from_degrees
from zone_group_ros.geometry.ground import (
           CueModel,
           GroundEstimate,
           GroundVelocity,
           box_ground,
           group_ground,
           locate_boxes,
)

__all__ = ['Calibration', 'CameraModel', 'CueModel', 'GroundEstimate', 'GroundVelocity', 'Mounting', 'box_ground',
           'camera_from_kitti', 'group_ground', 'locate_boxes', 'mounting_from_degrees', 'self_calibrate']
