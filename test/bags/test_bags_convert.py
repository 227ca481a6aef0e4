"""Tests of zone_group_ros.bags.convert (and the convert / bag-info CLI): sequences -> MCAP bags -> read back."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from zone_group_ros.bags.convert import (
    TOPIC_CAMERA_INFO,
    TOPIC_COMPRESSED,
    TOPIC_GT_GROUPS,
    TOPIC_GT_PEDESTRIANS,
    TOPIC_RAW,
    convert_sequence,
    parse_frame_range,
)
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.datasets.groups_csv import read_group_labels, write_group_labels
from zone_group_ros.datasets.kitti import open_kitti_sequence
from zone_group_ros.datasets.mot import open_mot_sequence
from zone_group_ros.errors import BagError, DatasetError
from zone_group_ros.types import Box, Frame, Pedestrian

DATA = Path(__file__).parents[2] / '..' / 'shared' / 'data'
MOT17_02 = DATA / 'mot17' / 'MOT17-02-FRCNN'
KITTI = DATA / 'kitti-tracking' / 'training'


def make_sequence(root: Path, frames: int = 5, skip: tuple[int, ...] = (), size: tuple[int, int] = (64, 48),
                  fps: int = 25) -> Path:
    """A small MOT-format sequence with OpenCV JPEGs, gt.txt and groups.csv."""
    seq = root / 'SEQ-01'
    (seq / 'img1').mkdir(parents=True)
    (seq / 'gt').mkdir()
    w, h = size
    (seq / 'seqinfo.ini').write_text(
        f'[Sequence]\nname=SEQ-01\nimDir=img1\nframeRate={fps}\nseqLength={frames}\nimWidth={w}\n'
        f'imHeight={h}\nimExt=.jpg\n')
    rng = np.random.default_rng(0)
    for n in range(1, frames + 1):
        if n not in skip:
            cv2.imwrite(str(seq / 'img1' / f'{n:06d}.jpg'), rng.integers(0, 255, (h, w, 3), dtype=np.uint8))
    rows = []
    labels: dict[int, dict[int, int]] = {}
    for n in range(1, frames + 1):
        for pid in (1, 2, 3):
            rows.append(f'{n},{pid},{n + 0.5 * pid},{2 * pid},{4.25 + pid},{10 + n},1,1,{0.1 * pid}')
            labels.setdefault(n, {})[pid] = 1 if pid < 3 else 2
    (seq / 'gt' / 'gt.txt').write_text('\n'.join(rows) + '\n')
    write_group_labels(seq / 'groups.csv', labels)
    return seq


def read_back(bag: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with BagReader(bag) as reader:
        for m in reader.messages():
            out.setdefault(m.topic, []).append((m.timestamp, reader.deserialize(m)))
    return out


def stamp_ns(msg: object) -> int:
    st = msg.header.stamp  # type: ignore[attr-defined]
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def frame_of(msg: object, index: int) -> Frame:
    return Frame(index, [Pedestrian(int(p.id), Box(p.box.x, p.box.y, p.box.width, p.box.height), float(p.score),
                                    p.class_name, float(p.visibility)) for p in msg.pedestrians],  # type: ignore[attr-defined]
                 int(msg.image_width), int(msg.image_height))  # type: ignore[attr-defined]


def assert_round_trip(seq_dir: Path, bag: Path) -> None:
    """Every frame's image bytes, boxes and group labels in the bag equal the sequence's."""
    seq = open_mot_sequence(seq_dir)
    labels = read_group_labels(seq_dir / 'groups.csv')
    got = read_back(bag)
    n = len(seq.images)
    assert [len(got[t]) for t in (TOPIC_COMPRESSED, TOPIC_CAMERA_INFO, TOPIC_GT_PEDESTRIANS, TOPIC_GT_GROUPS)] == [n] * 4
    for i, frame_no in enumerate(sorted(seq.images)):
        expected_ns = round((frame_no - 1) / seq.frame_rate * 1e9)
        for topic in (TOPIC_COMPRESSED, TOPIC_CAMERA_INFO, TOPIC_GT_PEDESTRIANS, TOPIC_GT_GROUPS):
            t, msg = got[topic][i]
            assert t == expected_ns == stamp_ns(msg), topic
            assert msg.header.frame_id == 'camera'  # type: ignore[attr-defined]
        img = got[TOPIC_COMPRESSED][i][1]
        assert img.format == 'jpeg'  # type: ignore[attr-defined]
        assert bytes(img.data) == seq.images[frame_no].read_bytes()  # type: ignore[attr-defined]
        info = got[TOPIC_CAMERA_INFO][i][1]
        assert (info.width, info.height) == (seq.width, seq.height)  # type: ignore[attr-defined]
        ped_msg = got[TOPIC_GT_PEDESTRIANS][i][1]
        expected = seq.boxes.get(frame_no, Frame(frame_no, [], seq.width, seq.height))
        back_frame = frame_of(ped_msg, frame_no)
        assert (back_frame.image_width, back_frame.image_height) == (seq.width, seq.height)
        assert [(p.id, p.box, p.class_name) for p in back_frame.pedestrians] == \
            [(p.id, p.box, p.class_name) for p in expected.pedestrians]
        # score and visibility are float32 in the message
        assert [v for p in back_frame.pedestrians for v in (p.score, p.visibility)] == \
            pytest.approx([v for p in expected.pedestrians for v in (p.score, p.visibility)], rel=1e-6)
        groups = got[TOPIC_GT_GROUPS][i][1]
        back = {int(m): int(g.id) for g in groups.groups for m in g.member_ids}  # type: ignore[attr-defined]
        assert back == labels.get(frame_no, {})
        boxes = {p.id: p.box for p in expected.pedestrians}
        for g in groups.groups:  # type: ignore[attr-defined]
            union = Box.union([boxes[int(m)] for m in g.member_ids])
            assert (g.box.x, g.box.y, g.box.width, g.box.height) == (union.x, union.y, union.w, union.h)


def test_round_trip_fixture_sequence(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path)
    stats = convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag',
                             labels=read_group_labels(seq_dir / 'groups.csv'), progress=False)
    assert stats.frames == 5
    assert stats.messages == {TOPIC_COMPRESSED: 5, TOPIC_CAMERA_INFO: 5, TOPIC_GT_PEDESTRIANS: 5, TOPIC_GT_GROUPS: 5}
    assert_round_trip(seq_dir, tmp_path / 'bag')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['SEQ-01', 'bag']  # no temporary folder left
    assert sorted(p.name for p in (tmp_path / 'bag').iterdir()) == ['bag.mcap', 'metadata.yaml']


def test_round_trip_synthetic_sequence(tmp_path: Path) -> None:
    synth = pytest.importorskip('zone_group_ros.datasets.synth', reason='synthetic scene generator not available')
    seq_dir = tmp_path / 'synth'
    synth.generate_sequence(seq_dir, synth.SynthConfig(frames=12, width=320, height=240, seed=7))
    assert cli_main(['convert', 'mot17', str(seq_dir), '--out', str(tmp_path / 'bag'), '--quiet']) == 0
    assert_round_trip(seq_dir, tmp_path / 'bag')


def test_raw_images_and_stamp_offset(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path, frames=3)
    convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', raw_images=True, frame_id='cam0',
                     stamp_offset=100.0, progress=False)
    got = read_back(tmp_path / 'bag')
    assert TOPIC_GT_GROUPS not in got
    t, img = got[TOPIC_RAW][2]
    assert t == 100_080_000_000
    assert (img.width, img.height, img.encoding, img.step) == (64, 48, 'bgr8', 192)  # type: ignore[attr-defined]
    decoded = cv2.imread(str(seq_dir / 'img1' / '000003.jpg'))
    assert np.array_equal(np.asarray(img.data).reshape(48, 64, 3), decoded)  # type: ignore[attr-defined]
    assert img.header.frame_id == 'cam0'  # type: ignore[attr-defined]


def test_frame_range(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path, frames=6)
    stats = convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', frames='2:4', progress=False)
    assert stats.frames == 3
    got = read_back(tmp_path / 'bag')
    assert [t for t, _ in got[TOPIC_COMPRESSED]] == [40_000_000, 80_000_000, 120_000_000]


@pytest.mark.parametrize(('text', 'expected'), [
    (None, (None, None)), ('3:7', (3, 7)), ('3:', (3, None)), (':7', (None, 7)), ('5', (5, 5)),
])
def test_parse_frame_range(text: str | None, expected: tuple[int | None, int | None]) -> None:
    assert parse_frame_range(text) == expected


@pytest.mark.parametrize(('text', 'message'), [
    ('7:3', r"frame range '7:3': start 7 is after end 3"),
    ('a:b', r"frame range 'a:b' must look like A:B"),
    ('1:2:3', r"frame range '1:2:3' must look like A:B"),
])
def test_parse_frame_range_bad(text: str, message: str) -> None:
    with pytest.raises(DatasetError, match=message):
        parse_frame_range(text)


def test_missing_frame_in_explicit_range_is_an_error(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path, frames=6, skip=(3,))
    with pytest.raises(DatasetError, match=r'SEQ-01: frame 3 has no image \(missing frames in 1:6: 3\)'):
        convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', frames='1:6', progress=False)
    assert not (tmp_path / 'bag').exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['SEQ-01']


def test_missing_frame_skipped_without_range(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seq_dir = make_sequence(tmp_path, frames=6, skip=(3, 4))
    stats = convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', progress=True)
    assert stats.frames == 4 and stats.skipped_missing == (3, 4)
    assert 'warning: SEQ-01: 2 frames have no image: 3-4 (skipped)' in capsys.readouterr().err
    stats = convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag2', include_frames_without_images=True,
                             progress=False)
    got = read_back(tmp_path / 'bag2')
    assert len(got[TOPIC_COMPRESSED]) == 4 and len(got[TOPIC_GT_PEDESTRIANS]) == 6


def test_failure_leaves_no_bag(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path, frames=4)
    (seq_dir / 'img1' / '000002.jpg').write_bytes(b'not a jpeg')
    with pytest.raises(DatasetError, match=r'000002.jpg: not a readable image'):
        convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', raw_images=True, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['SEQ-01']


def test_existing_output_is_not_overwritten(tmp_path: Path) -> None:
    seq_dir = make_sequence(tmp_path, frames=2)
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match=r'bag exists already, not overwriting'):
        convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', progress=False)


def test_cli_convert_error_exit_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(['convert', 'mot17', str(tmp_path / 'nope'), '--out', str(tmp_path / 'bag')]) == 1
    assert 'zone-group convert: error: ' in capsys.readouterr().err


def test_cli_bag_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seq_dir = make_sequence(tmp_path, frames=5)
    assert cli_main(['convert', 'mot17', str(seq_dir), '--out', str(tmp_path / 'bag'), '--quiet']) == 0
    capsys.readouterr()
    assert cli_main(['bag-info', str(tmp_path / 'bag')]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == 'Files:             bag.mcap'
    assert out[2] == 'Storage id:        mcap'
    assert out[3] == 'ROS Distro:        jazzy'
    assert out[4] == 'Duration:          0.160000000s'
    assert out[7] == 'Messages:          20'
    assert out[8] == ('Topic information: Topic: /camera/camera_info          | Type: sensor_msgs/msg/CameraInfo | '
                      'Count: 5 | Serialization Format: cdr')
    assert 'Topic: /ground_truth/groups         | Type: zone_group_msgs/msg/GroupArray | Count: 5' in out[10]
    assert out[12] == 'Services:          0'


def test_metadata_yaml_is_rosbag2_jazzy(tmp_path: Path) -> None:
    from ruamel.yaml import YAML

    seq_dir = make_sequence(tmp_path, frames=2)
    convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', progress=False)
    meta = YAML(typ='safe').load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['bag.mcap']
    assert meta['message_count'] == 6
    topics = {t['topic_metadata']['name']: t['topic_metadata'] for t in meta['topics_with_message_count']}
    # the hash rosidl generated for our interface package (share/zone_group_msgs/msg/PedestrianArray.json)
    import json
    import sys
    generated = Path(sys.prefix) / 'share' / 'zone_group_msgs' / 'msg' / 'PedestrianArray.json'
    if generated.is_file():
        want = json.loads(generated.read_text())['type_hashes'][0]['hash_string']
        assert topics[TOPIC_GT_PEDESTRIANS]['type_description_hash'] == want


@pytest.mark.skipif(not MOT17_02.is_dir(), reason=f'real MOT17 data not found at {MOT17_02}')
def test_real_mot17_02(tmp_path: Path) -> None:
    stats = convert_sequence(open_mot_sequence(MOT17_02), tmp_path / 'bag', include_frames_without_images=True,
                             progress=False)
    assert stats.messages == {TOPIC_COMPRESSED: 4, TOPIC_CAMERA_INFO: 600, TOPIC_GT_PEDESTRIANS: 600}
    with BagReader(tmp_path / 'bag') as reader:
        total = 0
        for m in reader.messages([TOPIC_GT_PEDESTRIANS]):
            total += len(reader.deserialize(m).pedestrians)  # type: ignore[attr-defined]
        assert total == 30003
        first = next(reader.messages([TOPIC_COMPRESSED]))
        assert bytes(reader.deserialize(first).data) == (MOT17_02 / 'img1' / '000001.jpg').read_bytes()  # type: ignore[attr-defined]
        assert reader.end_ns == round(599 / 30 * 1e9)


@pytest.mark.skipif(not (KITTI / 'image_02' / '0016').is_dir(), reason=f'KITTI 0016 frames not found under {KITTI}')
def test_real_kitti_0016(tmp_path: Path) -> None:
    seq = open_kitti_sequence(KITTI / 'image_02' / '0016', KITTI / 'label_02' / '0016.txt',
                              KITTI / 'calib' / '0016.txt')
    stats = convert_sequence(seq, tmp_path / 'bag', progress=False)
    assert stats.frames == 3
    got = read_back(tmp_path / 'bag')
    assert [t for t, _ in got[TOPIC_COMPRESSED]] == [200_000_000, 700_000_000, 1_200_000_000]
    img = got[TOPIC_COMPRESSED][0][1]
    assert img.format == 'png'  # type: ignore[attr-defined]
    info = got[TOPIC_CAMERA_INFO][0][1]
    assert info.distortion_model == 'plumb_bob'  # type: ignore[attr-defined]
    assert list(info.k) == pytest.approx([707.0493, 0, 604.0814, 0, 707.0493, 180.5066, 0, 0, 1])  # type: ignore[attr-defined]
    assert frame_of(got[TOPIC_GT_PEDESTRIANS][1][1], 7).pedestrians == seq.boxes[7].pedestrians


def test_cli_warns_on_missing_gt(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seq_dir = make_sequence(tmp_path, frames=2)
    (seq_dir / 'gt' / 'gt.txt').unlink()
    assert cli_main(['convert', 'mot17', str(seq_dir), '--out', str(tmp_path / 'bag'), '--quiet', '--no-labels']) == 0
    err = capsys.readouterr().err
    assert f'warning: {seq_dir / "gt/gt.txt"}: no ground truth (missing or empty)' in err
    got = read_back(tmp_path / 'bag')
    assert [len(m.pedestrians) for _, m in got[TOPIC_GT_PEDESTRIANS]] == [0, 0]  # type: ignore[attr-defined]


def test_cli_kitti_missing_labels(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    images = tmp_path / 'image_02' / '0001'
    images.mkdir(parents=True)
    cv2.imwrite(str(images / '000000.png'), np.zeros((20, 30, 3), dtype=np.uint8))
    assert cli_main(['convert', 'kitti', '--images', str(images), '--labels', str(tmp_path / 'none.txt'),
                     '--out', str(tmp_path / 'bag')]) == 1
    assert 'none.txt: file not found' in capsys.readouterr().err
    assert cli_main(['convert', 'kitti', '--images', str(images), '--out', str(tmp_path / 'bag'), '--quiet']) == 0
    got = read_back(tmp_path / 'bag')
    assert got[TOPIC_COMPRESSED][0][1].format == 'png'  # type: ignore[attr-defined]


@pytest.mark.skipif(not (KITTI / 'label_02' / '0013.txt').is_file(), reason=f'KITTI 0013 labels not found under {KITTI}')
def test_real_kitti_0013_labels_only(tmp_path: Path) -> None:
    """KITTI 0013 has labels and calib but no frames here: a ground-truth-only bag at 10 fps."""
    seq = open_kitti_sequence(None, KITTI / 'label_02' / '0013.txt', KITTI / 'calib' / '0013.txt')
    with pytest.raises(DatasetError, match=r'0013: no frames to convert'):
        convert_sequence(seq, tmp_path / 'none', progress=False)
    stats = convert_sequence(seq, tmp_path / 'bag', include_frames_without_images=True, progress=False)
    assert stats.messages == {TOPIC_COMPRESSED: 0, TOPIC_CAMERA_INFO: 340, TOPIC_GT_PEDESTRIANS: 340}
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.end_ns == 33_900_000_000
        types: dict[str, int] = {}
        for m in reader.messages([TOPIC_GT_PEDESTRIANS]):
            for p in reader.deserialize(m).pedestrians:  # type: ignore[attr-defined]
                types[p.class_name] = types.get(p.class_name, 0) + 1
    assert types['Pedestrian'] == 929 and types['Person'] == 167 and sum(types.values()) == 2410


def test_mcap_is_valid_for_other_readers(tmp_path: Path) -> None:
    """The MCAP file as the mcap library (not rosbags) sees it: ros2 profile, ros2msg schemas, cdr channels."""
    from mcap.reader import make_reader

    seq_dir = make_sequence(tmp_path, frames=3)
    convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', labels=read_group_labels(seq_dir / 'groups.csv'),
                     progress=False)
    with (tmp_path / 'bag' / 'bag.mcap').open('rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 12
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            'sensor_msgs/msg/CompressedImage': 'ros2msg', 'sensor_msgs/msg/CameraInfo': 'ros2msg',
            'zone_group_msgs/msg/PedestrianArray': 'ros2msg', 'zone_group_msgs/msg/GroupArray': 'ros2msg'}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        schema = next(s for s in summary.schemas.values() if s.name == 'zone_group_msgs/msg/GroupArray')
        assert b'MSG: zone_group_msgs/Group' in schema.data and b'MSG: zone_group_msgs/ImageBox' in schema.data
        assert sum(1 for _ in reader.iter_messages()) == 12
