"""Property-based tests of the bag readers: random and mutated bytes never raise anything but a BagError.

Invariants, for random bytes, truncated, bit-flipped and spliced MCAP files, mutated ``metadata.yaml`` and
mutated sqlite3 databases:

- opening and reading either works or raises :class:`BagError` (one clear error), never another exception;
- a truncated MCAP file yields a prefix of the messages written (the readable part, nothing invented);
- a bag that opens and reports messages is not silently empty: it yields them or raises BagError.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_bags_reader import STRING, string_bag

from zone_group_ros.bags.reader import BagReader
from zone_group_ros.errors import BagError

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope='module')
def good(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[bytes]]:
    root = tmp_path_factory.mktemp('good')
    payloads = string_bag(root / 'bag', n=12, flush_each=True)
    return root / 'bag', payloads


@pytest.fixture(scope='module')
def good_sqlite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    from zone_group_ros.bags.typestore import make_typestore

    root = tmp_path_factory.mktemp('sq')
    store = make_typestore()
    with Writer(root / 'sq', version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection('/chatter', STRING, typestore=store)
        for i in range(20):
            writer.write(conn, i, store.serialize_cdr(store.types[STRING](data=f'm{i}' * 50), STRING))
    return root / 'sq'


def read_all(path: Path) -> tuple[int, list[bytes]] | None:
    """(reported count, messages) of a bag, or None when it is refused with a BagError."""
    try:
        with BagReader(path) as reader:
            return reader.message_count, [m.data for m in reader.messages()]
    except BagError as exc:
        assert str(exc).strip() and '\n' not in str(exc).strip(), repr(exc)
        return None


@contextlib.contextmanager
def scratch() -> Iterator[Path]:
    """A fresh temporary folder per hypothesis example."""
    path = Path(tempfile.mkdtemp(prefix='bagprop-'))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


@SETTINGS
@given(data=st.binary(max_size=400), magic=st.booleans(), suffix=st.sampled_from(['.mcap', '.db3']))
def test_random_bytes(data: bytes, magic: bool, suffix: str) -> None:
    with scratch() as root:
        f = root / f'x{suffix}'
        f.write_bytes((b'\x89MCAP0\r\n' if magic else b'') + data)
        read_all(f)


@SETTINGS
@given(cut=st.integers(min_value=0, max_value=10**6), keep_metadata=st.booleans())
def test_truncated_mcap_yields_a_prefix(good: tuple[Path, list[bytes]], cut: int, keep_metadata: bool) -> None:
    bag, payloads = good
    data = (bag / 'bag.mcap').read_bytes()
    with scratch() as root:
        copy = root / 'bag'
        copy.mkdir()
        if keep_metadata:
            shutil.copy(bag / 'metadata.yaml', copy / 'metadata.yaml')
        (copy / 'bag.mcap').write_bytes(data[:cut % (len(data) + 1)])
        result = read_all(copy)
        if result is not None:
            count, msgs = result
            assert msgs == payloads[:len(msgs)]
            assert len(msgs) == count


@SETTINGS
@given(flips=st.lists(st.tuples(st.integers(min_value=0), st.integers(min_value=0, max_value=7)), min_size=1,
                      max_size=4))
def test_bit_flips_in_mcap(good: tuple[Path, list[bytes]], flips: list[tuple[int, int]]) -> None:
    bag, payloads = good
    data = bytearray((bag / 'bag.mcap').read_bytes())
    for pos, bit in flips:
        data[pos % len(data)] ^= 1 << bit
    with scratch() as root:
        copy = root / 'bag'
        shutil.copytree(bag, copy)
        (copy / 'bag.mcap').write_bytes(bytes(data))
        result = read_all(copy)
        if result is not None:
            _, msgs = result
            # chunk CRCs: a message is either intact or not yielded at all, never garbage
            assert all(m in payloads for m in msgs)


@SETTINGS
@given(start=st.integers(min_value=0), length=st.integers(min_value=1, max_value=64), junk=st.binary(max_size=64))
def test_spliced_mcap(good: tuple[Path, list[bytes]], start: int, length: int, junk: bytes) -> None:
    bag, _ = good
    data = (bag / 'bag.mcap').read_bytes()
    i = start % len(data)
    with scratch() as root:
        f = root / 'x.mcap'
        f.write_bytes(data[:i] + junk + data[i + length:])
        read_all(f)


YAML_PIECES = st.sampled_from([
    'rosbag2_bagfile_information:', '  version: 9', '  version: x', '  version: 4', '  storage_identifier: mcap',
    '  storage_identifier: sqlite3', '  relative_file_paths: [bag.mcap]', '  relative_file_paths: bag.mcap',
    '  relative_file_paths: [../../etc/passwd]', '  message_count: 5', '  message_count: -1',
    '  duration: {nanoseconds: 1}', '  starting_time: {nanoseconds_since_epoch: 0}',
    '  topics_with_message_count: []', '  topics_with_message_count: [{topic_metadata: {name: /chatter, '
    'type: std_msgs/msg/String, serialization_format: cdr, offered_qos_profiles: "- {}"}, message_count: 3}]',
    '  compression_mode: message', '  compression_format: zstd', '  ros_distro: 3', '{{', '- x', '\t', ':'])


@SETTINGS
@given(lines=st.lists(YAML_PIECES, max_size=12), tail=st.text(max_size=30))
def test_mutated_metadata_yaml(good: tuple[Path, list[bytes]], lines: list[str], tail: str) -> None:
    bag, payloads = good
    with scratch() as root:
        copy = root / 'bag'
        shutil.copytree(bag, copy)
        (copy / 'metadata.yaml').write_text('\n'.join(lines) + '\n' + tail, encoding='utf-8')
        result = read_all(copy)
        if result is not None:
            count, msgs = result
            assert all(m in payloads for m in msgs)
            if count and not msgs:
                pytest.fail(f'reported {count} messages and yielded none: {lines!r}')


@SETTINGS
@given(flips=st.lists(st.tuples(st.integers(min_value=0), st.integers(min_value=0, max_value=255)), min_size=1,
                      max_size=6), cut=st.none() | st.integers(min_value=0))
def test_mutated_sqlite3(good_sqlite: Path, flips: list[tuple[int, int]], cut: int | None) -> None:
    data = bytearray((good_sqlite / 'sq.db3').read_bytes())
    for pos, value in flips:
        data[pos % len(data)] = value
    if cut is not None:
        data = data[:cut % (len(data) + 1)]
    with scratch() as root:
        copy = root / 'sq'
        shutil.copytree(good_sqlite, copy)
        (copy / 'sq.db3').write_bytes(bytes(data))
        read_all(copy)
        read_all(copy / 'sq.db3')


MSG_LINES = st.sampled_from([
    'int32 a', 'int32 A=1', 'string S="x=y # z"', 'string<=3 s', 'wstring w', 'wstring<=2 w2', 'float64[<=3] f',
    'Inner[<=2] inner', 'Inner[3] inner3', 'fuzz_msgs/Inner[] many', 'Missing m', 'std_msgs/Header header',
    'int32 d 5', 'int32[] e [1, 2]', 'char c', 'byte b', '# comment', '', 'int32', '=', '[<=', 'bad line here x y',
    'int32[<=x] broken', '\t', 'string NAME = "a"'])


@SETTINGS
@given(lines=st.lists(MSG_LINES, max_size=10), inner=st.lists(MSG_LINES, max_size=4), junk=st.text(max_size=20))
def test_msg_parser_never_crashes(lines: list[str], inner: list[str], junk: str) -> None:
    """Any .msg text: the type registers and gets a definition and a hash, or a BagError says why."""
    import os

    from zone_group_ros.bags.typestore import ensure_types, make_typestore, message_definition, type_hash
    from zone_group_ros.bags.writer import BagWriter

    with scratch() as root:
        share = root / 'share' / 'fuzz_msgs' / 'msg'
        share.mkdir(parents=True)
        (share / 'Outer.msg').write_text('\n'.join(lines) + '\n' + junk)
        (share / 'Inner.msg').write_text('\n'.join(inner) or 'int8 x')
        old = os.environ.get('AMENT_PREFIX_PATH')
        os.environ['AMENT_PREFIX_PATH'] = str(root)
        try:
            store = make_typestore()
            try:
                ensure_types(store, ['fuzz_msgs/msg/Outer'])
                assert 'fuzz_msgs/msg/Outer' in store.fielddefs
                digest = type_hash('fuzz_msgs/msg/Outer', store)
                assert digest == '' or (digest.startswith('RIHS01_') and len(digest) == 7 + 64)
            except BagError:
                pass
            try:
                assert message_definition('fuzz_msgs/msg/Outer').startswith('\n'.join(lines))
            except BagError as exc:
                assert 'is not known' in str(exc)
            try:
                with BagWriter(root / 'bag') as bag:
                    bag.add_topic('/outer', 'fuzz_msgs/msg/Outer')
            except BagError:
                pass
        finally:
            if old is None:
                os.environ.pop('AMENT_PREFIX_PATH', None)
            else:
                os.environ['AMENT_PREFIX_PATH'] = old
