"""Tests of the synthetic street scene generator (zone_group_ros.datasets.synth_scene) and ``zone-group synth``."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np
import pytest

from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence, read_mot_boxes, read_seqinfo
from zone_group_ros.datasets.synth import generate_sequence, hog_people, recall_at_iou
from zone_group_ros.datasets.synth_render import draw_person
from zone_group_ros.datasets.synth_scene import (
    WIDTH_RATIO,
    Camera,
    PersonState,
    SynthConfig,
    _random_look,
    simulate,
    visible_fractions,
)
from zone_group_ros.errors import ConfigError, DatasetError
from zone_group_ros.types import Box

SMALL = SynthConfig(frames=40, width=640, height=360, seed=3)


@pytest.fixture(scope='module')
def small_seq(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp('synth') / 'seq'
    generate_sequence(out, SMALL)
    return out


@pytest.fixture(scope='module')
def long_scene():
    return simulate(SynthConfig(frames=150, seed=1))


# --------------------------------------------------------------------------------------------------- config

@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'frames': 0}, r'^frames must be >= 1, got 0$'),
    ({'width': 32}, r'^size must be at least 64x64, got 32x720$'),
    ({'fps': 0.0}, r'^fps must be positive, got 0.0$'),
    ({'seed': -1}, r'^seed must be >= 0, got -1$'),
    ({'groups': 61}, r'^groups must be in \[0, 60\], got 61$'),
    ({'near_z': 50.0}, r'^need 1 <= near_z < far_z <= 200, got near_z=50.0 far_z=40.0$'),
    ({'jpeg_quality': 0}, r'^jpeg_quality must be in \[1, 100\], got 0$'),
    ({'name': 'a b'}, r"^name must be non-empty letters, digits, - _ . only, got 'a b'$"),
])
def test_config_rejects_bad_values(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        SynthConfig(**kwargs)


# --------------------------------------------------------------------------------------------------- geometry

def test_camera_projection_of_a_person() -> None:
    cam = Camera.from_fov(1280, 720, 90.0, 1.5)
    assert cam.focal == pytest.approx(640.0)
    box = cam.person_box(1.0, 8.0, 1.6)
    # foot at v = cy + f * 1.5 / 8 = 480, height f * 1.6 / 8 = 128, centre u = 640 + 640 / 8 = 720
    assert box.y2 == pytest.approx(480.0)
    assert box.h == pytest.approx(128.0)
    assert box.foot[0] == pytest.approx(720.0)
    assert box.w == pytest.approx(WIDTH_RATIO * 128.0)
    assert cam.half_view_x(8.0) == pytest.approx(8.0)


def test_visible_fractions_exact_values() -> None:
    far = Box(0.0, 0.0, 10.0, 10.0)
    near = Box(5.0, 0.0, 10.0, 10.0)      # hides the right half of `far`
    nearer = Box(0.0, 5.0, 20.0, 10.0)    # hides the lower half of both
    truncated = Box(95.0, 0.0, 10.0, 10.0)  # half outside a 100 px wide image
    vis = visible_fractions([far, near, nearer, truncated], 100, 100)
    assert vis == pytest.approx([0.25, 0.5, 1.0, 0.5])
    assert visible_fractions([Box(200.0, 0.0, 10.0, 10.0)], 100, 100) == [0.0]


def test_visible_fractions_overlapping_occluders_counted_once() -> None:
    target = Box(0.0, 0.0, 10.0, 10.0)
    occ1, occ2 = Box(0.0, 0.0, 6.0, 10.0), Box(4.0, 0.0, 4.0, 10.0)  # union covers x 0..8
    assert visible_fractions([target, occ1, occ2], 100, 100)[0] == pytest.approx(0.2)


@pytest.mark.parametrize('side_view', [False, True])
@pytest.mark.parametrize('phase', [0.0, 1.2, math.pi / 2, 3.5, 4.7])
def test_silhouette_stays_inside_its_box(side_view: bool, phase: float) -> None:
    look = _random_look(np.random.default_rng(7))
    box = Box(50.3, 20.6, WIDTH_RATIO * 240.0, 240.0)
    person = PersonState(1, 1, 0.0, 8.0, 1.7, side_view, 1, phase, look, box, box, 1.0)
    img = np.zeros((300, 200, 3), dtype=np.uint8)
    draw_person(img, person)
    ys, xs = np.nonzero(img.max(axis=2) > 40)
    assert xs.min() >= math.floor(box.x) and xs.max() <= math.ceil(box.x2)
    assert ys.max() <= math.ceil(box.y2)
    # Head top and feet touch the box's top and bottom edges (within 3 px, anti-aliasing and pose).
    assert abs(ys.min() - box.y) <= 3.0
    assert abs(ys.max() + 1 - box.y2) <= 3.0


# --------------------------------------------------------------------------------------------------- simulation

def test_group_members_share_the_velocity(long_scene) -> None:
    for g in long_scene.groups:
        assert 1 <= len(g.members) <= 5
    positions: dict[int, dict[int, tuple[float, float, int]]] = defaultdict(dict)
    for index, people in long_scene.frames.items():
        for p in people:
            positions[p.id][index] = (p.x, p.z, p.group_id)
    by_group: dict[tuple[int, int], list[tuple[float, float]]] = defaultdict(list)
    for track in positions.values():
        for index in track:
            if index + 1 in track:
                x0, z0, g = track[index]
                x1, z1, _ = track[index + 1]
                by_group[(g, index)].append((x1 - x0, z1 - z0))
    assert len(by_group) > 100
    for steps in by_group.values():
        assert np.ptp(np.array(steps), axis=0) == pytest.approx([0.0, 0.0], abs=1e-9)


def test_people_enter_and_leave(long_scene) -> None:
    first: dict[int, int] = {}
    last: dict[int, int] = {}
    for index, people in long_scene.frames.items():
        for p in people:
            first.setdefault(p.id, index)
            last[p.id] = index
    assert sum(1 for f in first.values() if f > 1) >= 3
    assert sum(1 for f in last.values() if f < 150) >= 3


def test_depth_range_and_group_sizes(long_scene) -> None:
    zs = [p.z for people in long_scene.frames.values() for p in people]
    assert min(zs) < 6.0 and max(zs) > 35.0
    sizes = {len(g.members) for g in long_scene.groups}
    assert 1 in sizes and max(sizes) >= 3


def test_near_and_far_people_overlap_in_x(long_scene) -> None:
    """The zone method's case (paper Fig. 7): two people of different groups overlap in image x while their
    foot lines differ by more than the shorter one's height."""
    cases = 0
    for people in long_scene.frames.values():
        for a in people:
            for b in people:
                if a.group_id >= b.group_id:
                    continue
                overlap = min(a.box.x2, b.box.x2) - max(a.box.x, b.box.x)
                if overlap >= 0.5 * min(a.box.w, b.box.w) and \
                        abs(a.box.y2 - b.box.y2) > min(a.box.h, b.box.h):
                    cases += 1
    assert cases >= 50


# --------------------------------------------------------------------------------------------------- output

def test_sequence_layout_and_seqinfo(small_seq: Path) -> None:
    info = read_seqinfo(small_seq / 'seqinfo.ini')
    assert (info.name, info.frame_rate, info.width, info.height, info.length) == ('SYNTH-01', 10.0, 640, 360, 40)
    assert (info.im_dir, info.im_ext) == ('img1', '.jpg')
    seq = open_mot_sequence(small_seq)
    assert seq.missing_frames == ()
    assert sorted(seq.images) == list(range(1, 41))
    img = cv2.imread(str(seq.images[1]))
    assert img.shape == (360, 640, 3)


def test_gt_equals_the_scene_and_lies_inside_the_image(small_seq: Path) -> None:
    gt = read_mot_boxes(small_seq / 'gt' / 'gt.txt', 640, 360)
    expected = simulate(SMALL).annotations()
    assert {k: [(p.id, p.box, p.visibility) for p in f.pedestrians] for k, f in gt.items()} == \
        {k: [(p.id, p.box, p.visibility) for p in f.pedestrians] for k, f in expected.items() if f.pedestrians}
    rows = [(p.box, p.visibility, p.score, p.class_name) for f in gt.values() for p in f.pedestrians]
    assert len(rows) > 200
    for box, vis, score, cls in rows:
        assert box.x >= 0.0 and box.x2 <= 640.0 + 1e-6 and box.y >= 0.0 and box.y2 <= 360.0 + 1e-6
        assert box.w >= 1.0 and box.h >= 1.0
        assert 0.0 <= vis <= 1.0
        assert (score, cls) == (1.0, '1')
    vis = np.array([r[1] for r in rows])
    assert (vis == 1.0).any() and ((vis > 0.0) & (vis < 1.0)).any()


def test_groups_csv_matches_gt_and_keeps_ids(small_seq: Path) -> None:
    gt = read_mot_boxes(small_seq / 'gt' / 'gt.txt')
    labels = read_group_labels(small_seq / 'groups.csv')
    assert (small_seq / 'groups.csv').read_text().splitlines()[0] == 'frame,id,group'
    assert {(k, p.id) for k, f in gt.items() for p in f.pedestrians} == \
        {(k, pid) for k, ids in labels.items() for pid in ids}
    group_of: dict[int, int] = {}
    for ids in labels.values():
        for pid, gid in ids.items():
            assert group_of.setdefault(pid, gid) == gid
    members: dict[int, set[int]] = defaultdict(set)
    for pid, gid in group_of.items():
        members[gid].add(pid)
    assert all(1 <= len(m) <= 5 for m in members.values())
    assert any(len(m) == 1 for m in members.values()) and any(len(m) >= 2 for m in members.values())


def test_same_seed_same_bytes_other_seed_differs(small_seq: Path, tmp_path: Path) -> None:
    again = tmp_path / 'again'
    generate_sequence(again, SMALL)
    for rel in ('gt/gt.txt', 'groups.csv', 'seqinfo.ini', 'img1/000001.jpg', 'img1/000040.jpg'):
        assert (again / rel).read_bytes() == (small_seq / rel).read_bytes(), rel
    other = tmp_path / 'other'
    generate_sequence(other, SynthConfig(frames=5, width=640, height=360, seed=4))
    first_rows = [[r for r in (d / 'gt' / 'gt.txt').read_text().splitlines() if r.startswith('1,')]
                  for d in (other, small_seq)]
    assert first_rows[0] != first_rows[1]
    assert (other / 'img1' / '000001.jpg').read_bytes() != (small_seq / 'img1' / '000001.jpg').read_bytes()


def test_refuses_a_non_empty_output_folder(tmp_path: Path) -> None:
    (tmp_path / 'keep.txt').write_text('x')
    with pytest.raises(DatasetError, match=r'output folder .* exists and is not empty$'):
        generate_sequence(tmp_path, SynthConfig(frames=1, width=64, height=64))
    assert sorted(p.name for p in tmp_path.iterdir()) == ['keep.txt']


# --------------------------------------------------------------------------------------------------- detector

def test_hog_finds_most_unoccluded_tall_people(tmp_path: Path) -> None:
    """OpenCV's default HOG people detector on rendered 1280x720 frames (seed 0): measured 11/12 found at IoU 0.5
    over frames 1, 25, 50 for people >= 100 px tall and >= 0.9 visible (56/62 = 0.90 over seeds 0, 2, 4, 6 at
    frames 1, 25, 50, 75, 100)."""
    out = tmp_path / 'seq'
    generate_sequence(out, SynthConfig(frames=50, seed=0))
    gt = read_mot_boxes(out / 'gt' / 'gt.txt')
    considered = found = 0
    for index in (1, 25, 50):
        dets = hog_people(cv2.imread(str(out / 'img1' / f'{index:06d}.jpg')))
        r = recall_at_iou(dets, gt[index].pedestrians, min_height=100.0, min_visibility=0.9)
        considered += r.considered
        found += r.found
    assert considered >= 8
    assert found / considered >= 0.75


def test_recall_at_iou_matches_one_to_one() -> None:
    from zone_group_ros.types import Pedestrian
    truth = [Pedestrian(1, Box(0, 0, 40, 100), visibility=1.0), Pedestrian(2, Box(2, 0, 40, 100), visibility=1.0),
             Pedestrian(3, Box(200, 0, 20, 50), visibility=1.0)]
    r = recall_at_iou([Box(1, 0, 40, 100)], truth, min_height=100.0)
    assert (r.considered, r.found, r.detections, r.recall) == (2, 1, 1, 0.5)


# --------------------------------------------------------------------------------------------------- CLI

def test_cli_writes_a_sequence(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'cli'
    rc = cli_main(['synth', '--out', str(out), '--frames', '3', '--size', '320x180', '--seed', '9',
                   '--fps', '5', '--no-progress'])
    assert rc == 0
    assert sorted(p.name for p in (out / 'img1').iterdir()) == ['000001.jpg', '000002.jpg', '000003.jpg']
    info = read_seqinfo(out / 'seqinfo.ini')
    assert (info.frame_rate, info.width, info.height, info.length) == (5.0, 320, 180, 3)
    assert capsys.readouterr().out.startswith(f'wrote {out}: 3 frames 320x180, ')


def test_cli_reports_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / 'x').write_text('')
    assert cli_main(['synth', '--out', str(tmp_path), '--frames', '1', '--no-progress']) == 1
    assert 'exists and is not empty' in capsys.readouterr().err
    assert cli_main(['synth', '--out', str(tmp_path / 'n'), '--frames', '0', '--no-progress']) == 1
    assert 'zone-group synth: error: frames must be >= 1, got 0' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli_main(['synth', '--out', str(tmp_path / 'n'), '--size', '12by3'])
    assert "size must look like 1280x720, got '12by3'" in capsys.readouterr().err


def test_failure_leaves_nothing_behind(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = {'n': 0}
    real_imwrite = cv2.imwrite

    def failing_imwrite(path: str, image: np.ndarray, params: list[int]) -> bool:
        calls['n'] += 1
        return calls['n'] < 3 and real_imwrite(path, image, params)

    monkeypatch.setattr(cv2, 'imwrite', failing_imwrite)
    out = tmp_path / 'seq'
    with pytest.raises(DatasetError, match=r'^cannot write image .*/seq/img1/000003\.jpg$'):
        generate_sequence(out, SynthConfig(frames=5, width=64, height=64))
    assert list(tmp_path.iterdir()) == []


def test_writes_into_an_existing_empty_folder(tmp_path: Path) -> None:
    result = generate_sequence(tmp_path, SynthConfig(frames=2, width=64, height=64))
    assert result.out_dir == tmp_path
    assert sorted(p.name for p in tmp_path.iterdir()) == ['calib.txt', 'groups.csv', 'gt', 'img1', 'seqinfo.ini']
