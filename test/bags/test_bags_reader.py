"""Tests of zone_group_ros.bags.reader / writer / typestore: good bags, rosbag2 sqlite3 bags and bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from zone_group_ros.bags.reader import BagReader
from zone_group_ros.bags.typestore import find_msg_file, make_typestore
from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.errors import BagError

STRING = 'std_msgs/msg/String'


def string_bag(path: Path, n: int = 10, flush_each: bool = False, atomic: bool = True) -> list[bytes]:
    """A bag with ``n`` std_msgs/String messages on /chatter at t = i * 0.1 s; returns the payloads."""
    store = make_typestore()
    payloads = []
    with BagWriter(path, atomic=atomic, typestore=store) as bag:
        bag.add_topic('/chatter', STRING)
        for i in range(n):
            raw = bytes(store.serialize_cdr(store.types[STRING](data=f'hello {i}' * 20), STRING))
            payloads.append(raw)
            bag.write('/chatter', i * 100_000_000, raw)
            if flush_each:
                bag.flush()
    return payloads


def test_read_written_bag(tmp_path: Path) -> None:
    payloads = string_bag(tmp_path / 'bag')
    with BagReader(tmp_path / 'bag') as reader:
        assert not reader.truncated and reader.warnings == []
        assert reader.storage == 'mcap'
        assert reader.message_count == 10
        assert (reader.start_ns, reader.end_ns, reader.duration_ns) == (0, 900_000_000, 900_000_000)
        info = reader.topics['/chatter']
        assert (info.msgtype, info.count) == (STRING, 10)
        assert info.msgdef == find_msg_file(STRING).read_text()  # the .msg file, as rosbag2 embeds it
        msgs = list(reader.messages())
        assert [m.data for m in msgs] == payloads
        assert [m.timestamp for m in reader.messages(start_ns=750_000_000)] == [800_000_000, 900_000_000]
        assert reader.deserialize(msgs[3]).data == 'hello 3' * 20  # type: ignore[attr-defined]


def test_read_single_mcap_file(tmp_path: Path) -> None:
    payloads = string_bag(tmp_path / 'bag')
    with BagReader(tmp_path / 'bag' / 'bag.mcap') as reader:
        assert not reader.truncated
        assert [m.data for m in reader.messages()] == payloads


def test_unknown_topic(tmp_path: Path) -> None:
    string_bag(tmp_path / 'bag', n=1)
    with BagReader(tmp_path / 'bag') as reader, pytest.raises(BagError, match=r'no topic /nope in the bag \(topics: /chatter\)'):
        list(reader.messages(['/nope']))


def test_rosbag2_sqlite3_bag(tmp_path: Path) -> None:
    """A bag as rosbag2's default sqlite3 storage writes it (here written by rosbags)."""
    store = make_typestore()
    with Writer(tmp_path / 'sq', version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection('/chatter', STRING, typestore=store)
        for i in range(3):
            writer.write(conn, 5_000 + i, store.serialize_cdr(store.types[STRING](data=str(i)), STRING))
    with BagReader(tmp_path / 'sq') as reader:
        assert reader.storage == 'sqlite3'
        assert reader.message_count == 3
        assert [reader.deserialize(m).data for m in reader.messages()] == ['0', '1', '2']  # type: ignore[attr-defined]


def test_truncated_mcap_is_read_up_to_the_damage(tmp_path: Path) -> None:
    payloads = string_bag(tmp_path / 'bag', flush_each=True)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    (tmp_path / 'bag' / 'metadata.yaml').unlink()  # as a killed recorder leaves it
    data = mcap.read_bytes()
    # cut inside the 10th chunk: everything after the 9th chunk's end is lost
    cut = data.rfind(b'hello 9') + 5
    mcap.write_bytes(data[:cut])
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.truncated
        assert reader.message_count == 9
        assert reader.topics['/chatter'].count == 9
        assert reader.warnings[0].startswith(f'{tmp_path / "bag"}: bag is damaged or incomplete (')
        assert reader.warnings[0].endswith('read 9 messages that are intact')
        assert 'stopped reading after 9 messages' in reader.warnings[1]
        assert [m.data for m in reader.messages()] == payloads[:9]
        assert reader.deserialize(next(reader.messages())).data == 'hello 0' * 20  # type: ignore[attr-defined]


def test_truncated_mcap_with_metadata(tmp_path: Path) -> None:
    """metadata.yaml present but the MCAP has lost its footer: rosbags refuses, the fallback reads it."""
    payloads = string_bag(tmp_path / 'bag', flush_each=True)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:data.rfind(b'hello 9') + 5])
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.truncated
        assert [m.data for m in reader.messages()] == payloads[:9]


def test_bag_info_on_truncated_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    string_bag(tmp_path / 'bag', flush_each=True)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    mcap.write_bytes(mcap.read_bytes()[:-200])
    assert cli_main(['bag-info', str(tmp_path / 'bag')]) == 0
    captured = capsys.readouterr()
    assert 'Storage id:        mcap  (truncated: damaged or incomplete, read up to the damage)' in captured.out
    assert 'Messages:          10' in captured.out
    assert 'warning: ' in captured.err


def test_empty_file(tmp_path: Path) -> None:
    (tmp_path / 'x.mcap').write_bytes(b'')
    with pytest.raises(BagError, match=r'x.mcap: empty file, not a bag'):
        BagReader(tmp_path / 'x.mcap')
    (tmp_path / 'bag').mkdir()
    (tmp_path / 'bag' / 'bag.mcap').write_bytes(b'')
    with pytest.raises(BagError, match=r'bag.mcap: empty file, not a bag'):
        BagReader(tmp_path / 'bag')


def test_not_a_bag(tmp_path: Path) -> None:
    (tmp_path / 'x.mcap').write_bytes(b'hello world, not mcap')
    with pytest.raises(BagError, match=r'x.mcap: not an MCAP file \(bad magic\)'):
        BagReader(tmp_path / 'x.mcap')
    (tmp_path / 'dir').mkdir()
    with pytest.raises(BagError, match=r'dir: not a bag: no metadata.yaml and no .mcap file'):
        BagReader(tmp_path / 'dir')
    with pytest.raises(BagError, match=r'nothing: no such bag'):
        BagReader(tmp_path / 'nothing')
    (tmp_path / 'x.txt').write_text('x')
    with pytest.raises(BagError, match=r'x.txt: not a bag: expected a rosbag2 folder or a .mcap/.db3 file'):
        BagReader(tmp_path / 'x.txt')


def test_bad_metadata(tmp_path: Path) -> None:
    string_bag(tmp_path / 'bag', n=1)
    (tmp_path / 'bag' / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 42\n')
    # rosbags refuses the metadata; the MCAP it names is intact and still readable
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.message_count == 1


def test_unknown_custom_type_without_definition(tmp_path: Path) -> None:
    """A bag whose topic type has no embedded definition and is not installed: raw access works, decoding fails."""
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/secret', 'secret_msgs/msg/Thing', msgdef='', rihs01='RIHS01_' + '0' * 64)
        writer.write(conn, 1, b'\x00\x01\x00\x00\x05\x00\x00\x00')
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.topics['/secret'].msgdef == ''
        msg = next(reader.messages())
        assert msg.data == b'\x00\x01\x00\x00\x05\x00\x00\x00'
        with pytest.raises(BagError, match=r'message type secret_msgs/msg/Thing is not known: no definition in '
                                           r'the bag and no share/secret_msgs/msg/Thing.msg under'):
            reader.deserialize(msg)


def test_custom_type_from_embedded_definition(tmp_path: Path) -> None:
    """A type that is not installed but whose definition the bag carries decodes."""
    from rosbags.typesys import get_types_from_msg

    store = make_typestore()
    store.register(get_types_from_msg('int32 a\nstring b', 'other_msgs/msg/Pair'))
    with BagWriter(tmp_path / 'bag', typestore=store) as bag:
        bag.add_topic('/pair', 'other_msgs/msg/Pair')
        bag.write_message('/pair', 7, store.types['other_msgs/msg/Pair'](a=3, b='x'))
    with BagReader(tmp_path / 'bag') as reader:
        obj = reader.deserialize(next(reader.messages()))
        assert (obj.a, obj.b) == (3, 'x')  # type: ignore[attr-defined]


def test_writer_refuses_existing_and_aborts_cleanly(tmp_path: Path) -> None:
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match=r'bag exists already, not overwriting'):
        BagWriter(tmp_path / 'bag')
    shutil.rmtree(tmp_path / 'bag')
    with pytest.raises(RuntimeError, match='boom'), BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/chatter', STRING)
        raise RuntimeError('boom')
    assert list(tmp_path.iterdir()) == []


def test_writer_errors(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/chatter', STRING)
        with pytest.raises(BagError, match=r'topic /chatter added twice'):
            bag.add_topic('/chatter', STRING)
        with pytest.raises(BagError, match=r'topic /other was not added to'):
            bag.write('/other', 0, b'')
        with pytest.raises(BagError, match=r'message type nope_msgs/msg/X is not known'):
            bag.add_topic('/x', 'nope_msgs/msg/X')


def test_typestore_has_our_types() -> None:
    store = make_typestore()
    for name in ('ImageBox', 'Pedestrian', 'PedestrianArray', 'Group', 'GroupArray'):
        assert f'zone_group_msgs/msg/{name}' in store.fielddefs
    assert find_msg_file('zone_group_msgs/msg/Group') is not None
    assert find_msg_file('nope_msgs/msg/X') is None
    with pytest.raises(BagError, match=r"message type must look like pkg/msg/Name, got 'bad'"):
        find_msg_file('bad')
