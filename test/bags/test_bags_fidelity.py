"""Bags as rosbag2 Jazzy writes and reads them, and every unreadable bag as one clear error (issue 13).

- Foxy-era folder bags (metadata version 4, rosbag2's own ``talker`` test bag layout) whose metadata.yaml
  QoS strings differ from the storage file's: all 20 messages are read (rosbags alone reads none);
- what the writer writes: ros_distro, offered_qos_profiles and topic_type_hash (metadata.yaml and MCAP
  channel metadata), publish times, chunk CRCs (a bit flip is an error, not garbage);
- type hashes as rosidl computes them (``char``), the full ``.msg`` grammar (bounded sequences, wstring);
- damaged input: one ``zone-group X: error: ...`` line, never a traceback, never an empty success.
"""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.typesys import get_types_from_msg
from ruamel.yaml import YAML
from test_bags_reader import STRING, string_bag

from zone_group_ros.bags.reader import BagReader, normalize_qos
from zone_group_ros.bags.typestore import (
    ensure_types,
    installed_type_hash,
    make_typestore,
    message_definition,
    type_hash,
)
from zone_group_ros.bags.writer import BagWriter
from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.errors import BagError, DatasetError

LOG = 'rcl_interfaces/msg/Log'
INFINITE = (9223372036, 854775807)


def _qos_v4(deadline: tuple[int, int] = (0, 0), durability: int = 2, lifespan: tuple[int, int] = (0, 0)) -> str:
    """A Foxy-era (metadata v4, integer enums) offered_qos_profiles string."""
    return (f'- history: 3\n  depth: 0\n  reliability: 1\n  durability: {durability}\n  deadline:\n'
            f'    sec: {deadline[0]}\n    nsec: {deadline[1]}\n  lifespan:\n    sec: {lifespan[0]}\n'
            f'    nsec: {lifespan[1]}\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
            f'  avoid_ros_namespace_conventions: false')


FOXY_INF = (2147483647, 4294967295)  # what Fast-RTPS stored for "infinite" in Foxy


def foxy_talker_bag(root: Path, storage: str) -> tuple[Path, list[bytes]]:
    """A folder bag laid out as rosbag2's ``talker`` test resources (metadata v4): 10 /topic + 10 /rosout.

    The storage file's QoS strings differ from metadata.yaml's (Foxy infinities in one place, zeros in
    the other), as in the real bags. Returns the folder and the /topic payloads.
    """
    store = make_typestore()
    bag = root / f'talker_{storage}'
    bag.mkdir(parents=True)
    t0 = 1585866235112411371
    topic_msgs, log_msgs = [], []
    for i in range(10):
        topic_msgs.append((t0 + i * 500_000_000, bytes(store.serialize_cdr(
            store.types[STRING](data=f'Hello World: {i + 1}'), STRING))))
        log = store.types[LOG](stamp=store.types['builtin_interfaces/msg/Time'](sec=1585866235 + i, nanosec=0),
                               level=20, name='talker', msg=f'Publishing: "Hello World: {i + 1}"',
                               file='talker.cpp', function='operator()', line=42)
        log_msgs.append((t0 + i * 500_000_000 + 1000, bytes(store.serialize_cdr(log, LOG))))
    stored_qos = {'/topic': _qos_v4(), '/rosout': _qos_v4(FOXY_INF, durability=1, lifespan=(10, 0)),
                  '/parameter_events': _qos_v4(FOXY_INF)}
    types = {'/topic': STRING, '/rosout': LOG, '/parameter_events': 'rcl_interfaces/msg/ParameterEvent'}
    msgs = {'/topic': topic_msgs, '/rosout': log_msgs, '/parameter_events': []}
    if storage == 'sqlite3':
        name = 'talker.db3'
        db = sqlite3.connect(bag / name)
        db.executescript('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, '
                         'serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);'
                         'CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, '
                         'timestamp INTEGER NOT NULL, data BLOB NOT NULL);')
        for tid, topic in enumerate(types, 1):
            db.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?)', (tid, topic, types[topic], 'cdr', stored_qos[topic]))
            for stamp, data in msgs[topic]:
                db.execute('INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)', (tid, stamp, data))
        db.commit()
        db.close()
    else:
        name = 'talker.mcap'
        with (bag / name).open('wb') as fh:
            writer = McapWriter(fh, compression=CompressionType.NONE)
            writer.start(profile='ros2', library='rosbag2 (made by the test)')
            channels = {}
            for topic, msgtype in types.items():
                schema = writer.register_schema(msgtype, 'ros2msg', message_definition(msgtype).encode())
                channels[topic] = writer.register_channel(topic, 'cdr', schema,
                                                          {'offered_qos_profiles': stored_qos[topic]})
            for stamp, topic, data in sorted((s, t, d) for t in msgs for s, d in msgs[t]):
                writer.add_message(channels[topic], log_time=stamp, data=data, publish_time=stamp)
            writer.finish()
    meta_qos = {'/topic': _qos_v4(), '/rosout': _qos_v4(durability=1, lifespan=(10, 0)), '/parameter_events': _qos_v4()}
    meta_qos['/topic'] = _qos_v4(deadline=FOXY_INF)  # normalised to infinite when read
    info = {'version': 4, 'storage_identifier': storage, 'relative_file_paths': [name],
            'duration': {'nanoseconds': 4531096768}, 'starting_time': {'nanoseconds_since_epoch': t0},
            'message_count': 20, 'compression_format': '', 'compression_mode': '',
            'topics_with_message_count': [
                {'topic_metadata': {'name': t, 'type': types[t], 'serialization_format': 'cdr',
                                    'offered_qos_profiles': meta_qos[t]}, 'message_count': len(msgs[t])}
                for t in types]}
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    with (bag / 'metadata.yaml').open('w') as fh:
        yaml.dump({'rosbag2_bagfile_information': info}, fh)
    return bag, [d for _, d in topic_msgs]


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_foxy_talker_bag_with_mismatched_qos_is_read(tmp_path: Path, storage: str) -> None:
    from rosbags.rosbag2 import Reader

    bag, sent = foxy_talker_bag(tmp_path, storage)
    with Reader(bag) as plain:  # the bug: rosbags pairs the topics only when the QoS strings are equal
        assert plain.message_count == 20
        assert sum(1 for _ in plain.messages()) == 0
    with BagReader(bag) as reader:
        assert reader.message_count == 20 and not reader.truncated and reader.warnings == []
        msgs = list(reader.messages())
        assert len(msgs) == 20
        assert [m.data for m in msgs if m.topic == '/topic'] == sent
        assert reader.deserialize(msgs[-1]).msg == 'Publishing: "Hello World: 10"'  # type: ignore[attr-defined]
        qos = reader.topics['/topic'].qos[0]
        assert (qos.deadline.sec, qos.deadline.nsec) == INFINITE  # Foxy infinity normalised
        assert reader.topics['/rosout'].qos[0].durability.name == 'TRANSIENT_LOCAL'


def test_normalize_qos_foxy_infinities() -> None:
    from rosbags.rosbag2.metadata import parse_qos

    for value in (FOXY_INF, (2147483647, 2147483647), divmod(2**63 - 1, 10**9)):
        q = normalize_qos(parse_qos(_qos_v4(deadline=value)))[0]
        assert (q.deadline.sec, q.deadline.nsec) == INFINITE
    q = normalize_qos(parse_qos(_qos_v4(deadline=(5, 7))))[0]
    assert (q.deadline.sec, q.deadline.nsec) == (5, 7)


def test_written_bag_is_what_rosbag2_jazzy_writes(tmp_path: Path) -> None:
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    offer = Qos(QosHistory.KEEP_LAST, 7, QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL,
                QosTime(*INFINITE), QosTime(*INFINITE), QosLiveliness.AUTOMATIC, QosTime(*INFINITE), False)
    store = make_typestore()
    with BagWriter(tmp_path / 'bag', typestore=store) as bag:
        bag.add_topic('/chatter', STRING, qos=[offer])
        bag.add_topic('/default', STRING)
        raw = bytes(store.serialize_cdr(store.types[STRING](data='x'), STRING))
        bag.write('/chatter', 2_000, raw, publish_time_ns=1_500)
        bag.write('/default', 3_000, raw)
    meta = YAML(typ='safe').load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['ros_distro'] == 'jazzy'
    topics = {t['topic_metadata']['name']: t['topic_metadata'] for t in meta['topics_with_message_count']}
    want_hash = installed_type_hash(STRING)
    assert want_hash.startswith('RIHS01_') and topics['/chatter']['type_description_hash'] == want_hash
    assert 'reliability: best_effort' in topics['/chatter']['offered_qos_profiles']
    assert 'durability: transient_local' in topics['/chatter']['offered_qos_profiles']
    assert 'reliability: reliable' in topics['/default']['offered_qos_profiles']  # the player's offer
    with (tmp_path / 'bag' / 'bag.mcap').open('rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: c for c in summary.channels.values()}
        assert channels['/chatter'].metadata['topic_type_hash'] == want_hash
        assert channels['/chatter'].metadata['offered_qos_profiles'] == topics['/chatter']['offered_qos_profiles']
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        times = [(m.log_time, m.publish_time) for _, _, m in reader.iter_messages()]
        assert times == [(2_000, 1_500), (3_000, 3_000)]
    data = (tmp_path / 'bag' / 'bag.mcap').read_bytes()
    with (tmp_path / 'bag' / 'bag.mcap').open('rb') as fh:
        for record in make_reader(fh).iter_metadata():
            assert record.name == 'rosbag2' and 'ros_distro: jazzy' in record.metadata['serialized_metadata']
    # chunk CRCs are written: the uncompressed CRC of the (only) chunk is not 0
    with (tmp_path / 'bag' / 'bag.mcap').open('rb') as fh:
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader
        chunks = [r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks)
    assert data.count(b'rosbags') == 0
    with BagReader(tmp_path / 'bag') as back:
        assert back.ros_distro == 'jazzy'
        assert back.topics['/chatter'].qos[0].reliability.name == 'BEST_EFFORT'


def test_bit_flip_in_a_chunk_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    string_bag(tmp_path / 'bag')
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(mcap.read_bytes())
    pos = data.find(b'hello 4')
    data[pos] ^= 0x01  # one bit of a payload
    mcap.write_bytes(bytes(data))
    with BagReader(tmp_path / 'bag') as reader, pytest.raises(BagError, match='a chunk fails its CRC check'):
        list(reader.messages())
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    mcap.write_bytes(bytes(data[:-100]))  # no footer: the non-seeking reader also checks the CRC
    with pytest.raises(BagError, match='no message in the bag is intact'):
        BagReader(tmp_path / 'bag')


def test_type_hash_of_char_as_rosidl() -> None:
    store = make_typestore()
    rosidl = installed_type_hash('std_msgs/msg/Char')
    assert rosidl.startswith('RIHS01_')
    assert store.hash_rihs01('std_msgs/msg/Char') != rosidl  # rosbags hashes char as type id 13
    assert type_hash('other_msgs/msg/Nope', store) == ''
    assert type_hash('std_msgs/msg/Char', store) == rosidl


def test_type_hash_char_computed_equals_rosidl(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the generated JSON, the computed hash of a char type still equals rosidl's."""
    import zone_group_ros.bags.typestore as ts

    monkeypatch.setattr(ts, 'installed_type_hash', lambda msgtype: '')
    store = make_typestore()
    assert ts.type_hash('std_msgs/msg/Char', store) == installed_type_hash('std_msgs/msg/Char')
    store.register(get_types_from_msg('wstring w', 'other_msgs/msg/W'))
    assert ts.type_hash('other_msgs/msg/W', store) == ''  # empty rather than wrong


def _fake_prefix(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        pkg, sub, typ = name.split('/')
        (root / 'share' / pkg / sub).mkdir(parents=True, exist_ok=True)
        (root / 'share' / pkg / sub / f'{typ}.msg').write_text(text)
    return root


def test_full_msg_grammar(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Bounded sequences, bounded strings, arrays, constants and defaults: dependencies found, types decode."""
    prefix = _fake_prefix(tmp_path / 'prefix', {
        'fake_msgs/msg/BasicTypes': 'bool b\nint32 i 5  # default value\nstring<=3 s\n',
        'fake_msgs/msg/Outer': ('int32 LIMIT=3  # constant\nstring NAME="a=b # not a comment"\n'
                                'BasicTypes[<=3] bounded\nBasicTypes[2] fixed\nfake_msgs/BasicTypes[] many\n'
                                'string<=5[<=2] names\nstd_msgs/Header header\n'),
        'fake_msgs/msg/Wide': 'wstring w\nwstring<=4 short\n',
    })
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    store = make_typestore()
    ensure_types(store, ['fake_msgs/msg/Outer'])
    assert 'fake_msgs/msg/BasicTypes' in store.fielddefs
    text = message_definition('fake_msgs/msg/Outer')
    assert '\nMSG: fake_msgs/BasicTypes\n' in text and '\nMSG: std_msgs/Header\n' in text
    T = store.types
    basic = T['fake_msgs/msg/BasicTypes'](b=True, i=1, s='ab')
    msg = T['fake_msgs/msg/Outer'](
        bounded=[basic], fixed=[basic, basic], many=[], names=['x'],
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='f'))
    with BagWriter(tmp_path / 'bag', typestore=store) as bag:
        bag.add_topic('/outer', 'fake_msgs/msg/Outer')
        bag.write_message('/outer', 1, msg)
        bag.add_topic('/wide', 'fake_msgs/msg/Wide')  # embedded; rosbags cannot hash it: no hash, no crash
    with BagReader(tmp_path / 'bag') as reader:
        assert reader.topics['/wide'].digest == ''
        assert reader.topics['/outer'].digest.startswith('RIHS01_')
        assert reader.deserialize(next(reader.messages())).bounded[0].s == 'ab'  # type: ignore[attr-defined]
    with pytest.raises(BagError, match=r'definition of fake_msgs/msg/Wide|field w is a wstring'):
        ensure_types(make_typestore(), ['fake_msgs/msg/Wide'])


def test_unparsable_definition_is_a_bag_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    prefix = _fake_prefix(tmp_path / 'prefix', {'bad_msgs/msg/Bad': 'int32[<=x] broken\n',
                                                'bad_msgs/msg/Uses': 'Missing m\n'})
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    with pytest.raises(BagError, match='cannot parse the definition of bad_msgs/msg/Bad'):
        ensure_types(make_typestore(), ['bad_msgs/msg/Bad'])
    with BagWriter(tmp_path / 'bag') as bag, pytest.raises(BagError, match='bad_msgs/msg/Missing is not known'):
        bag.add_topic('/uses', 'bad_msgs/msg/Uses')


BAD_INPUTS = ['8 bytes', 'cut in first chunk', 'garbage after magic', 'wrong magic', 'empty storage',
              'missing storage', 'sqlite3 corrupt', 'sqlite3 garbage', 'empty db3', 'empty folder']


def _bad_input(root: Path, kind: str) -> Path:
    string_bag(root / 'good', flush_each=True)
    data = (root / 'good' / 'good.mcap').read_bytes()
    bag = root / 'bad'
    shutil.copytree(root / 'good', bag)
    mcap = bag / 'good.mcap'
    if kind == '8 bytes':
        mcap.write_bytes(data[:8])
    elif kind == 'cut in first chunk':
        mcap.write_bytes(data[:data.find(b'hello 0') + 3])
    elif kind == 'garbage after magic':
        mcap.write_bytes(data[:8] + b'\xff' * 64)
    elif kind == 'wrong magic':
        mcap.write_bytes(b'\x89MCAQ0\r\n' + data[8:])
    elif kind == 'empty storage':
        mcap.write_bytes(b'')
    elif kind == 'missing storage':
        mcap.unlink()
    elif kind in ('sqlite3 corrupt', 'sqlite3 garbage', 'empty db3'):
        shutil.rmtree(bag)
        from rosbags.rosbag2 import StoragePlugin, Writer
        store = make_typestore()
        with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
            conn = w.add_connection('/chatter', STRING, typestore=store)
            for i in range(100):
                w.write(conn, i, store.serialize_cdr(store.types[STRING](data='x' * 500), STRING))
        db = bag / 'bad.db3'
        content = db.read_bytes()
        db.write_bytes({'sqlite3 corrupt': content[:len(content) // 2], 'sqlite3 garbage': b'garbage' * 100,
                        'empty db3': b''}[kind])
    elif kind == 'empty folder':
        shutil.rmtree(bag)
        bag.mkdir()
    return bag


@pytest.mark.parametrize('kind', BAD_INPUTS)
def test_bad_bag_is_one_line_error(tmp_path: Path, kind: str, capsys: pytest.CaptureFixture[str]) -> None:
    bag = _bad_input(tmp_path, kind)
    assert cli_main(['bag-info', str(bag)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('zone-group bag-info: error: '), err
    assert 'Traceback' not in err[0] and 'ord()' not in err[0]
    if kind in ('8 bytes', 'cut in first chunk', 'garbage after magic'):
        assert 'no message in the bag is intact' in err[0]


def test_bad_metadata_yaml_reads_the_intact_mcap_without_calling_it_truncated(tmp_path: Path) -> None:
    payloads = string_bag(tmp_path / 'bag')
    for text in ('{{{', '', '- 1\n', 'rosbag2_bagfile_information:\n  version: 42\n', '\x00\xff'):
        (tmp_path / 'bag' / 'metadata.yaml').write_text(text, errors='surrogateescape')
        with BagReader(tmp_path / 'bag') as reader:
            assert not reader.truncated
            assert [m.data for m in reader.messages()] == payloads
            assert 'metadata.yaml is not usable' in reader.warnings[0]


def test_convert_refuses_undecodable_and_truncated_images(tmp_path: Path) -> None:
    import cv2
    from test_bags_convert import make_sequence

    from zone_group_ros.bags.convert import check_image, convert_sequence
    from zone_group_ros.datasets.mot import open_mot_sequence

    good = cv2.imencode('.jpg', np.full((16, 16, 3), 128, np.uint8))[1].tobytes()
    png = cv2.imencode('.png', np.full((16, 16, 3), 128, np.uint8))[1].tobytes()
    check_image(good, Path('a.jpg'), 'jpeg')
    check_image(png, Path('a.png'), 'png')
    for data, fmt, message in [(good[:-2], 'jpeg', 'truncated JPEG|not a readable image'), (b'', 'jpeg', 'empty image'),
                               (good[:len(good) // 2], 'jpeg', 'truncated JPEG|not a readable image'),
                               (good[:2] + b'\0' * 100, 'jpeg', 'not a readable image'),
                               (png[:-12], 'png', 'truncated PNG|not a readable image')]:
        with pytest.raises(DatasetError, match=message):
            check_image(data, Path('a.jpg'), fmt)
    seq_dir = make_sequence(tmp_path, frames=3)
    jpg = seq_dir / 'img1' / '000002.jpg'
    jpg.write_bytes(jpg.read_bytes()[:-200])
    with pytest.raises(DatasetError, match=r'000002.jpg: (truncated JPEG|not a readable image)'):
        convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'bag', progress=False)
    assert not (tmp_path / 'bag').exists()


def test_bag_info_lists_service_events_apart(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = make_typestore()
    event = 'example_interfaces/srv/AddTwoInts_Event'  # as rosbag2 records a service: /<service>/_service_event
    with BagWriter(tmp_path / 'bag', typestore=store) as bag:
        bag.add_topic('/chatter', STRING)
        bag.add_topic('/add_two_ints/_service_event', event, msgdef='int64 a\n', rihs01='')
        bag.write('/add_two_ints/_service_event', 5, b'\0\1\0\0' + bytes(8))
        bag.write('/add_two_ints/_service_event', 6, b'\0\1\0\0' + bytes(8))
        bag.write('/chatter', 1, bytes(store.serialize_cdr(store.types[STRING](data='a'), STRING)))
    assert cli_main(['bag-info', str(tmp_path / 'bag')]) == 0
    out = capsys.readouterr().out
    assert 'ROS Distro:        jazzy' in out and 'Serialization Format: cdr' in out
    assert 'Messages:          3' in out
    assert 'Services:          1' in out
    assert ('Service information: Service: /add_two_ints | Type: example_interfaces/srv/AddTwoInts | '
            'Event Count: 2 | Serialization Format: cdr') in out
    assert 'Topic: /add_two_ints/_service_event' not in out
    assert 'Topic information: Topic: /chatter | Type: std_msgs/msg/String | Count: 1' in out
