"""The whole pipeline over DDS: synthetic bag -> player -> detector -> grouping -> tracker -> recorder.

Every node runs in its own process, started by ``zone-group launch`` (and by ``zone-group demo``), on a private
ROS_DOMAIN_ID. Checked: exactly one /pedestrian_groups message per image with the image's stamp, group ids
stable across keyframes (group-id switches measured against the synthetic truth), and the demo's outputs.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import cv2
import pytest
from conftest import VENV_BIN, ros_env

from zone_group_ros.bags.convert import convert_sequence
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence
from zone_group_ros.datasets.synth import generate_sequence
from zone_group_ros.datasets.synth_scene import SynthConfig
from zone_group_ros.evaluation.online import score_run
from zone_group_ros.evaluation.recording import read_recording
from zone_group_ros.settings.files import write_params

REPO_CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'synthetic.yaml'
FRAMES = 40


@pytest.fixture(scope='module')
def scene_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp('e2e')
    scene = root / 'scene'
    generate_sequence(scene, SynthConfig(frames=FRAMES, width=960, height=540, seed=3))
    bag = root / 'bag'
    convert_sequence(open_mot_sequence(scene), bag, labels=read_group_labels(scene / 'groups.csv'), progress=False)
    return scene, bag


def _launch(tmp: Path, bag: Path, domain: int, overrides: dict[str, dict[str, object]],
            rate: float = 1.0) -> subprocess.CompletedProcess[str]:
    params = write_params(REPO_CONFIG, tmp / 'params.yaml', overrides)
    return subprocess.run(
        [str(VENV_BIN / 'zone-group'), 'launch', '--config', str(params), '--bag', str(bag), '--record',
         str(tmp / 'rec'), '--stats', str(tmp / 'stats.json'), '--log-dir', str(tmp / 'logs'), '--no-progress',
         '--drain-timeout', '60', '--rate', str(rate)],
        env=ros_env(domain), capture_output=True, text=True, timeout=400)


def _busy_skips(stats_file: Path) -> str:
    """The detector's last reported count of keyframes skipped because it was still busy (for failure messages)."""
    diagnostics = json.loads(stats_file.read_text()).get('diagnostics', {})
    return next((v.get('skipped_keyframes_busy', '?') for k, v in diagnostics.items() if 'detector_node' in k), '?')


def _image_stamps(bag: Path) -> list[int]:
    with BagReader(bag) as reader:
        return [m.timestamp for m in reader.messages(['/camera/image_raw/compressed'])]


@pytest.mark.parametrize('domain,backend', [(90, 'ground_truth'), (91, 'hog')])
def test_one_group_message_per_image_with_stable_ids(scene_bag: tuple[Path, Path], tmp_path: Path, domain: int,
                                                      backend: str) -> None:
    scene, bag = scene_bag
    # max_latency 0: the paper's hold-back (every keyframe waits for its groups), so each keyframe is flagged; the
    # wait is long enough for HOG on a loaded 2-core CI machine (it took over the config's 2 s there, and the
    # tracker then released the held frames unflagged). HOG plays at a quarter of the bag's 10 fps: on the loaded
    # CI machine it once took over two keyframe intervals (2 s), and the detector then skips a keyframe by design
    # (skipped_keyframes_busy), which is not what this test is about.
    result = _launch(tmp_path, bag, domain, {'detector_node': {'backend': backend},
                                             'tracker_node': {'max_latency': 0.0, 'keyframe_wait_timeout': 30.0}},
                     rate=1.0 if backend == 'ground_truth' else 0.25)
    assert result.returncode == 0, result.stderr[-3000:]
    with BagReader(tmp_path / 'rec') as reader:
        stamps = []
        keyframes = 0
        for message in reader.messages(['/pedestrian_groups']):
            msg = reader.deserialize(message)
            stamps.append(int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec))
            keyframes += bool(msg.keyframe)
    images = _image_stamps(bag)
    assert len(images) == FRAMES
    assert sorted(stamps) == images                 # one message per image, each with that image's stamp
    # the first image and every 10th after it
    assert keyframes == FRAMES // 10, f'detector skipped (busy): {_busy_skips(tmp_path / "stats.json")}'
    seq = open_mot_sequence(scene)
    outputs, detections, methods = read_recording(tmp_path / 'rec', seq.frame_rate, seq.first_frame)
    assert set(methods) == {'temporal'}           # config/synthetic.yaml's method
    scores = score_run(outputs, detections, seq.boxes, read_group_labels(scene / 'groups.csv'))
    print(f'{backend}: keyframe ARI {scores.keyframe_evaluation.mean_ari:.3f}, id switches {scores.id_switches} '
          f'in {scores.true_group_frames} group-frames, tracked box IoU {scores.tracked_box_iou:.3f}')
    assert scores.true_group_frames > 0
    # The scene's groups persist through the run: ids must hold for the great majority of group-frames.
    assert scores.id_switches <= 0.1 * scores.true_group_frames
    if backend == 'ground_truth':
        assert scores.keyframe_evaluation.mean_ari > 0.6
    stats = json.loads((tmp_path / 'stats.json').read_text())
    assert stats['group_messages'] == FRAMES and stats['detector']['n'] == FRAMES // 10


def test_launch_fails_when_a_node_dies(scene_bag: tuple[Path, Path], tmp_path: Path) -> None:
    _, bag = scene_bag
    result = _launch(tmp_path, bag, 92, {'detector_node': {'backend': 'no-such-detector'}})
    assert result.returncode == 1
    assert 'detector_node exited with code' in result.stderr


def test_demo_writes_video_sheet_and_sane_summary(tmp_path: Path) -> None:
    out = tmp_path / 'demo'
    # half rate: a keyframe every 2 s, so that zone_hog on a loaded CI machine does not skip one (it did at 1 s)
    result = subprocess.run([str(VENV_BIN / 'zone-group'), 'demo', '--frames', '30', '--rate', '0.5', '--out', str(out)],
                            env=ros_env(93), capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['scene']['frames'] == 30
    assert summary['published_frames'] == 30 and summary['distinct_frames'] == 30
    assert summary['keyframes'] == 3, summary.get('detector_diagnostics', summary.get('latency'))
    assert summary['detector'] == 'zone_hog' and summary['method'] == 'temporal'
    assert 0.0 <= summary['end_to_end']['pedestrian_recall'] <= 1.0
    assert summary['end_to_end']['2_3']['true'] > 0
    kept, near = summary['end_to_end']['kept'], summary['end_to_end']['within_20m']
    assert kept['true_pedestrians'] == summary['end_to_end']['true_pedestrians']  # all stand below the far line
    assert 0 < near['true_pedestrians'] < kept['true_pedestrians'] and set(near) >= {'pedestrian_recall', 'half', '2_3', '1'}
    assert -1.0 <= summary['keyframe_ari'] <= 1.0
    assert summary['groups_per_frame'] > 0
    assert summary['latency']['detector']['n'] == 3
    video = cv2.VideoCapture(str(out / 'demo.mp4'))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 30
    video.release()
    sheet = cv2.imread(str(out / 'contact_sheet.png'))
    assert sheet is not None and sheet.shape[0] > 0
    assert 'ARI on keyframes' in result.stdout
    # the bag's CameraInfo carries the synthetic K: every published group has a ground position
    assert summary['ground_points'] >= 0.9 * summary['groups_per_frame'] * 30
    birds = cv2.imread(str(out / 'birds_eye.png'))
    assert birds is not None and birds.shape[0] > 100
