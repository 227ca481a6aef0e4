"""``zone-group demo --cameras 2``: the synthetic street from two cameras, two namespaced pipelines, one fusion.

1. the scene as in the one-camera demo (camera 1, ``out/scene``, reused when there), and its view from a second
   camera on the vehicle's right, turned 45 degrees right (``datasets.synth_view.RIGHT_CAMERA``; ``out/scene_cam2``);
2. one bag (``out/cameras_bag``) with each camera's topics under its namespace (``/cam1/camera/image_raw/...``,
   header frame ids ``cam1_optical`` / ``cam2_optical``) and both mountings on ``/tf_static`` (transient-local):
   ``base_link`` on the ground below camera 1, x forward, y left, z up;
3. per camera a detector, grouping and tracker node in its namespace (``-r __ns:=/camN``, every topic parameter
   under the namespace, so that it works whether the nodes' default topics are absolute or relative), the
   ``fusion_node``, the recorder and the player;
4. scores the fused output against the scene's truth (``evaluation.fusion``): ``birds_eye.png`` and the ``fused``
   block of ``summary.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ZoneGroupError

CAMERAS = ('/cam1', '/cam2')
VEHICLE_FRAME = 'base_link'
#: What the recorder keeps: the fused groups and each pipeline's.
RECORD = ('/pedestrian_groups_fused', '/cam1/pedestrian_groups', '/cam2/pedestrian_groups')


def camera_poses() -> dict[str, Any]:
    """Camera namespace -> (ViewPose in the scene's world, transform base_link <- its optical frame)."""
    from zone_group_ros.datasets.synth_view import RIGHT_CAMERA, ViewPose
    from zone_group_ros.geometry.transform import optical_transform

    out = {}
    for ns, pose in zip(CAMERAS, (ViewPose(), RIGHT_CAMERA), strict=True):
        # world (X right, Z forward) -> base_link (x forward = Z, y left = -X); a right yaw is a negative one
        out[ns] = (pose, optical_transform(VEHICLE_FRAME, f'{ns[1:]}_optical', pose.z, -pose.x, 1.5,
                                           -math.radians(pose.yaw_deg)))
    return out


def build_bag(scenes: dict[str, Path], labels: dict[str, Any], out: Path) -> None:
    """Convert each camera's sequence, then write them into one bag under their namespaces with /tf_static."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability

    from zone_group_ros.bags.convert import convert_sequence
    from zone_group_ros.bags.reader import BagReader
    from zone_group_ros.bags.typestore import make_typestore
    from zone_group_ros.bags.writer import INFINITE, BagWriter
    from zone_group_ros.datasets.mot import open_mot_sequence

    parts = {}
    for ns, scene in scenes.items():
        part = out.with_name(f'{out.name}.{ns[1:]}')
        shutil.rmtree(part, ignore_errors=True)
        convert_sequence(open_mot_sequence(scene), part, labels=labels[ns], frame_id=f'{ns[1:]}_optical',
                         progress=False)
        parts[ns] = part
    store = make_typestore()
    T = store.types
    static = Qos(QosHistory.KEEP_LAST, 100, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, INFINITE,
                 INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)
    transforms = []
    for _, t in camera_poses().values():
        q = t.rotation.as_quat()
        transforms.append(T['geometry_msgs/msg/TransformStamped'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0),
                                            frame_id=t.parent), child_frame_id=t.child,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](x=float(t.translation[0]), y=float(t.translation[1]),
                                                           z=float(t.translation[2])),
                rotation=T['geometry_msgs/msg/Quaternion'](x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                           w=float(q[3])))))
    with BagWriter(out, typestore=store) as bag:
        bag.add_topic('/tf_static', 'tf2_msgs/msg/TFMessage', qos=[static])
        bag.write_message('/tf_static', 0, T['tf2_msgs/msg/TFMessage'](transforms=transforms))
        for ns, part in parts.items():
            with BagReader(part) as reader:
                for info in reader.topics.values():
                    bag.add_topic(f'{ns}{info.name}', info.msgtype)
                for message in reader.messages():
                    bag.write(f'{ns}{message.topic}', message.timestamp, message.data)
    for part in parts.values():
        shutil.rmtree(part, ignore_errors=True)


def camera_params(config: Path, ns: str, detector: str, method: str | None) -> dict[str, Any]:
    """The parameter sections of one camera's nodes, keyed by their namespaced names, topics under ``ns``."""
    import yaml

    data = yaml.safe_load(config.read_text()) or {}
    topics: dict[str, dict[str, str | None]] = {
        'detector_node': {'image_topic': '/camera/image_raw', 'output_topic': '/pedestrians',
                          'ground_truth_topic': '/ground_truth/pedestrians',
                          'pedestrians_topic': '/public_detections/pedestrians', 'backend': None},
        'grouping_node': {'input_topic': '/pedestrians', 'output_topic': '/keyframe_groups',
                          'pedestrians_output_topic': '/tracked_pedestrians', 'camera_info_topic': '/camera/camera_info'},
        'tracker_node': {'image_topic': '/camera/image_raw', 'keyframe_groups_topic': '/keyframe_groups',
                         'pedestrians_topic': '/pedestrians', 'output_topic': '/pedestrian_groups',
                         'camera_info_topic': '/camera/camera_info'},
    }
    out: dict[str, Any] = {}
    for node, names in topics.items():
        section = next((data[k] for k in (f'/**/{node}', f'/{node}', node) if k in data), None) or {}
        values = dict(section.get('ros__parameters', {}))
        values.update({k: f'{ns}{v}' for k, v in names.items() if v is not None})
        if node == 'detector_node':
            values['backend'] = detector
        else:
            values['vehicle_frame'] = VEHICLE_FRAME  # the mounting from /tf_static
        if node == 'grouping_node' and method:
            values['method'] = method
        out[f'{ns}/{node}'] = {'ros__parameters': values}
    return out


NODES = ('detector_node', 'grouping_node', 'tracker_node')


def _wait(node: Any, cond: Any, timeout: float, what: str, pipe: Any) -> None:
    import rclpy

    deadline = time.monotonic() + timeout
    while not cond():
        dead = pipe.dead()
        if dead:
            raise ZoneGroupError(f'{", ".join(dead)} died:\n{pipe.tail(dead[0])}')
        if time.monotonic() > deadline:
            raise ZoneGroupError(f'{what} within {timeout} s (logs in {pipe.log_dir})')
        rclpy.spin_once(node, timeout_sec=0.2)


def run_pipelines(bag: Path, params: Path, record: Path, log_dir: Path, rate: float, frames: int) -> dict[str, Any]:
    """Start both pipelines, the fusion node and the recorder, play the bag, drain, stop; the message counts."""
    import rclpy
    from zone_group_msgs.msg import GroupArray

    from zone_group_ros.ros.tools.launcher import Pipeline, _venv_command

    pipe = Pipeline(argparse.Namespace(log_dir=log_dir))
    rclpy.init()
    node = rclpy.create_node('demo_cameras_monitor')
    fused: list[float] = []
    node.create_subscription(GroupArray, '/pedestrian_groups_fused', lambda m: fused.append(time.monotonic()), 100)
    names = [(n, ns) for ns in CAMERAS for n in NODES] + [('fusion_node', '/')]
    try:
        for ns in CAMERAS:
            for n in NODES:
                pipe.start(f'{ns[1:]}_{n}', _venv_command(n) + ['--ros-args', '-r', f'__ns:={ns}',
                                                                 '--params-file', str(params)])
        # a replay: the two pipelines' outputs may lag each other by seconds on a loaded machine; wait for both
        pipe.start('fusion_node', _venv_command('fusion_node') + [
            '--ros-args', '-p', f'vehicle_frame:={VEHICLE_FRAME}', '-p', 'max_wait:=10.0', '-p', 'camera_timeout:=20.0'])
        _wait(node, lambda: set(names) <= set(node.get_node_names_and_namespaces()), 90.0,
              'the nodes did not all come up', pipe)
        pipe.start('recorder', [*_venv_command('zone-group'), 'record', '--out', str(record), '--topics', *RECORD])
        _wait(node, lambda: all(any(i.node_name == 'bag_recorder' for i in node.get_subscriptions_info_by_topic(t))
                                for t in RECORD), 60.0, 'the recorder did not subscribe', pipe)
        images = [f'{ns}/camera/image_raw/compressed' for ns in CAMERAS]
        pipe.start('player', [*_venv_command('zone-group'), 'play', str(bag), '--rate', str(rate),
                              '--wait-subscribers', '2', '--wait-topics', *images, '--wait-timeout', '60',
                              '--delay', '1.0'])
        player = pipe.procs['player']
        _wait(node, lambda: player.poll() is not None, 60.0 + 2.0 * frames / (10.0 * rate) + 60.0,
              'the bag was not played', pipe)
        if player.returncode != 0:
            raise ZoneGroupError(f'player exited with code {player.returncode}:\n{pipe.tail("player")}')
        pipe.stopping.add('player')
        # drained: every frame fused, or 10 s without a fused message
        _wait(node, lambda: len(fused) >= frames or time.monotonic() - (fused[-1] if fused else 0.0) > 10.0,
              120.0, 'the fusion did not drain', pipe)
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        procs = [f'{ns[1:]}_{n}' for ns in CAMERAS for n in NODES] + ['fusion_node']
        pipe.stop(['player'])
        pipe.stop(procs)
        pipe.stop(['recorder'], grace=20.0)
        node.destroy_node()
        rclpy.try_shutdown()
    died = [n for n in pipe.dead() if n != 'player']
    if died:
        raise ZoneGroupError(f'{", ".join(died)} died; logs in {log_dir}')
    return {'fused_messages': len(fused)}


def run(args: argparse.Namespace) -> int:
    """``zone-group demo --cameras 2``."""
    import yaml
    from tqdm import tqdm

    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.sequence import parse_size
    from zone_group_ros.datasets.synth import generate_sequence
    from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
    from zone_group_ros.datasets.synth_view import RIGHT_CAMERA, generate_view, view_scene
    from zone_group_ros.evaluation.fusion import fused_summary, write_birds_eye
    from zone_group_ros.settings.files import config_or_default

    size = parse_size(args.size)
    assert size is not None
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    cfg = SynthConfig(frames=args.frames, width=size[0], height=size[1], seed=args.seed)
    wanted = {'frames': cfg.frames, 'width': cfg.width, 'height': cfg.height, 'seed': cfg.seed}
    scenes = {'/cam1': out / 'scene', '/cam2': out / 'scene_cam2'}
    bag = out / 'cameras_bag'
    stamp_file = out / 'scene_cameras.json'
    if args.fresh or not stamp_file.is_file() or json.loads(stamp_file.read_text()) != wanted:
        for folder in (*scenes.values(), bag):
            shutil.rmtree(folder, ignore_errors=True)
        with tqdm(total=2 * cfg.frames, desc='synth 2 cameras', unit='frame', file=sys.stderr) as bar:
            generate_sequence(scenes['/cam1'], cfg, progress=bar.update)
            generate_view(scenes['/cam2'], cfg, RIGHT_CAMERA, progress=bar.update)
        stamp_file.write_text(json.dumps(wanted))
    labels = {ns: read_group_labels(folder / 'groups.csv') for ns, folder in scenes.items()}
    if not bag.exists():
        build_bag(scenes, labels, bag)
    params = out / 'params_cameras.yaml'
    config = config_or_default(args.config)
    sections: dict[str, Any] = {}
    for ns in CAMERAS:
        sections.update(camera_params(config, ns, args.detector, args.method))
    params.write_text(yaml.safe_dump(sections, sort_keys=False))
    record = out / 'fused_bag'
    shutil.rmtree(record, ignore_errors=True)
    t0 = time.monotonic()
    counts = run_pipelines(bag, params, record, out / 'logs_cameras', args.rate, cfg.frames)
    pipeline_s = round(time.monotonic() - t0, 1)
    scene = simulate(cfg)
    views = {'/cam1': scene, '/cam2': view_scene(scene, RIGHT_CAMERA)[0]}
    fused = fused_summary(record, views, {ns: t for ns, (_, t) in camera_poses().items()}, cfg.fps)
    write_birds_eye(record, views, out / 'birds_eye.png', cfg.fps)
    summary = {'cameras': list(CAMERAS), 'detector': args.detector, 'seed': args.seed, 'frames': cfg.frames,
               'fused': fused, **counts,
               'timings': {'pipeline_s': pipeline_s, 'total_s': round(time.monotonic() - started, 1)}}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary['fused'], indent=2))
    print(f'\nwrote {out}/birds_eye.png, summary.json', file=sys.stderr)
    return 0
