"""Ground geometry: worked camera examples, the cue fusion, self-calibration, bad CameraInfo, ground-dbscan, and
the ``zone-group locate`` CLI (ROS-free)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import shared_data
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError, GeometryError
from zone_group_ros.geometry import CameraModel, CueModel, GroundVelocity, Mounting, locate_boxes, self_calibrate
from zone_group_ros.geometry.calibrate import calibrate_person_height
from zone_group_ros.geometry.ground import box_ground, group_ground
from zone_group_ros.grouping.groups import GroupingParams, group_frame
from zone_group_ros.types import Box, Frame, Pedestrian

K = [1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0]


def person_boxes(camera: CameraModel, xz: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Exact boxes (x, y, w, h) of people standing at ground points (x, z) of the level frame."""
    feet = camera.project(camera.ground_point(xz[:, 0], xz[:, 1]))
    level_heads = np.stack([xz[:, 0], camera.mounting.height - heights, xz[:, 1]], axis=1)
    heads = camera.project(level_heads @ camera.mounting.rotation.T - camera.offset)
    h = feet[:, 1] - heads[:, 1]
    w = 0.4 * h
    return np.stack([feet[:, 0] - w / 2, feet[:, 1] - h, w, h], axis=1)


def test_worked_example_level_camera() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    # A foot 10 m ahead, 2 m right: row 360 + 1000 * 1.5 / 10 = 510, column 640 + 200 = 840.
    assert np.allclose(cam.project([[2.0, 1.5, 10.0]]), [[840.0, 510.0]])
    box = [[840.0 - 34.0, 510.0 - 170.0, 68.0, 170.0]]  # 1.70 m tall person: 170 px
    est = locate_boxes(cam, box)
    assert est.valid[0]
    assert np.allclose(est.position[0], [2.0, 1.5, 10.0], atol=1e-9)
    assert est.depth_foot[0] == pytest.approx(10.0) and est.depth_height[0] == pytest.approx(10.0)
    assert cam.horizon_row() == pytest.approx(360.0)


def test_points_projected_and_recovered_with_pitch_roll_and_offset() -> None:
    p = np.array(K[:3] + [30.0] + K[3:6] + [2.0] + K[6:] + [0.003])
    cam = CameraModel.from_matrices(None, p, Mounting(1.2, math.radians(4.0), math.radians(-2.0)))
    assert np.allclose(cam.offset, np.linalg.solve(p.reshape(3, 4)[:, :3], p.reshape(3, 4)[:, 3]))
    rng = np.random.default_rng(1)
    xz = np.stack([rng.uniform(-6, 6, 50), rng.uniform(4, 40, 50)], axis=1)
    truth = cam.ground_point(xz[:, 0], xz[:, 1])
    boxes = person_boxes(cam, xz, np.full(50, 1.70))
    est = locate_boxes(cam, boxes, CueModel(use_height=False))
    assert est.valid.all()
    assert np.allclose(est.position, truth, atol=1e-6)
    assert np.allclose(cam.to_base_footprint(truth)[:, 2], 0.0, atol=1e-9)   # on the ground
    assert np.allclose(cam.to_base_footprint(truth)[:, 0], xz[:, 1], atol=1e-9)  # x forward = level z


def test_horizon_and_invalid_boxes() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5, math.radians(3.0)))
    v0 = cam.horizon_row()
    assert v0 == pytest.approx(360.0 - 1000.0 * math.tan(math.radians(3.0)))
    boxes = [[600, v0 - 100, 20, 99], [600, 300, 20, float('nan')], [600, 400, -3, 50], [600, 400, 20, 100]]
    est = locate_boxes(cam, boxes)
    assert est.valid.tolist() == [False, False, False, True]
    assert np.all(est.position[:3] == 0)


def test_uncertainty_grows_with_range() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    xz = np.stack([np.zeros(6), np.array([5.0, 10, 15, 20, 30, 40])], axis=1)
    est = locate_boxes(cam, person_boxes(cam, xz, np.full(6, 1.7)))
    assert np.all(np.diff(est.sigma_range) > 0) and est.sigma_lateral[-1] > est.sigma_lateral[0]
    foot = locate_boxes(cam, person_boxes(cam, xz, np.full(6, 1.7)), CueModel(use_height=False))
    # the foot-line error grows about with the range squared
    assert foot.sigma_range[-1] / foot.sigma_range[0] > 0.6 * (40 / 5) ** 2


def test_height_cue_helps_on_uneven_ground() -> None:
    """Ground 0.3 m higher than the mounting says (a rise ahead): the fused estimate beats the foot line far out."""
    true_cam = CameraModel.from_matrices(K, None, Mounting(1.2))
    assumed = CameraModel.from_matrices(K, None, Mounting(1.5))
    xz = np.stack([np.zeros(4), np.array([20.0, 25, 30, 35])], axis=1)
    boxes = person_boxes(true_cam, xz, np.full(4, 1.7))
    foot = locate_boxes(assumed, boxes, CueModel(use_height=False)).position[:, 2]
    fused = locate_boxes(assumed, boxes).position[:, 2]
    assert np.all(np.abs(fused - xz[:, 1]) < 0.5 * np.abs(foot - xz[:, 1]))


@pytest.mark.parametrize('bad', [
    SimpleNamespace(k=[0.0] * 9, p=[0.0] * 12, width=640, height=480),
    SimpleNamespace(k=[float('nan')] * 9, p=[0.0] * 12, width=640, height=480),
    SimpleNamespace(k=K, p=[float('nan')] + [0.0] * 11, width=640, height=480),
    SimpleNamespace(k=[1.0, 2.0], p=[], width=640, height=480),
    SimpleNamespace(width=640, height=480),
    None,
])
def test_bad_camera_info_is_a_clear_error(bad: object) -> None:
    with pytest.raises(GeometryError, match=r'CameraInfo|intrinsics'):
        CameraModel.from_camera_info(bad)


@pytest.mark.parametrize('mount', [dict(height=0.0), dict(height=float('nan')), dict(pitch=1.2), dict(roll=float('inf'))])
def test_bad_mounting(mount: dict[str, float]) -> None:
    with pytest.raises(GeometryError):
        Mounting(**mount)


@pytest.mark.parametrize('height,pitch_deg', [(1.65, 0.0), (1.2, 3.0), (2.5, -2.0)])
def test_self_calibration_on_synthetic_boxes(height: float, pitch_deg: float) -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(height, math.radians(pitch_deg)))
    rng = np.random.default_rng(7)
    n = 400
    xz = np.stack([rng.uniform(-8, 8, n), rng.uniform(5, 40, n)], axis=1)
    boxes = person_boxes(cam, xz, rng.normal(1.70, 0.07, n))
    boxes[:, :2] += rng.normal(0, 1.0, (n, 2))
    boxes[:40, 3] *= 0.6  # occluded / sitting outliers
    unknown = cam.with_mounting(Mounting(1.0))
    cal = self_calibrate(boxes, unknown)
    assert cal.height == pytest.approx(height, rel=0.05)
    assert math.degrees(cal.pitch) == pytest.approx(pitch_deg, abs=0.5)
    assert 0 < cal.height_sd < 0.2 * height and 0 < cal.pitch_sd < math.radians(1.0)
    assert cal.inliers < n and cal.boxes == n


def test_self_calibration_refuses_too_few_or_one_distance() -> None:
    cam = CameraModel.from_matrices(K, None)
    with pytest.raises(GeometryError, match='at least'):
        self_calibrate(np.ones((3, 4)), cam)
    with pytest.raises(GeometryError, match='several distances'):
        self_calibrate(np.tile([[100.0, 300.0, 40.0, 100.0]], (30, 1)), cam)


def test_person_height_measured_on_near_boxes() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    xz = np.stack([np.linspace(-3, 3, 30), np.linspace(4, 30, 30)], axis=1)
    scale = calibrate_person_height(person_boxes(cam, xz, np.full(30, 1.95)), cam)
    assert scale.height == pytest.approx(1.95, abs=1e-6) and scale.boxes > 5


def test_group_ground_and_box_ground() -> None:
    cam = CameraModel.from_matrices(K, None, Mounting(1.5))
    xz = np.array([[0.0, 10.0], [1.0, 10.0], [5.0, 20.0]])
    est = locate_boxes(cam, person_boxes(cam, xz, np.full(3, 1.7)))
    gg = group_ground(est, [0, 0, 1], 2)
    assert np.allclose(gg.position[0], [0.5, 1.5, 10.0]) and gg.extent_radius[0] == pytest.approx(0.8)
    assert gg.extent_radius[1] == pytest.approx(0.3) and gg.valid.all()
    bg = box_ground(cam, [[900.0, 300.0, 100.0, 210.0]])
    assert bg.valid[0] and bg.position[0, 2] == pytest.approx(10.0) and bg.extent_radius[0] == pytest.approx(0.5)


def test_ground_velocity() -> None:
    vel = GroundVelocity(smoothing=1.0)
    v, ok = vel.update([3], 0.0, [[0, 0, 10]], [True])
    assert not ok[0]
    v, ok = vel.update([3, 4], 0.5, [[1, 0, 9], [0, 0, 0]], [True, False])
    assert ok.tolist() == [True, False] and np.allclose(v[0], [2, 0, -2])


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-1e6, 1e6) | st.sampled_from([float('nan'), float('inf'), -float('inf')])
                            for _ in range(4)]), max_size=20))
def test_locate_never_raises_on_any_box(rows: list[tuple[float, float, float, float]]) -> None:
    cam = CameraModel.from_matrices(K, None)
    est = locate_boxes(cam, np.array(rows, dtype=np.float64).reshape(-1, 4))
    assert len(est) == len(rows) and np.all(np.isfinite(est.position))


def test_ground_dbscan_groups_by_metres() -> None:
    peds = [Pedestrian(i, Box(100.0 * i, 300.0, 40.0, 100.0), class_name='person') for i in range(4)]
    frame = Frame(1, peds, 1280, 720)
    ground = np.array([[0.0, 10.0], [1.0, 10.0], [5.0, 10.0], [np.nan, np.nan]])
    params = GroupingParams(method='ground-dbscan', horizon_ratio=0.0, ground_eps=1.5)
    result = group_frame(frame, params, ground=ground)
    assert [g.member_ids for g in result.groups] == [(0, 1), (2,), (3,)]
    wide = group_frame(frame, GroupingParams(method='ground-dbscan', horizon_ratio=0.0, ground_eps=5.0), ground=ground)
    assert [g.member_ids for g in wide.groups] == [(0, 1, 2), (3,)]
    with pytest.raises(ConfigError, match='needs ground positions'):
        group_frame(frame, params)
    with pytest.raises(ConfigError, match='ground_eps'):
        GroupingParams(ground_eps=float('nan'))


# ------------------------------------------------------------------ locate CLI

def zone_group(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'zone_group_ros.cli.main', *argv], capture_output=True, text=True,
                          timeout=120)


def write_calib(path: Path) -> Path:
    p2 = ' '.join(f'{v:e}' for v in [721.5377, 0, 609.5593, 44.85728, 0, 721.5377, 172.854, 0.2163791, 0, 0, 1,
                                      0.002745884])
    path.write_text(f'P2: {p2}\n', encoding='utf-8')
    return path


def test_locate_cli_errors(tmp_path: Path) -> None:
    calib = write_calib(tmp_path / 'calib.txt')
    labels = tmp_path / 'l.txt'
    labels.write_text('0 1 Pedestrian 0 0 0 100 150 130 250 1.7 0.6 0.8 1 1.6 10 0\n', encoding='utf-8')
    cases = [
        (['--boxes', str(tmp_path / 'none.txt'), '--calib', str(calib)], 'file not found'),
        (['--boxes', str(labels), '--calib', str(calib), '--camera-height', 'tall'], "'auto'"),
        (['--boxes', str(labels), '--calib', str(calib), '--camera-height', '-1'], 'camera height'),
        (['--boxes', str(labels), '--calib', str(calib), '--pitch', 'nan'], '--pitch must be finite'),
        (['--boxes', str(labels), '--calib', str(calib), '--camera-height', 'auto'], 'at least'),
        (['--boxes', str(labels), '--camera-info', str(tmp_path / 'no.yaml')], 'cannot read camera info'),
        (['--boxes', str(labels), '--calib', str(labels)], 'not a number'),
    ]
    for argv, message in cases:
        result = zone_group('locate', '--format', 'kitti', '--out', str(tmp_path / 'o.csv'), *argv)
        assert result.returncode == 1, (argv, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('zone-group locate: error:') and message in lines[0], lines


def test_locate_cli_camera_info_yaml(tmp_path: Path) -> None:
    (tmp_path / 'cam.yaml').write_text(
        'image_width: 1280\nimage_height: 720\ncamera_matrix: {rows: 3, cols: 3, data: ' + str(K) + '}\n',
        encoding='utf-8')
    (tmp_path / 'gt.txt').write_text('1,7,806,340,68,170,1,1,1\n2,7,0,0,10,10,0,1,1\n', encoding='utf-8')
    result = zone_group('locate', '--format', 'mot', '--boxes', str(tmp_path / 'gt.txt'), '--camera-info',
                        str(tmp_path / 'cam.yaml'), '--camera-height', '1.5', '--out', str(tmp_path / 'p.csv'))
    assert result.returncode == 0, result.stderr
    rows = (tmp_path / 'p.csv').read_text().splitlines()
    assert rows[0] == 'frame,id,x,z' and len(rows) == 2  # the consider=0 row is not a pedestrian
    f, i, x, z = rows[1].split(',')
    assert (f, i) == ('1', '7') and float(x) == pytest.approx(2.0, abs=0.01) and float(z) == pytest.approx(10.0, abs=0.05)


@pytest.mark.parametrize('seq', ['0013', '0016'])
def test_kitti_targets(seq: str) -> None:
    from zone_group_ros.datasets.kitti import read_kitti_calib
    from zone_group_ros.evaluation.locate import evaluate_kitti

    root = shared_data('kitti-tracking', 'training')
    p2 = read_kitti_calib(root / 'calib' / f'{seq}.txt').p2
    known = evaluate_kitti(root / 'label_02' / f'{seq}.txt', p2, 'known')
    auto = evaluate_kitti(root / 'label_02' / f'{seq}.txt', p2, 'auto')
    assert known.median_range_rel <= 0.07 and known.median_lateral <= 0.3 and known.coverage >= 0.9
    assert auto.median_range_rel <= 0.10 and auto.coverage >= 0.9
