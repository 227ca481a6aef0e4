"""Tests of the dataset readers and writers: zone_group_ros.datasets.mot, .kitti, .groups_csv, .sequence."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from zone_group_ros.datasets.groups_csv import read_group_labels, write_group_labels
from zone_group_ros.datasets.kitti import open_kitti_sequence, read_kitti_boxes, read_kitti_calib
from zone_group_ros.datasets.mot import SeqInfo, open_mot_sequence, read_mot_boxes, read_seqinfo, write_mot_boxes
from zone_group_ros.datasets.sequence import frame_ranges
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian

DATA = Path(__file__).parents[2] / '..' / 'shared' / 'data'
MOT17_02 = DATA / 'mot17' / 'MOT17-02-FRCNN'
KITTI = DATA / 'kitti-tracking' / 'training'

SEQINFO = """[Sequence]
name=TEST-01
imDir=img1
frameRate=25
seqLength=4
imWidth=64
imHeight=48
imExt=.jpg
"""


def make_mot_sequence(root: Path, frames: int = 4, skip: tuple[int, ...] = ()) -> Path:
    """A tiny MOT-format sequence: seqinfo.ini, img1/ JPEGs written by OpenCV, gt/gt.txt."""
    seq = root / 'TEST-01'
    (seq / 'img1').mkdir(parents=True)
    (seq / 'gt').mkdir()
    (seq / 'seqinfo.ini').write_text(SEQINFO.replace('seqLength=4', f'seqLength={frames}'))
    for n in range(1, frames + 1):
        if n not in skip:
            img = np.full((48, 64, 3), 10 * n, dtype=np.uint8)
            cv2.imwrite(str(seq / 'img1' / f'{n:06d}.jpg'), img)
    rows = [f'{n},{pid},{10 + n},{5 + pid},8,20,1,1,0.5' for n in range(1, frames + 1) for pid in (1, 2)]
    (seq / 'gt' / 'gt.txt').write_text('\n'.join(rows) + '\n')
    return seq


# --- seqinfo ------------------------------------------------------------------------------------------------------

def test_read_seqinfo(tmp_path: Path) -> None:
    (tmp_path / 'seqinfo.ini').write_text(SEQINFO)
    assert read_seqinfo(tmp_path) == SeqInfo('TEST-01', 25.0, 64, 48, 4, 'img1', '.jpg')


def test_read_seqinfo_missing_key(tmp_path: Path) -> None:
    (tmp_path / 'seqinfo.ini').write_text(SEQINFO.replace('frameRate=25\n', ''))
    with pytest.raises(DatasetError, match=r'seqinfo.ini: \[Sequence\] has no frameRate'):
        read_seqinfo(tmp_path / 'seqinfo.ini')


def test_read_seqinfo_not_a_number(tmp_path: Path) -> None:
    (tmp_path / 'seqinfo.ini').write_text(SEQINFO.replace('imWidth=64', 'imWidth=wide'))
    with pytest.raises(DatasetError, match="imWidth='wide' is not a number"):
        read_seqinfo(tmp_path)


def test_read_seqinfo_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r'seqinfo.ini not found'):
        read_seqinfo(tmp_path)


# --- MOT boxes ----------------------------------------------------------------------------------------------------

def test_read_mot_gt_rows(tmp_path: Path) -> None:
    gt = tmp_path / 'gt.txt'
    gt.write_text('2,7,1.5,2,30,60,1,1,0.25\n1,3,10,20,5,6,0,7,1\n1,4,11,21,5,6,1,1,0.5\n')
    frames = read_mot_boxes(gt, 1920, 1080)
    assert list(frames) == [1, 2]
    assert frames[1].ids() == [3, 4]
    assert frames[1].image_width == 1920 and frames[1].image_height == 1080
    assert frames[1].pedestrians[0] == Pedestrian(3, Box(10, 20, 5, 6), 0.0, '7', 1.0)
    assert frames[2].pedestrians == [Pedestrian(7, Box(1.5, 2, 30, 60), 1.0, '1', 0.25)]


def test_read_mot_det_without_class(tmp_path: Path) -> None:
    det = tmp_path / 'det.txt'
    det.write_text('5,-1,1,2,3,4,0.9\n5,-1,1,2,3,4,0.8,-1,-1,-1\n')
    frames = read_mot_boxes(det)
    assert frames[5].pedestrians == [Pedestrian(-1, Box(1, 2, 3, 4), 0.9, '-1', -1.0),
                                     Pedestrian(-1, Box(1, 2, 3, 4), 0.8, '-1', -1.0)]


@pytest.mark.parametrize(('line', 'message'), [
    ('1,2,3,4,5', r'gt.txt:2: expected 7 to 10 comma-separated columns .* got 5'),
    ('1,2,3,4,x,6,1,1,1', r"gt.txt:2: w 'x' is not a number"),
    ('0,2,3,4,5,6,1,1,1', r'gt.txt:2: frame 0 is below 1'),
    ('1,2,3,4,0,6,1,1,1', r'gt.txt:2: box size 0x6 is not positive'),
    ('1,2,3,4,5,6,1,42,1', r'gt.txt:2: unknown MOT class 42'),
    ('1.5,2,3,4,5,6,1,1,1', r"gt.txt:2: frame '1.5' is not an integer"),
    ('1,2,3,4,5,nan,1,1,1', r"gt.txt:2: h 'nan' is not finite"),
])
def test_read_mot_bad_lines(tmp_path: Path, line: str, message: str) -> None:
    gt = tmp_path / 'gt.txt'
    gt.write_text(f'1,1,1,1,1,1,1,1,1\n{line}\n')
    with pytest.raises(DatasetError, match=message):
        read_mot_boxes(gt)


def test_read_mot_truncated_last_line(tmp_path: Path) -> None:
    gt = tmp_path / 'gt.txt'
    gt.write_text('1,1,1,1,1,1,1,1,1\n2,1,1,1')
    with pytest.raises(DatasetError, match=r'gt.txt:2: expected 7 to 10 .* got 4'):
        read_mot_boxes(gt)


def test_read_mot_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r'gt.txt: file not found'):
        read_mot_boxes(tmp_path / 'gt.txt')


def test_write_then_read_mot_boxes(tmp_path: Path) -> None:
    frames = {
        3: Frame(3, [Pedestrian(1, Box(0.1, 2.25, 30.5, 61.0), visibility=0.75), Pedestrian(2, Box(5, 6, 7, 8))]),
        1: Frame(1, [Pedestrian(9, Box(1 / 3, 2 / 3, 10, 20))]),
    }
    path = tmp_path / 'out' / 'gt.txt'
    write_mot_boxes(path, frames)
    assert path.read_text().splitlines()[0] == f'1,9,{1 / 3!r},{2 / 3!r},10,20,1,1,1'
    back = read_mot_boxes(path)
    assert list(back) == [1, 3]
    assert back[3].pedestrians == [Pedestrian(1, Box(0.1, 2.25, 30.5, 61.0), 1.0, '1', 0.75),
                                   Pedestrian(2, Box(5, 6, 7, 8), 1.0, '1', 1.0)]
    assert back[1].pedestrians[0].box == Box(1 / 3, 2 / 3, 10, 20)


# --- MOT sequence folders -----------------------------------------------------------------------------------------

def test_open_mot_sequence(tmp_path: Path) -> None:
    seq = open_mot_sequence(make_mot_sequence(tmp_path))
    assert (seq.name, seq.frame_rate, seq.width, seq.height, seq.first_frame, seq.length) == \
        ('TEST-01', 25.0, 64, 48, 1, 4)
    assert sorted(seq.images) == [1, 2, 3, 4]
    assert seq.images[2].name == '000002.jpg'
    assert seq.missing_frames == ()
    assert seq.boxes[4].ids() == [1, 2]
    assert seq.stamp(1) == 0.0 and seq.stamp(3) == pytest.approx(0.08)


def test_open_mot_sequence_reports_missing_frames(tmp_path: Path) -> None:
    seq = open_mot_sequence(make_mot_sequence(tmp_path, frames=6, skip=(2, 5, 6)))
    assert sorted(seq.images) == [1, 3, 4]
    assert seq.missing_frames == (2, 5, 6)
    assert frame_ranges(seq.missing_frames) == '2, 5-6'


def test_open_mot_sequence_gt_beyond_length(tmp_path: Path) -> None:
    root = make_mot_sequence(tmp_path)
    with (root / 'gt' / 'gt.txt').open('a') as fh:
        fh.write('9,1,1,1,1,1,1,1,1\n')
    with pytest.raises(DatasetError, match=r'gt.txt: frames 9 are beyond seqLength=4'):
        open_mot_sequence(root)


def test_open_mot_sequence_without_gt(tmp_path: Path) -> None:
    root = make_mot_sequence(tmp_path)
    (root / 'gt' / 'gt.txt').unlink()
    assert open_mot_sequence(root).boxes == {}
    with pytest.raises(DatasetError, match=r'det/det.txt: file not found'):
        open_mot_sequence(root, gt_file='det/det.txt')


def test_open_mot_sequence_no_images(tmp_path: Path) -> None:
    root = make_mot_sequence(tmp_path, skip=(1, 2, 3, 4))
    with pytest.raises(DatasetError, match=r'img1: no images 000001.jpg..000004.jpg'):
        open_mot_sequence(root)


def test_frame_ranges() -> None:
    assert frame_ranges([]) == ''
    assert frame_ranges([7, 3, 8, 9, 1]) == '1, 3, 7-9'


# --- KITTI ----------------------------------------------------------------------------------------------------------

KITTI_ROW = '{f} {i} {t} 0 0 -1.0 {x1} 10.0 {x2} 50.0 1.7 0.6 0.8 1.0 1.5 10.0 0.0'


def test_read_kitti_boxes(tmp_path: Path) -> None:
    path = tmp_path / '0000.txt'
    path.write_text('\n'.join([
        KITTI_ROW.format(f=0, i=-1, t='DontCare', x1=1.0, x2=5.5),
        KITTI_ROW.format(f=0, i=3, t='Pedestrian', x1=100.25, x2=120.5),
        KITTI_ROW.format(f=2, i=4, t='Person', x1=10, x2=30),
    ]) + '\n')
    frames = read_kitti_boxes(path, 1242, 375)
    assert list(frames) == [0, 2]
    assert frames[0].pedestrians == [Pedestrian(-1, Box(1.0, 10.0, 4.5, 40.0), 1.0, 'DontCare', -1.0),
                                     Pedestrian(3, Box(100.25, 10.0, 20.25, 40.0), 1.0, 'Pedestrian', -1.0)]
    assert frames[2].pedestrians[0].class_name == 'Person'
    assert frames[2].image_width == 1242


@pytest.mark.parametrize(('line', 'message'), [
    ('0 1 Pedestrian 0 0', r'0000.txt:1: expected 17 space-separated columns .* got 5'),
    (KITTI_ROW.format(f=0, i=1, t='Alien', x1=1, x2=2), r"0000.txt:1: unknown KITTI type 'Alien'"),
    (KITTI_ROW.format(f=0, i=1, t='Car', x1=5, x2=2), r'0000.txt:1: box \(5, 10, 2, 50\) has x2 <= x1'),
    (KITTI_ROW.format(f=-1, i=1, t='Car', x1=1, x2=2), r'0000.txt:1: frame -1 is negative'),
])
def test_read_kitti_bad_lines(tmp_path: Path, line: str, message: str) -> None:
    path = tmp_path / '0000.txt'
    path.write_text(line + '\n')
    with pytest.raises(DatasetError, match=message):
        read_kitti_boxes(path)


def test_read_kitti_calib(tmp_path: Path) -> None:
    p2 = ' '.join(str(v) for v in [700.0, 0, 600, 45, 0, 700, 170, 0.2, 0, 0, 1, 0.003])
    path = tmp_path / 'calib.txt'
    path.write_text(f'P2: {p2}\nR_rect 1 0 0 0 1 0 0 0 1\n')
    calib = read_kitti_calib(path)
    assert calib.k2.tolist() == [[700.0, 0.0, 600.0], [0.0, 700.0, 170.0], [0.0, 0.0, 1.0]]
    assert calib.matrices['R_rect'].shape == (3, 3)
    path.write_text('P2: 1 2 3\n')
    with pytest.raises(DatasetError, match=r'calib.txt:1: P2 has 3 values, expected 12'):
        read_kitti_calib(path)


def test_open_kitti_sequence(tmp_path: Path) -> None:
    images = tmp_path / 'image_02' / '0007'
    images.mkdir(parents=True)
    for n in (0, 2):
        cv2.imwrite(str(images / f'{n:06d}.png'), np.zeros((30, 40, 3), dtype=np.uint8))
    labels = tmp_path / '0007.txt'
    labels.write_text(KITTI_ROW.format(f=3, i=1, t='Pedestrian', x1=1, x2=9) + '\n')
    seq = open_kitti_sequence(images, labels)
    assert (seq.name, seq.frame_rate, seq.width, seq.height, seq.first_frame, seq.length) == \
        ('0007', 10.0, 40, 30, 0, 4)
    assert sorted(seq.images) == [0, 2]
    assert seq.missing_frames == (1, 3)
    assert seq.boxes[3].image_width == 40
    assert seq.stamp(3) == pytest.approx(0.3)


def test_open_kitti_sequence_needs_input() -> None:
    with pytest.raises(DatasetError, match='needs an image folder, a label file or both'):
        open_kitti_sequence(None, None)


# --- group labels ---------------------------------------------------------------------------------------------------

def test_group_labels_round_trip(tmp_path: Path) -> None:
    labels = {2: {5: 1, 3: 0}, 1: {3: 0, 5: 0}}
    path = tmp_path / 'groups.csv'
    write_group_labels(path, labels)
    assert path.read_text() == 'frame,id,group\n1,3,0\n1,5,0\n2,3,0\n2,5,1\n'
    assert read_group_labels(path) == {1: {3: 0, 5: 0}, 2: {3: 0, 5: 1}}


@pytest.mark.parametrize(('text', 'message'), [
    ('frame,id\n1,2\n', r"groups.csv:1: header must be frame,id,group, got 'frame,id'"),
    ('frame,id,group\n1,2\n', r'groups.csv:2: expected 3 fields frame,id,group, got 2'),
    ('frame,id,group\n1,2,a\n', r"groups.csv:2: group 'a' is not a number"),
    ('frame,id,group\n1,2,0\n1,2,1\n', r'groups.csv:3: pedestrian 2 appears twice in frame 1'),
])
def test_group_labels_bad(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / 'groups.csv'
    path.write_text(text)
    with pytest.raises(DatasetError, match=message):
        read_group_labels(path)


# --- real data --------------------------------------------------------------------------------------------------------

@pytest.mark.skipif(not MOT17_02.is_dir(), reason=f'real MOT17 data not found at {MOT17_02}')
def test_real_mot17_02() -> None:
    seq = open_mot_sequence(MOT17_02)
    assert (seq.name, seq.frame_rate, seq.width, seq.height, seq.length) == ('MOT17-02-FRCNN', 30.0, 1920, 1080, 600)
    assert sorted(seq.images) == [1, 2, 3, 4]
    assert frame_ranges(seq.missing_frames) == '5-600'
    assert len(seq.boxes) == 600
    assert sum(len(f.pedestrians) for f in seq.boxes.values()) == 30003  # one row per line of gt.txt
    first = seq.boxes[1].pedestrians[0]
    assert first == Pedestrian(1, Box(912, 484, 97, 109), 0.0, '7', 1.0)
    assert seq.boxes[1].image_width == 1920


@pytest.mark.skipif(not (KITTI / 'label_02' / '0013.txt').is_file(), reason=f'KITTI labels not found under {KITTI}')
def test_real_kitti_0013_labels() -> None:
    frames = read_kitti_boxes(KITTI / 'label_02' / '0013.txt')
    assert len(frames) == 340
    assert min(frames) == 0
    types: dict[str, int] = {}
    for f in frames.values():
        for p in f.pedestrians:
            types[p.class_name] = types.get(p.class_name, 0) + 1
    assert types == {'Car': 55, 'Cyclist': 237, 'DontCare': 935, 'Misc': 18, 'Pedestrian': 929, 'Person': 167,
                     'Van': 69}


@pytest.mark.skipif(not (KITTI / 'image_02' / '0016').is_dir(), reason=f'KITTI 0016 frames not found under {KITTI}')
def test_real_kitti_0016_sequence() -> None:
    seq = open_kitti_sequence(KITTI / 'image_02' / '0016', KITTI / 'label_02' / '0016.txt',
                              KITTI / 'calib' / '0016.txt')
    assert (seq.width, seq.height) == (1224, 370)
    assert sorted(seq.images) == [2, 7, 12]
    assert seq.length == 209
    assert seq.calib_path is not None and read_kitti_calib(seq.calib_path).k2[0, 0] == pytest.approx(707.0493)


def test_kitti_pedestrian_types() -> None:
    from zone_group_ros.datasets.kitti import kitti_pedestrian_types

    assert kitti_pedestrian_types() == frozenset({'Pedestrian'})
    assert kitti_pedestrian_types(include_sitting=True) == frozenset({'Pedestrian', 'Person', 'Person_sitting'})
