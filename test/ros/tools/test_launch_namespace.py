"""Two ``zone-group launch --namespace`` runs side by side in one ROS domain, one camera each, without cross-talk.

Each launch gets config/synthetic.yaml (its ``/**/<node>:`` sections serve a namespaced node) and its own bag (a
different scene and length), plays the bag's ``/camera/...`` topics into ``/camN/camera/...`` and records
``/camN/pedestrian_groups``, ``/camN/keyframe_groups``, ``/camN/pedestrians``. A graph watcher in this process
collects every topic that appears meanwhile: none may be un-namespaced (but ROS's own ``/rosout``,
``/parameter_events`` and the global ``/diagnostics``). Run inside ``unshare -n``; this file owns ROS_DOMAIN_ID 20.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

from conftest import VENV_BIN, ros_env

from zone_group_ros.bags.convert import convert_sequence
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence
from zone_group_ros.datasets.synth import generate_sequence
from zone_group_ros.datasets.synth_scene import SynthConfig
from zone_group_ros.settings.files import write_params

DOMAIN = 20
CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'synthetic.yaml'
CAMERAS = {'cam1': (30, 5), 'cam2': (20, 8)}  # namespace -> (frames, scene seed): different counts and groups
GLOBAL_TOPICS = {'/rosout', '/parameter_events', '/diagnostics', '/tf', '/tf_static'}  # one TF tree per graph


def _stamp(msg: object) -> int:
    header = msg.header  # type: ignore[attr-defined]
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


def _make_bag(root: Path, frames: int, seed: int) -> Path:
    scene = root / 'scene'
    generate_sequence(scene, SynthConfig(frames=frames, width=640, height=360, seed=seed))
    bag = root / 'bag'
    convert_sequence(open_mot_sequence(scene), bag, labels=read_group_labels(scene / 'groups.csv'), progress=False)
    return bag


def _truth_boxes(bag: Path) -> dict[int, set[tuple[float, float]]]:
    """Stamp -> the (x, y) of every ground-truth box of the bag (what the ground_truth backend republishes)."""
    out: dict[int, set[tuple[float, float]]] = {}
    with BagReader(bag) as reader:
        for message in reader.messages(['/ground_truth/pedestrians']):
            msg = reader.deserialize(message)
            out[_stamp(msg)] = {(round(p.box.x, 1), round(p.box.y, 1)) for p in msg.pedestrians}
    return out


def _watch_topics(procs: list[subprocess.Popen[str]], deadline: float) -> set[str]:
    """Every topic name on the graph until the processes end (polled by a node of this process, domain 20)."""
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('namespace_watcher', context=context)
    seen: set[str] = set()
    try:
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            seen |= {name for name, _ in node.get_topic_names_and_types()}
            time.sleep(0.5)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    return seen


def test_two_namespaced_launches_share_a_domain_without_cross_talk(tmp_path: Path) -> None:
    bags = {ns: _make_bag(tmp_path / ns, frames, seed) for ns, (frames, seed) in CAMERAS.items()}
    procs = {}
    for ns, bag in bags.items():
        out = tmp_path / ns
        # the oracle backend keeps two pipelines affordable on a loaded machine; max_latency 0 holds every
        # keyframe for its groups, so that each keyframe message is flagged
        params = write_params(CONFIG, out / 'params.yaml', {
            'detector_node': {'backend': 'ground_truth'},
            'tracker_node': {'max_latency': 0.0, 'keyframe_wait_timeout': 30.0}})
        procs[ns] = subprocess.Popen(
            [str(VENV_BIN / 'zone-group'), 'launch', '--namespace', ns, '--config', str(params), '--bag', str(bag),
             '--record', str(out / 'rec'), '--stats', str(out / 'stats.json'), '--log-dir', str(out / 'logs'),
             '--no-progress', '--drain-timeout', '60'],
            env=ros_env(DOMAIN), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = _watch_topics(list(procs.values()), time.monotonic() + 600)
    for ns, proc in procs.items():
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, f'{ns}: {err[-3000:]}'

    stray = sorted(t for t in seen - GLOBAL_TOPICS if not t.startswith(('/cam1/', '/cam2/')))
    assert not stray, f'un-namespaced topics appeared: {stray}'
    assert {'/cam1/pedestrian_groups', '/cam2/pedestrian_groups', '/cam1/camera/image_raw/compressed'} <= seen

    for ns, (frames, _) in CAMERAS.items():
        truth = _truth_boxes(bags[ns])
        with BagReader(bags[ns]) as reader:
            images = sorted(m.timestamp for m in reader.messages(['/camera/image_raw/compressed']))
        assert len(images) == frames
        with BagReader(tmp_path / ns / 'rec') as reader:
            assert set(reader.topics) == {f'/{ns}/pedestrian_groups', f'/{ns}/keyframe_groups', f'/{ns}/pedestrians'}
            tracked = [reader.deserialize(m) for m in reader.messages([f'/{ns}/pedestrian_groups'])]
            keyframe_groups = [reader.deserialize(m) for m in reader.messages([f'/{ns}/keyframe_groups'])]
            pedestrians = [reader.deserialize(m) for m in reader.messages([f'/{ns}/pedestrians'])]
        assert sorted(_stamp(m) for m in tracked) == images, ns        # exactly its own images, once each
        assert sum(bool(m.keyframe) for m in tracked) == frames // 10, ns
        assert len(keyframe_groups) == len(pedestrians) == frames // 10, ns
        for msg in pedestrians:                                        # its own camera's people, nobody else's
            boxes = {(round(p.box.x, 1), round(p.box.y, 1)) for p in msg.pedestrians}
            assert boxes and boxes <= truth[_stamp(msg)], ns
        assert any(len(m.groups) for m in keyframe_groups), ns
        stats = json.loads((tmp_path / ns / 'stats.json').read_text())
        assert stats['group_messages'] == frames, ns
        assert 'tracker_node: tracking' in stats['diagnostics'], ns   # its own nodes' statuses, by node name


def test_a_namespace_ros_refuses_is_one_line(tmp_path: Path) -> None:
    for bad, why in (('1cam', 'must not have a token that starts with a number'),
                     ('cam 1', 'must not contain characters other than alphanumerics')):
        result = subprocess.run([str(VENV_BIN / 'zone-group'), 'launch', '--namespace', bad, '--config', str(CONFIG)],
                                env=ros_env(DOMAIN), capture_output=True, text=True, timeout=120)
        assert result.returncode == 1
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(
            f'zone-group launch: error: invalid --namespace {bad!r}: Invalid namespace: namespace {why}'), lines


def test_namespace_and_bag_names() -> None:
    import argparse

    from zone_group_ros.ros.tools.launcher import bag_topic, namespace

    assert [namespace(argparse.Namespace(namespace=n)) for n in ('', '/', 'cam1', '/cam1/', 'a/b')] == [
        '', '', '/cam1', '/cam1', '/a/b']
    assert bag_topic('camera/image_raw/compressed') == '/camera/image_raw/compressed'
    assert bag_topic('/other/image') == '/other/image'
