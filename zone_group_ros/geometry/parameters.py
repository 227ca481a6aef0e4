"""The ground-position parameters of the grouping and tracker nodes (ROS-free, so that
``GroupingParams.from_yaml`` can tell them from grouping parameters): one spec, the single source of their
defaults, descriptions, ranges and checks (:mod:`zone_group_ros.settings.spec`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from zone_group_ros.settings.spec import ParamSpec, ParamTable, validate

#: Declared by :class:`~zone_group_ros.ros.ground.GroundFiller` on its node.
GROUND_PARAMETERS = ParamTable((
    ParamSpec('camera_info_topic', 'camera/camera_info', 'sensor_msgs/CameraInfo of the camera (K / P), subscribed '
              'best-effort; without a valid one ground positions are marked invalid; read at start-up',
              read_only=True),
    ParamSpec('camera_height', 1.65, 'camera height above the ground, metres, in (0, 100]',
              minimum=0.0, exclusive_minimum=True, maximum=100.0),
    ParamSpec('camera_pitch', 0.0, 'camera pitch, degrees (positive: looking down), within +-60 (exclusive)',
              minimum=-60.0, maximum=60.0, exclusive_minimum=True, exclusive_maximum=True),
    ParamSpec('camera_roll', 0.0, 'camera roll about the optical axis, degrees, within +-60 (exclusive)',
              minimum=-60.0, maximum=60.0, exclusive_minimum=True, exclusive_maximum=True),
    ParamSpec('auto_calibrate', False, 'estimate camera height and pitch from the pedestrian boxes seen (Hoiem et '
              'al. 2006; needs 50 boxes, refreshed every 20 messages; the given mounting is used until then; the '
              'grouping node only, which sees the pedestrians: the tracker node keeps the given mounting)'),
    ParamSpec('person_height', 1.70, 'prior mean height of a pedestrian box, metres, > 0 (with a known mounting it '
              'is re-measured on the pedestrians nearer than 10 m)', minimum=0.0, exclusive_minimum=True),
    ParamSpec('ground_sigma_deg', 0.5, 'how far the ground may be from the plane of the mounting, as a ray-angle '
              'error, degrees, >= 0 (weights the foot-line cue against the box-height cue; 0: exactly flat)',
              minimum=0.0),
    ParamSpec('height_cue', True, 'fuse the box-height cue (person_height prior) with the foot line; false: foot '
              'line only (exact on a flat ground with a known mounting, e.g. the synthetic scene)'),
    ParamSpec('ground_frame_id', '', "frame of the ground positions while the mounting comes from the camera_* "
              "parameters (no transform vehicle_frame <- camera on TF): '' = the camera's optical frame "
              "(header.frame_id); a name (e.g. camera_ground) = a frame on the ground right below the camera, x "
              "forward along its view, y left, z up (not the vehicle's base_footprint)"),
    ParamSpec('vehicle_frame', 'base_link', "vehicle frame whose z = 0 plane is the ground (REP 103: x forward, y "
              "left, z up): the camera's height, pitch, roll and pose on the vehicle come from the transform "
              "vehicle_frame <- the camera's frame_id on /tf_static or /tf, and the ground positions are published "
              "in it; until that transform arrives the camera_* parameters are used, with a warning; '' = never "
              "use TF; read at start-up", read_only=True),
))


def validate_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """The ground parameters checked and converted (:func:`zone_group_ros.settings.spec.validate`).

    Raises
    ------
    ConfigError
        Naming the first bad ground parameter: ``camera_height must be in (0, 100], got 0``.
    """
    return validate(GROUND_PARAMETERS, values)
