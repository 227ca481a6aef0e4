"""Bags know the upstream types zone_group_ros reads (vision_msgs/Detection2DArray, tf2_msgs/TFMessage): their
definitions come from the install (or msg_defs_upstream/ in the source tree), and the RIHS01 hash rosbags
computes from them is the one rosidl generated, so a recorded topic matches a real ROS graph's type."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.bags import typestore
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.bags.typestore import ensure_types, find_msg_file, installed_type_hash, make_typestore, type_hash
from zone_group_ros.bags.writer import BagWriter

TYPES = ('vision_msgs/msg/Detection2DArray', 'tf2_msgs/msg/TFMessage')


@pytest.mark.parametrize('msgtype', TYPES)
def test_definitions_are_found_without_an_install(msgtype: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(typestore, 'prefixes', list)  # nothing installed: the source tree's copies
    path = find_msg_file(msgtype)
    assert path is not None and 'msg_defs_upstream' in path.parts
    assert path.read_text() == (Path(__file__).resolve().parents[2] / 'msg_defs_upstream' / msgtype.split('/')[0]
                                / 'msg' / f"{msgtype.split('/')[2]}.msg").read_text()


@pytest.mark.parametrize('msgtype', TYPES)
def test_hash_from_the_definitions_is_rosidls(msgtype: str, monkeypatch: pytest.MonkeyPatch) -> None:
    built = installed_type_hash(msgtype)
    if not built:
        pytest.skip(f'{msgtype} is not installed (make setup builds it)')
    store = make_typestore()
    ensure_types(store, [msgtype])
    monkeypatch.setattr(typestore, 'installed_type_hash', lambda _: '')  # computed by rosbags from the .msg files
    assert type_hash(msgtype, store) == built  # == what rosidl generated at build time


def test_a_detection_bag_round_trips(tmp_path: Path) -> None:
    store = make_typestore()
    ensure_types(store, [TYPES[0]])
    cls = store.types[TYPES[0]]
    header_cls = store.types['std_msgs/msg/Header']
    stamp = store.types['builtin_interfaces/msg/Time'](sec=7, nanosec=9)
    msg = cls(header=header_cls(stamp=stamp, frame_id='cam'), detections=[])
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/cam1/detections', TYPES[0])
        bag.write('/cam1/detections', 7_000_000_009, store.serialize_cdr(msg, TYPES[0]))
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.topics['/cam1/detections'].msgtype == TYPES[0]
        got = [reader.deserialize(m) for m in reader.messages(['/cam1/detections'])]
    assert [(g.header.stamp.sec, g.header.frame_id) for g in got] == [(7, 'cam')]  # type: ignore[attr-defined]
