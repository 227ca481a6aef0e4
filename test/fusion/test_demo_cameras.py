"""The two-camera demo's pieces: each camera's parameters under its namespace, one bag with both cameras and
their mountings on /tf_static."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.bags.reader import BagReader
from zone_group_ros.cli.demo_cameras import build_bag, camera_params, camera_poses
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.synth import generate_sequence
from zone_group_ros.datasets.synth_scene import SynthConfig
from zone_group_ros.datasets.synth_view import RIGHT_CAMERA, generate_view
from zone_group_ros.settings.files import find_config


def test_camera_params_live_under_the_namespace() -> None:
    sections = camera_params(find_config('synthetic.yaml'), '/cam2', 'ground_truth', 'z-dbscan')
    assert sorted(sections) == ['/cam2/detector_node', '/cam2/grouping_node', '/cam2/tracker_node']
    det = sections['/cam2/detector_node']['ros__parameters']
    assert det['backend'] == 'ground_truth' and det['image_topic'] == '/cam2/camera/image_raw'
    assert det['ground_truth_topic'] == '/cam2/ground_truth/pedestrians' and 'vehicle_frame' not in det
    grouping = sections['/cam2/grouping_node']['ros__parameters']
    assert grouping['method'] == 'z-dbscan' and grouping['vehicle_frame'] == 'base_link'
    assert grouping['camera_info_topic'] == '/cam2/camera/camera_info' and grouping['camera_height'] == 1.5
    tracker = sections['/cam2/tracker_node']['ros__parameters']
    assert tracker['output_topic'] == '/cam2/pedestrian_groups'
    assert tracker['keyframe_groups_topic'] == '/cam2/keyframe_groups'


def test_one_bag_for_both_cameras(tmp_path: Path) -> None:
    cfg = SynthConfig(frames=3, width=320, height=180, seed=0)
    scenes = {'/cam1': tmp_path / 'scene', '/cam2': tmp_path / 'scene_cam2'}
    generate_sequence(scenes['/cam1'], cfg)
    generate_view(scenes['/cam2'], cfg, RIGHT_CAMERA)
    labels = {ns: read_group_labels(p / 'groups.csv') for ns, p in scenes.items()}
    build_bag(scenes, labels, tmp_path / 'bag')
    with BagReader(tmp_path / 'bag') as reader:
        topics = reader.topics
        assert {'/cam1/camera/image_raw/compressed', '/cam2/camera/camera_info', '/cam2/ground_truth/pedestrians',
                '/tf_static'} <= set(topics)
        assert topics['/cam1/camera/image_raw/compressed'].count == 3
        assert topics['/tf_static'].qos[0].durability.name == 'TRANSIENT_LOCAL'
        frames = {}
        for message in reader.messages(['/tf_static', '/cam2/camera/camera_info']):
            msg = reader.deserialize(message)
            if message.topic == '/tf_static':
                tf = {t.child_frame_id: t for t in msg.transforms}  # type: ignore[attr-defined]
            else:
                frames[msg.header.frame_id] = True  # type: ignore[attr-defined]
    assert frames == {'cam2_optical': True}
    poses = camera_poses()
    assert sorted(tf) == ['cam1_optical', 'cam2_optical']
    t2 = tf['cam2_optical'].transform
    assert (t2.translation.x, t2.translation.y, t2.translation.z) == pytest.approx(
        tuple(poses['/cam2'][1].translation))
    assert tf['cam2_optical'].header.frame_id == 'base_link'
