"""Public detections (MOTChallenge det/det.txt): ``zone-group convert mot17 --detections``, and a replay of the
whole pipeline over DDS on them (detector backend ``recorded``, config/mot17-public.yaml).

ROS_DOMAIN_IDs 225-227 belong to this file.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import REPO, VENV_BIN, ros_env, shared_data

from zone_group_ros.bags.convert import TOPIC_PUBLIC_DETECTIONS
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.cli.main import main
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence, read_mot_boxes
from zone_group_ros.datasets.synth import generate_sequence
from zone_group_ros.datasets.synth_scene import SynthConfig
from zone_group_ros.evaluation.online import score_run
from zone_group_ros.evaluation.recording import read_recording
from zone_group_ros.settings.files import write_params

PUBLIC_CONFIG = REPO / 'config' / 'mot17-public.yaml'
FRAMES = 30
EMPTY_FRAME = 6  # no detection rows in det.txt


def write_public_detections(seq_dir: Path) -> Path:
    """det/det.txt in the official 10-column form from the sequence's gt pedestrians (score 0.9), plus a weak
    detection (0.2) per frame, and no row at all for EMPTY_FRAME."""
    rows = []
    for n, frame in sorted(read_mot_boxes(seq_dir / 'gt' / 'gt.txt').items()):
        if n == EMPTY_FRAME:
            continue
        for p in frame.pedestrians:
            if p.class_name == '1' and p.score > 0:
                rows.append(f'{n},-1,{p.box.x:.2f},{p.box.y:.2f},{p.box.w:.2f},{p.box.h:.2f},0.9,-1,-1,-1')
        rows.append(f'{n},-1,5,5,20,40,0.2,-1,-1,-1')
    (seq_dir / 'det').mkdir(exist_ok=True)
    path = seq_dir / 'det' / 'det.txt'
    path.write_text('\n'.join(rows) + '\n')
    return path


@pytest.fixture(scope='module')
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scene = tmp_path_factory.mktemp('public') / 'scene'
    generate_sequence(scene, SynthConfig(frames=FRAMES, width=960, height=540, seed=5))
    write_public_detections(scene)
    return scene


def _convert(scene: Path, bag: Path, *extra: str) -> int:
    return main(['convert', 'mot17', str(scene), '--detections', 'det/det.txt', '--out', str(bag), '--quiet',
                 *extra])


def test_convert_writes_one_public_detection_array_per_image(scene: Path, tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / 'bag'
    assert _convert(scene, bag) == 0
    assert f'{TOPIC_PUBLIC_DETECTIONS} {FRAMES}' in capsys.readouterr().out
    rows = read_mot_boxes(scene / 'det' / 'det.txt')
    with BagReader(bag) as reader:
        assert reader.topics[TOPIC_PUBLIC_DETECTIONS].msgtype == 'zone_group_msgs/msg/PedestrianArray'
        images = [m.timestamp for m in reader.messages(['/camera/image_raw/compressed'])]
        arrays = [(m.timestamp, reader.deserialize(m)) for m in reader.messages([TOPIC_PUBLIC_DETECTIONS])]
    assert [t for t, _ in arrays] == images
    for n, (_, msg) in enumerate(arrays, start=1):
        assert (msg.image_width, msg.image_height) == (960, 540)
        expected = rows[n].pedestrians if n in rows else []
        assert [p.id for p in msg.pedestrians] == list(range(len(expected)))
        for got, want in zip(msg.pedestrians, expected, strict=True):
            assert (got.box.x, got.box.y, got.box.width, got.box.height) == (want.box.x, want.box.y, want.box.w,
                                                                             want.box.h)
            assert (got.score, got.class_name, got.track_id) == (pytest.approx(want.score), 'person', -1)  # float32
    assert arrays[EMPTY_FRAME - 1][1].pedestrians == []
    assert len(arrays[0][1].pedestrians) >= 3


def test_convert_detection_errors(scene: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _convert(scene, tmp_path / 'a', '--frames', '1:2') == 0
    capsys.readouterr()
    missing = main(['convert', 'mot17', str(scene), '--detections', 'det/nope.txt', '--out', str(tmp_path / 'b')])
    assert missing == 1
    assert 'det/nope.txt' in capsys.readouterr().err
    bad = scene.parent / 'bad-det.txt'
    bad.write_text('1,-1,5,5,0,40,0.5,-1,-1,-1\n')
    assert main(['convert', 'mot17', str(scene), '--detections', str(bad), '--out', str(tmp_path / 'c')]) == 1
    assert 'bad-det.txt:1: box size 0x40 is not positive' in capsys.readouterr().err
    assert not (tmp_path / 'b').exists() and not (tmp_path / 'c').exists()


def test_public_config_is_mot17_but_the_detector() -> None:
    public = yaml.safe_load(PUBLIC_CONFIG.read_text())
    base = yaml.safe_load((REPO / 'config' / 'mot17.yaml').read_text())
    assert public.keys() == base.keys()
    for node in base:
        if node != '/**/detector_node':
            assert public[node] == base[node], node
    det = public['/**/detector_node']['ros__parameters']
    assert det['backend'] == 'recorded' and f"/{det['pedestrians_topic']}" == TOPIC_PUBLIC_DETECTIONS  # relative
    shared = set(det) & set(base['/**/detector_node']['ros__parameters']) - {'backend'}
    assert {k: det[k] for k in shared} == {k: base['/**/detector_node']['ros__parameters'][k] for k in shared}


def _launch(tmp: Path, bag: Path, domain: int, overrides: dict | None = None) -> subprocess.CompletedProcess[str]:
    params = write_params(PUBLIC_CONFIG, tmp / 'params.yaml', overrides or {})
    return subprocess.run(
        [str(VENV_BIN / 'zone-group'), 'launch', '--config', str(params), '--bag', str(bag), '--record',
         str(tmp / 'rec'), '--stats', str(tmp / 'stats.json'), '--log-dir', str(tmp / 'logs'), '--no-progress',
         '--drain-timeout', '60'],
        env=ros_env(domain), capture_output=True, text=True, timeout=400)


def _recorded(rec: Path) -> tuple[list[int], int, dict[int, list]]:
    stamps, keyframes, pedestrians = [], 0, {}
    with BagReader(rec) as reader:
        for message in reader.messages(['/pedestrian_groups', '/pedestrians']):
            msg = reader.deserialize(message)
            t = int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)
            if message.topic == '/pedestrians':
                pedestrians[t] = [(p.id, p.box.x, p.box.y, p.score) for p in msg.pedestrians]
            else:
                stamps.append(t)
                keyframes += bool(msg.keyframe)
    return sorted(stamps), keyframes, pedestrians


def _public_arrays(bag: Path) -> tuple[list[int], dict[int, list]]:
    with BagReader(bag) as reader:
        images = [m.timestamp for m in reader.messages(['/camera/image_raw/compressed'])]
        dets = {m.timestamp: [(p.id, p.box.x, p.box.y, p.score) for p in reader.deserialize(m).pedestrians]
                for m in reader.messages([TOPIC_PUBLIC_DETECTIONS])}
    return images, dets


def test_pipeline_replays_public_detections_over_dds(scene: Path, tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    assert _convert(scene, bag) == 0
    # score 0.5 drops the 0.2 decoys; max_latency 0 holds keyframes back, as the keyframe flags are counted
    result = _launch(tmp_path, bag, 80, {'detector_node': {'score_threshold': 0.5},
                                         'tracker_node': {'max_latency': 0.0}})
    assert result.returncode == 0, result.stderr[-3000:]
    stamps, keyframes, pedestrians = _recorded(tmp_path / 'rec')
    images, dets = _public_arrays(bag)
    assert stamps == images                       # one /pedestrian_groups per image, with its stamp
    assert keyframes == FRAMES // 10
    assert sorted(pedestrians) == images[::10]    # the keyframes' public detections, republished
    for t, peds in pedestrians.items():
        assert peds == [d for d in dets[t] if d[3] >= 0.5] and peds
    seq = open_mot_sequence(scene)
    outputs, detections, methods = read_recording(tmp_path / 'rec', seq.frame_rate, seq.first_frame)
    assert set(methods) == {'z-dbscan'}
    scores = score_run(outputs, detections, seq.boxes, read_group_labels(scene / 'groups.csv'))
    print(f'public detections (= gt boxes): keyframe ARI {scores.keyframe_evaluation.mean_ari:.3f}')
    # The detections are the gt boxes: the grouping's own ARI on them (0.61 on this scene when written) is
    # what comes out; garbage groups (a wrong box mapping, lost ids) give about 0.
    assert scores.keyframe_evaluation.mean_ari > 0.5
    stats = json.loads((tmp_path / 'stats.json').read_text())
    assert stats['group_messages'] == FRAMES


def test_real_mot17_public_detections_over_dds(tmp_path: Path) -> None:
    seq_dir = shared_data('mot17', 'MOT17-09-FRCNN')
    det = seq_dir / 'det' / 'det_boxmot-mini_nonofficial.txt'  # the only det file here (see PROVENANCE.md)
    bag = tmp_path / 'bag'
    assert main(['convert', 'mot17', str(seq_dir), '--detections', str(det), '--out', str(bag), '--quiet',
                 '--no-labels']) == 0
    result = _launch(tmp_path, bag, 81, {'tracker_node': {'max_latency': 0.0}})  # hold back: the keyframe is one
    assert result.returncode == 0, result.stderr[-3000:]
    stamps, keyframes, pedestrians = _recorded(tmp_path / 'rec')
    images, dets = _public_arrays(bag)
    assert len(images) == 4 and stamps == images and keyframes == 1
    assert pedestrians == {images[0]: dets[images[0]]} and len(dets[images[0]]) > 3
