"""The ground-position parameters of the grouping and tracker nodes (ROS-free, so that
``GroupingParams.from_yaml`` can tell them from grouping parameters): names, defaults, descriptions, checks."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from zone_group_ros.errors import ConfigError

#: name -> (default, description); declared by :class:`GroundFiller` on its node.
PARAMETERS: dict[str, tuple[Any, str]] = {
    'camera_info_topic': ('/camera/camera_info', 'sensor_msgs/CameraInfo of the camera (K / P), subscribed '
                          'best-effort; without a valid one ground positions are marked invalid; read at start-up'),
    'camera_height': (1.65, 'camera height above the ground, metres, in (0, 100]'),
    'camera_pitch': (0.0, 'camera pitch, degrees (positive: looking down), within +-60'),
    'camera_roll': (0.0, 'camera roll about the optical axis, degrees, within +-60'),
    'auto_calibrate': (False, 'estimate camera height and pitch from the pedestrian boxes seen (Hoiem et al. 2006; '
                       'needs 50 boxes, refreshed every 20 messages; the given mounting is used until then; the grouping node only, '
                       'which sees the pedestrians: the tracker node keeps the given mounting)'),
    'person_height': (1.70, 'prior mean height of a pedestrian box, metres, > 0 (with a known mounting it is '
                      're-measured on the pedestrians nearer than 10 m)'),
    'ground_sigma_deg': (0.5, 'how far the ground may be from the plane of the mounting, as a ray-angle error, '
                         'degrees, >= 0 (weights the foot-line cue against the box-height cue; 0: exactly flat)'),
    'height_cue': (True, 'fuse the box-height cue (person_height prior) with the foot line; false: foot line only '
                   '(exact on a flat ground with a known mounting, e.g. the synthetic scene)'),
    'ground_frame_id': ('', "frame of the ground positions: '' = the camera's optical frame (header.frame_id); "
                        'a name = a base_footprint-style frame below the camera (x forward, y left, z up)'),
}


def validate_values(values: Mapping[str, Any]) -> None:
    """Raise ConfigError naming the first bad ground parameter."""
    for name in ('camera_height', 'camera_pitch', 'camera_roll', 'person_height', 'ground_sigma_deg'):
        v = values[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f'{name} must be a finite number, got {v!r}')
    if not 0.0 < values['camera_height'] <= 100.0:
        raise ConfigError(f"camera_height must be in (0, 100] m, got {values['camera_height']}")
    for name in ('camera_pitch', 'camera_roll'):
        if abs(values[name]) >= 60.0:
            raise ConfigError(f'{name} must be within +-60 degrees, got {values[name]}')
    if values['person_height'] <= 0:
        raise ConfigError(f"person_height must be > 0 m, got {values['person_height']}")
    if values['ground_sigma_deg'] < 0:
        raise ConfigError(f"ground_sigma_deg must be >= 0, got {values['ground_sigma_deg']}")
    for name in ('auto_calibrate', 'height_cue'):
        if not isinstance(values[name], bool):
            raise ConfigError(f'{name} must be a boolean, got {values[name]!r}')
