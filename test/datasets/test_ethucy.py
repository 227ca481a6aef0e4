"""Tests of zone_group_ros.datasets.ethucy and the ``zone-group ethucy`` command."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.datasets import ethucy
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence, read_mot_boxes, read_seqinfo
from zone_group_ros.errors import DatasetError

DATA = Path(__file__).parents[2] / '..' / 'shared' / 'data' / 'eth-ucy-groups'

# image (row, col, 1) -> world metres: 40 px per metre, world origin at pixel (col 20, row 10)
H_ROWCOL = np.array([[0.0, 1 / 40, -20 / 40], [1 / 40, 0.0, -10 / 40], [0.0, 0.0, 1.0]])


def write_scene(root: Path, obsmat_rows: list[tuple[float, ...]], groups: str, h: np.ndarray = H_ROWCOL,
                size: tuple[int, int] = (320, 240)) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    np.savetxt(root / 'H.txt', h)
    (root / 'obsmat.txt').write_text(''.join(
        f'{f} {i} {x} 0 {y} 0 0 0\n' for f, i, x, y in obsmat_rows), encoding='utf-8')
    (root / 'groups.txt').write_text(groups, encoding='utf-8')
    cv2.imwrite(str(root / 'reference.png'), np.zeros((size[1], size[0], 3), np.uint8))
    return root


# --- readers ----------------------------------------------------------------------------------------------------

def test_read_groups_skips_count_line_and_merges_shared_members(tmp_path: Path) -> None:
    p = tmp_path / 'groups.txt'
    p.write_text('3\n5 4\n 6 3 2\n2 9\n', encoding='utf-8')
    assert ethucy.read_groups(p) == [(4, 5), (2, 3, 6, 9)]


def test_read_groups_keeps_single_first_line_that_is_not_a_count(tmp_path: Path) -> None:
    p = tmp_path / 'groups.txt'
    p.write_text('7\n1 2\n', encoding='utf-8')
    assert ethucy.read_groups(p) == [(7,), (1, 2)]


def test_read_groups_rejects_non_integer(tmp_path: Path) -> None:
    p = tmp_path / 'groups.txt'
    p.write_text('1 2\n3 x\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=r"groups.txt:2: person ids must be integers, got '3 x'"):
        ethucy.read_groups(p)


def test_read_obsmat_columns_and_errors(tmp_path: Path) -> None:
    p = tmp_path / 'obsmat.txt'
    p.write_text('780 1 8.5 0 3.5 1.6 0 0.2\n786 1 9.1 0 3.6 1.6 0 0.3\n', encoding='utf-8')
    obs = ethucy.read_obsmat(p)
    assert obs.frames.tolist() == [780, 786]
    assert obs.ids.tolist() == [1, 1]
    assert obs.xy.tolist() == [[8.5, 3.5], [9.1, 3.6]]
    p.write_text('780 1 8.5 0 3.5 1.6 0 0.2\n786 1 9.1 0 3.6\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=r'obsmat.txt:2: expected 8 columns .* got 5'):
        ethucy.read_obsmat(p)
    with pytest.raises(DatasetError, match=r'missing.txt: file not found'):
        ethucy.read_obsmat(tmp_path / 'missing.txt')


def test_read_vsp_parses_splines_and_comments(tmp_path: Path) -> None:
    p = tmp_path / 'annotation.vsp'
    p.write_text('2 - the number of splines\n2 - Num of control points\n'
                 '70.0 -35.0 0 -79.7 - (2D point, m_id)\n136.0 -23.0 37 -75.8 - (2D point, m_id)\n'
                 '1 - Num of control points\n-5 4 10 0\n', encoding='utf-8')
    splines = ethucy.read_vsp(p)
    assert [s.tolist() for s in splines] == [[[70.0, -35.0, 0.0], [136.0, -23.0, 37.0]], [[-5.0, 4.0, 10.0]]]
    p.write_text('1\n3\n1 2 0 0\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=r'truncated \(ended inside a spline\)'):
        ethucy.read_vsp(p)


def test_read_homography_rejects_wrong_shape(tmp_path: Path) -> None:
    p = tmp_path / 'H.txt'
    p.write_text('1 0\n0 1\n', encoding='utf-8')
    with pytest.raises(DatasetError, match=r'expected a 3x3 matrix, got shape \(2, 2\)'):
        ethucy.read_homography(p)


# --- projection and boxes -------------------------------------------------------------------------------------

def test_world_to_image_swaps_row_col_to_col_row() -> None:
    m = ethucy.world_to_image_from_h(H_ROWCOL)
    # H_ROWCOL: world x = (col - 20) / 40, world y = (row - 10) / 40
    px = ethucy.project(m, np.array([[1.0, 2.0], [0.0, 0.0]]))
    np.testing.assert_allclose(px, [[20 + 40 * 1.0, 10 + 40 * 2.0], [20.0, 10.0]])
    # and back: H @ (row, col, 1) gives the world point
    row_col = np.array([px[0, 1], px[0, 0], 1.0])
    w = H_ROWCOL @ row_col
    np.testing.assert_allclose(w[:2] / w[2], [1.0, 2.0])


def test_local_row_scale_affine_and_projective() -> None:
    m = ethucy.world_to_image_from_h(H_ROWCOL)
    np.testing.assert_allclose(ethucy.local_row_scale(m, np.array([[0.0, 0.0], [3.0, -1.0]])), [40.0, 40.0])
    persp = np.array([[30.0, 5.0, 100.0], [2.0, 25.0, 50.0], [0.01, 0.05, 1.0]])
    xy = np.array([[2.0, 3.0]])
    s = ethucy.local_row_scale(persp, xy)[0]
    # numeric check: the ground step that moves the image point along its row by 1e-4 px
    jac = np.empty((2, 2))
    eps = 1e-6
    for k in range(2):
        d = np.zeros((1, 2))
        d[0, k] = eps
        jac[:, k] = (ethucy.project(persp, xy + d) - ethucy.project(persp, xy - d))[0] / (2 * eps)
    step = np.linalg.solve(jac, [1.0, 0.0])
    assert s == pytest.approx(1.0 / np.linalg.norm(step), rel=1e-6)


def test_synthesise_boxes_stand_on_the_foot_point() -> None:
    m = ethucy.world_to_image_from_h(H_ROWCOL)
    box = ethucy.synthesise_boxes(m, np.array([[1.0, 2.0]]))[0]
    w, h = 0.5 * 40, 1.75 * 40 * 0.75
    np.testing.assert_allclose(box, [60.0 - w / 2, 90.0 - h, w, h])


def test_mot_frame_numbers_keep_gaps() -> None:
    frames = np.array([780, 786, 792, 1187, 1193, 1193])
    assert ethucy.frame_step(frames) == 6
    assert ethucy.mot_frame_numbers(frames, 6) == {780: 1, 786: 2, 792: 3, 1187: 69, 1193: 70}


def test_fit_homography_from_splines_recovers_the_true_one() -> None:
    width, height = 720, 576
    true = np.array([[-2.0, 46.0, -600.0], [38.5, 0.3, -14.0], [0.002, 0.001, 1.0]])  # world -> centred, y up
    rng = np.random.default_rng(3)
    frames, ids, xy, splines = [], [], [], []
    for pid in range(1, 13):
        start = rng.uniform(-4, 4, 2) + [0, 14]
        vel = rng.uniform(-1, 1, 2)
        f = np.arange(1, 200, 10)
        pts = start + np.outer((f - 1) / 25.0, vel)
        frames += f.tolist()
        ids += [pid] * len(f)
        xy.append(pts)
        c = ethucy.project(true, pts)
        splines.append(np.c_[c, f - 1])  # obsmat frame f is spline frame f - 1
    splines = [splines[k] for k in [0, 1, 2, 3, 4, 5, 6, 7, 11, 8, 9, 10]]  # ids after 8 are not in order
    obs = ethucy.Obsmat(np.array(frames), np.array(ids), np.vstack(xy))
    m, matched = ethucy.fit_homography_from_splines(obs, splines, width, height)
    assert matched == 12
    to_pixel = np.array([[1.0, 0, width / 2], [0, -1.0, height / 2], [0, 0, 1.0]])
    expected = to_pixel @ true
    np.testing.assert_allclose(m, expected / expected[2, 2], rtol=1e-6, atol=1e-6)


# --- conversion -------------------------------------------------------------------------------------------------

def test_convert_scene_boxes_and_group_labels(tmp_path: Path) -> None:
    rows = [(10, 1, 1.0, 1.0), (10, 2, 1.5, 1.0), (10, 3, 3.0, 3.0), (20, 1, 1.0, 1.2), (20, 2, 1.5, 1.2),
            (20, 4, 50.0, 50.0), (30, 3, 3.0, 3.2)]
    scene = write_scene(tmp_path / 'toy', rows, '1 2\n')
    conv = ethucy.convert_scene(scene, homography='h')  # 'auto' would refuse H.txt: 1 of 7 is outside
    assert conv.homography_source == 'H.txt'
    assert (conv.width, conv.height, conv.source_step, conv.first_source_frame) == (320, 240, 10, 10)
    assert conv.dropped_outside == 1 and conv.inside_fraction == pytest.approx(6 / 7)
    assert sorted(conv.frames) == [1, 2, 3]
    assert conv.labels == {1: {1: 1, 2: 1, 3: 2}, 2: {1: 1, 2: 1}, 3: {3: 2}}
    p = conv.frames[1].pedestrians[0]
    w, h = 20.0, 1.75 * 40 * 0.75
    assert (p.id, p.box.foot) == (1, pytest.approx((20 + 40, 10 + 40)))
    assert (p.box.w, p.box.h) == (pytest.approx(w), pytest.approx(h))

    out = tmp_path / 'out'
    ethucy.write_mot_sequence(conv, out, reference=scene / 'reference.png')
    info = read_seqinfo(out / 'seqinfo.ini')
    assert (info.name, info.frame_rate, info.width, info.height, info.length) == ('toy', 2.5, 320, 240, 3)
    back = read_mot_boxes(out / 'gt' / 'gt.txt')
    assert [f.ids() for f in back.values()] == [[1, 2, 3], [1, 2], [3]]
    assert back[1].pedestrians[0].box.h == pytest.approx(h)
    assert read_group_labels(out / 'groups.csv') == conv.labels
    assert (out / 'frames.csv').read_text(encoding='utf-8') == 'frame,source_frame\n1,10\n2,20\n3,30\n'
    assert (out / 'reference.png').is_file()
    seq = open_mot_sequence(out)  # the evaluation's reader opens it: img1/ holds the reference frame only
    assert (list(seq.images), seq.missing_frames, seq.width) == ([1], (2, 3), 320)
    assert [f.ids() for f in seq.boxes.values()] == [[1, 2, 3], [1, 2], [3]]


def test_convert_scene_auto_falls_back_to_spline_fit(tmp_path: Path) -> None:
    bad_h = np.array([[1.0, 0, 500.0], [0, 1.0, 500.0], [0, 0, 1.0]])  # projects everything off the image
    rows = [(f, pid, 0.1 * pid + 0.01 * f, 0.2 * pid) for pid in range(1, 10) for f in range(1, 100, 10)]
    scene = write_scene(tmp_path / 'ucy', rows, '1 2\n', h=bad_h, size=(720, 576))
    with pytest.raises(DatasetError, match=r'only 0% of positions project inside the image with H.txt'):
        ethucy.convert_scene(scene)
    true = np.array([[40.0, 0.0, -100.0], [0.0, 40.0, -50.0], [0.0, 0.0, 1.0]])
    lines = [f'{9}']
    for pid in range(1, 10):
        pts = [(0.1 * pid + 0.01 * f, 0.2 * pid, f - 1) for f in range(1, 100, 10)]
        lines.append(str(len(pts)))
        for x, y, f in pts:
            u, v = ethucy.project(true, np.array([[x, y]]))[0]
            lines.append(f'{u} {v} {f} 0.0 - (2D point, m_id)')
    (scene / 'annotation.vsp').write_text('\n'.join(lines) + '\n', encoding='utf-8')
    conv = ethucy.convert_scene(scene)
    assert conv.homography_source == 'annotation.vsp fit'
    foot = conv.frames[1].pedestrians[0].box.foot
    u, v = ethucy.project(true, np.array([[0.11, 0.2]]))[0]
    assert foot == pytest.approx((u + 360, 288 - v), abs=1e-4)
    with pytest.raises(DatasetError, match=r"homography source must be 'auto', 'h' or 'vsp', got 'x'"):
        ethucy.convert_scene(scene, homography='x')


def test_cli_converts_every_scene_below_a_root(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_scene(tmp_path / 'data' / 'A' / 'one', [(1, 1, 1.0, 1.0), (1, 2, 1.2, 1.0)], '1 2\n')
    write_scene(tmp_path / 'data' / 'B' / 'two', [(1, 1, 1.0, 1.0)], '')
    assert cli_main(['ethucy', str(tmp_path / 'data'), '--out', str(tmp_path / 'out')]) == 0
    out = capsys.readouterr().out
    assert 'one: 1 frames, 2 boxes, 1 group instances (size >= 2), homography from H.txt' in out
    assert (tmp_path / 'out' / 'one' / 'gt' / 'gt.txt').is_file()
    assert read_group_labels(tmp_path / 'out' / 'two' / 'groups.csv') == {1: {1: 1}}
    assert cli_main(['ethucy', str(tmp_path / 'out'), '--out', str(tmp_path / 'x')]) == 1
    assert 'no obsmat.txt in it or below it' in capsys.readouterr().err
    assert cli_main(['ethucy', str(tmp_path / 'data'), '--out', str(tmp_path / 'x'), '--height-m', '0']) == 1
    assert '--height-m must be positive, got 0.0' in capsys.readouterr().err


# --- the real scenes --------------------------------------------------------------------------------------------

@pytest.mark.parametrize(('scene', 'source', 'boxes', 'frames'), [
    ('ETH/seq_eth', 'H.txt', 8908, 1448),
    ('UCY/zara01', 'H.txt', 5018, 866),
    ('UCY/students03', 'annotation.vsp fit', 21777, 540),
])
def test_real_scene_projects_inside_the_reference_frame(scene: str, source: str, boxes: int, frames: int) -> None:
    if not (DATA / scene / 'obsmat.txt').is_file():
        pytest.skip(f'ETH/UCY data not found at {DATA / scene} (shared/data is not part of the repository)')
    conv = ethucy.convert_scene(DATA / scene)
    assert conv.homography_source == source
    assert conv.inside_fraction > 0.99
    assert sum(len(f.pedestrians) for f in conv.frames.values()) == boxes
    assert len(conv.frames) == frames
    grouped = {g for f in conv.labels.values() for g in f.values() if g <= len(ethucy.read_groups(
        DATA / scene / 'groups.txt'))}
    assert grouped  # human groups are present in the labels
    heights = np.array([p.box.h for f in conv.frames.values() for p in f.pedestrians])
    assert 20 < np.median(heights) < 120  # people are tens of pixels tall in these 640-720 px frames
