"""Every zone_group_msgs type crosses Fast DDS between two separate processes with all fields intact.

The publisher and the echoer are the installed ``zone-group topic pub`` / ``topic echo`` console scripts, each
in its own process, on a private ROS_DOMAIN_ID.
"""

from __future__ import annotations

import json

import pytest
from conftest import VENV_BIN, Processes, ros_env

HEADER = {'stamp': {'sec': 1700000123, 'nanosec': 456000000}, 'frame_id': 'camera_optical'}
BOX = {'x': 10.5, 'y': 20.25, 'width': 30.0, 'height': 75.5}
GROUND = {'valid': True, 'position': {'x': -1.25, 'y': 1.65, 'z': 12.5}, 'sigma_range': 0.75, 'sigma_lateral': 0.125,
          'velocity_valid': True, 'velocity': {'x': 0.5, 'y': 0.0, 'z': -1.5}}
PEDESTRIAN = {'id': 42, 'box': BOX, 'score': 0.75, 'class_name': 'person', 'visibility': 0.5, 'track_id': 7,
              'velocity_x': 3.5, 'velocity_y': -0.25, 'ground': GROUND, 'predicted': True, 'missed_keyframes': 2}
GROUP = {'id': 18446744073709551615, 'box': BOX, 'member_ids': [3, -1, 9000000000], 'predicted_member_ids': [-1],
         'zone': 2, 'source': 2, 'age_frames': 17, 'coasted_frames': 3, 'age_sec': 1.7, 'velocity_x': -12.5,
         'velocity_y': 3.25, 'ground': GROUND, 'extent_radius': 1.5, 'source_cameras': ['/cam1', '/cam2'],
         'source_group_ids': [4, 18446744073709551615]}

CASES = {
    'zone_group_msgs/msg/ImageBox': BOX,
    'zone_group_msgs/msg/GroundPoint': GROUND,
    'zone_group_msgs/msg/Pedestrian': PEDESTRIAN,
    'zone_group_msgs/msg/PedestrianArray': {'header': HEADER, 'image_width': 1920, 'image_height': 1080,
                                            'pedestrians': [PEDESTRIAN, {**PEDESTRIAN, 'id': 43}],
                                            'ground_frame_id': 'camera_optical'},
    'zone_group_msgs/msg/Group': GROUP,
    'zone_group_msgs/msg/GroupArray': {'header': HEADER, 'method': 'z-dbscan', 'keyframe': True, 'state': 2,
                                       'keyframe_age_sec': 0.25,
                                       'image_width': 1242, 'image_height': 375,
                                       'groups': [GROUP, {**GROUP, 'id': 1, 'source': 0, 'member_ids': []}],
                                       'lost_group_ids': [5, 6], 'persistent_ids': True,
                                       'ground_frame_id': 'base_footprint'},
}


@pytest.mark.parametrize('offset,type_name', list(enumerate(CASES)))
def test_roundtrip_over_dds(processes: Processes, offset: int, type_name: str) -> None:
    env = ros_env(100 + offset)  # 100-105
    topic = '/roundtrip'
    echo = processes.start([str(VENV_BIN / 'zone-group'), 'topic', 'echo', topic, type_name, '--count', '1',
                            '--timeout', '60'], env)
    values = json.dumps(CASES[type_name])
    pub = processes.start([str(VENV_BIN / 'zone-group'), 'topic', 'pub', topic, type_name, values,
                           '--wait-subscribers', '1', '--wait-timeout', '60'], env)
    out, err = echo.communicate(timeout=90)
    assert echo.returncode == 0, err
    pub.communicate(timeout=30)
    assert pub.returncode == 0
    received = json.loads(out.strip().splitlines()[-1])
    assert _close(received, CASES[type_name])


def _close(got: object, want: object) -> bool:
    """Equal, with float32 fields compared at float32 precision."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and set(got) == set(want), (got, want)
        return all(_close(got[k], want[k]) for k in want)
    if isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), (got, want)
        return all(_close(g, w) for g, w in zip(got, want))
    if isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-6), (got, want)
        return True
    assert got == want, (got, want)
    return True


def test_best_effort_echo_hears_a_best_effort_publisher(processes: Processes) -> None:
    # A camera driver publishes best effort; a reliable echo would not match it (incompatible QoS).
    env = ros_env(106)
    values = json.dumps(CASES['zone_group_msgs/msg/ImageBox'])
    echo = processes.start([str(VENV_BIN / 'zone-group'), 'topic', 'echo', '/be', 'zone_group_msgs/msg/ImageBox',
                            '--qos', 'best_effort', '--count', '1', '--timeout', '60'], env)
    processes.start([str(VENV_BIN / 'zone-group'), 'topic', 'pub', '/be', 'zone_group_msgs/msg/ImageBox', values,
                     '--qos', 'best_effort', '--count', '20', '--rate', '5', '--wait-timeout', '60'], env)
    out, err = echo.communicate(timeout=90)
    assert echo.returncode == 0, err
    assert _close(json.loads(out.strip().splitlines()[-1]), CASES['zone_group_msgs/msg/ImageBox'])
