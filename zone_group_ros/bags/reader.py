"""Reading rosbag2 bags (MCAP or sqlite3) as raw serialized messages, including truncated MCAP files.

Bags are read with ``rosbags`` (``rosbags.rosbag2.Reader``): a rosbag2 folder with ``metadata.yaml``, or a
single ``.mcap``/``.db3`` file. A recorder that was killed leaves an MCAP file without summary and footer
(and usually no ``metadata.yaml``); ``rosbags`` refuses such a file, so it is read instead with the ``mcap``
library's :class:`mcap.reader.NonSeekingReader`, which walks the records from the start and yields every
complete message up to the damage. :attr:`BagReader.truncated` is then True and :attr:`BagReader.warnings`
says where reading stopped. A file in which no message is intact is refused with a :class:`BagError`
that says so, and so is every other unreadable input (empty files, bad magic, unreadable or missing
storage files, a corrupt sqlite3 database): one clear error, never a traceback and never an empty bag.

Chunk CRCs are checked (rosbags checks them when reading; the non-seeking reader is asked to): a bit flip
inside a chunk stops reading there with a clear error instead of yielding garbage.

Two things rosbag2 does on reading are done here too (rosbag2_storage qos.cpp):

- a ``metadata.yaml`` topic is paired with the storage file's topic by name and type only (rosbags also
  wants their QoS strings to be equal, and Foxy-era bags such as rosbag2's own ``talker`` test bags
  store them differently in the two places, so rosbags would read no message at all);
- the "infinite" QoS durations of Foxy-era bags (2147483647 s + 4294967295 ns and friends) are
  normalised to RMW_DURATION_INFINITE.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import MessageDefinitionFormat, Qos, QosTime
from rosbags.rosbag2 import Reader
from rosbags.typesys.store import Typestore

from zone_group_ros.bags.typestore import (
    ensure_types,
    make_typestore,
    register_from_definitions,
)
from zone_group_ros.errors import BagError

_MCAP_MAGIC = b'\x89MCAP0\r\n'
#: RMW_DURATION_INFINITE, and the values Foxy-era rmw implementations stored for it (rosbag2 qos.cpp).
_INFINITE = QosTime(9223372036, 854775807)
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), divmod(0x7FFFFFFFFFFFFFFF, 1_000_000_000)}
#: Suffix of the topics on which rosbag2 records service events (``/<service>/_service_event``).
SERVICE_EVENT_SUFFIX = '/_service_event'


def normalize_qos(profiles: Iterable[Qos]) -> list[Qos]:
    """QoS profiles with Foxy-era "infinite" durations replaced by RMW_DURATION_INFINITE, as rosbag2 reads them."""
    def fix(t: QosTime) -> QosTime:
        return _INFINITE if (int(t.sec), int(t.nsec)) in _FOXY_INFINITE else t

    return [q._replace(deadline=fix(q.deadline), lifespan=fix(q.lifespan),
                       liveliness_lease_duration=fix(q.liveliness_lease_duration)) for q in profiles]


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ''
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__


@dataclass
class TopicInfo:
    """One topic of a bag: name, type, message count, embedded definition (``''`` if none), hash, QoS.

    ``qos`` are the recorded offered QoS profiles (rosbags ``Qos`` tuples, Foxy infinities normalised).
    """

    name: str
    msgtype: str
    count: int
    msgdef: str = ''
    digest: str = ''
    qos: list[Qos] = field(default_factory=list)
    serialization_format: str = 'cdr'

    @property
    def is_service_event(self) -> bool:
        """True for a topic on which rosbag2 records service events (``/x/_service_event``, ``*_Event``)."""
        return self.name.endswith(SERVICE_EVENT_SUFFIX) and '/srv/' in self.msgtype and \
            self.msgtype.endswith('_Event')


@dataclass(frozen=True, slots=True)
class BagMessage:
    """One serialized message: topic, type, bag time (ns) and the CDR bytes."""

    topic: str
    msgtype: str
    timestamp: int
    data: bytes


class BagReader:
    """Read a bag's topics and raw messages; use as a context manager.

    Parameters
    ----------
    path:
        A rosbag2 folder, or a single ``.mcap`` or ``.db3`` file.

    Attributes
    ----------
    topics:
        Topic name -> :class:`TopicInfo`.
    storage:
        ``'mcap'`` or ``'sqlite3'``.
    files:
        The storage files read.
    truncated:
        True if an MCAP file is damaged or incomplete (no footer, a record cut or failing its CRC) and was
        read with the non-seeking reader up to the damage.
    ros_distro:
        The ROS distribution that wrote the bag (``metadata.yaml`` or the MCAP ``rosbag2`` metadata
        record), ``''`` when unknown.
    warnings:
        Human-readable notes on damage found (truncation point, unusable metadata).

    Raises
    ------
    BagError
        If the path does not exist, is an empty file, is not a bag, has no intact message although it is
        damaged, or its metadata is invalid and no storage file can be read instead.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.topics: dict[str, TopicInfo] = {}
        self.storage = ''
        self.files: list[Path] = []
        self.truncated = False
        self.ros_distro = ''
        self.warnings: list[str] = []
        self._damage: list[str] = []
        self.start_ns = 0
        self.end_ns = 0
        self.message_count = 0
        self._reader: Reader | None = None
        self._typestore: Typestore | None = None
        self._open()

    # context manager -------------------------------------------------------------------------------------
    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Release the files."""
        reader, self._reader = self._reader, None
        if reader is not None:
            with contextlib.suppress(Exception):
                reader.close()

    @property
    def duration_ns(self) -> int:
        """Time from the first to the last message, ns (0 for fewer than two messages)."""
        return max(0, self.end_ns - self.start_ns)

    @property
    def size_bytes(self) -> int:
        """Total size of the storage files."""
        return sum(f.stat().st_size for f in self.files)

    # opening -----------------------------------------------------------------------------------------------
    def _open(self) -> None:
        path = self.path
        if not path.exists():
            raise BagError(f'{path}: no such bag (folder or .mcap/.db3 file)')
        if path.is_dir():
            if (path / 'metadata.yaml').is_file():
                self._open_rosbags(path)
                return
            mcaps = sorted(path.glob('*.mcap'))
            if not mcaps:
                raise BagError(f'{path}: not a bag: no metadata.yaml and no .mcap file')
            self._open_mcap_files(mcaps)
            return
        if path.stat().st_size == 0:
            raise BagError(f'{path}: empty file, not a bag')
        if path.suffix == '.mcap':
            self._open_mcap_files([path])
        elif path.suffix == '.db3':
            self._open_rosbags(path)
        else:
            raise BagError(f'{path}: not a bag: expected a rosbag2 folder or a .mcap/.db3 file')

    def _open_rosbags(self, path: Path) -> None:
        try:
            reader = Reader(path)
            reader.open()
        except Exception as exc:  # rosbags lets struct/yaml/sqlite errors through on damage
            mcaps = self._listed_mcap_files(path) if path.is_dir() else []
            if mcaps:
                self.warnings.append(f'{path / "metadata.yaml"} is not usable ({_reason(exc)}); '
                                     f'reading {", ".join(m.name for m in mcaps)} directly')
                self._open_mcap_files(mcaps)
                return
            raise BagError(f'{path}: cannot read bag: {_reason(exc)}') from exc
        self._reader = reader
        self.storage = 'sqlite3' if path.suffix == '.db3' else 'mcap'
        if path.is_dir():
            meta = self._metadata(path)
            self.storage = str(meta.get('storage_identifier', '')) or self.storage
            self.files = [path / Path(str(p)).name for p in meta.get('relative_file_paths', [])]
        else:
            self.files = [path]
        try:
            self.ros_distro = str(reader.ros_distro or '')
        except Exception:  # noqa: BLE001
            self.ros_distro = ''
        if not self.ros_distro and self.storage == 'mcap':
            self.ros_distro = self._mcap_ros_distro(self.files)
        for conn in reader.connections:
            info = self.topics.get(conn.topic)
            if info is None:
                self.topics[conn.topic] = TopicInfo(
                    conn.topic, conn.msgtype, conn.msgcount,
                    conn.msgdef.data if conn.msgdef.format == MessageDefinitionFormat.MSG else '',
                    conn.digest, normalize_qos(getattr(conn.ext, 'offered_qos_profiles', [])),
                    str(getattr(conn.ext, 'serialization_format', 'cdr')))
            else:
                info.count += conn.msgcount
        self.message_count = reader.message_count
        if reader.message_count:
            self.start_ns = reader.start_time
            self.end_ns = reader.end_time - 1  # rosbags reports end as last + 1 ns
        else:
            self.start_ns = self.end_ns = 0
        self._check_pairing()

    def _storages(self) -> list[Any]:
        """The per-file storage readers of a rosbag2 folder (rosbags' DirectoryReader), or ``[]``."""
        storage = getattr(self._reader, 'storage', None)
        return list(getattr(storage, 'storages', []) or [])

    def _check_pairing(self) -> None:
        """Warn about metadata.yaml topics with messages that no storage file has (by name and type)."""
        storages = self._storages()
        if not storages:
            return
        stored = {(c.topic, c.msgtype) for st in storages for c in st.connections}
        for info in self.topics.values():
            if info.count and (info.name, info.msgtype) not in stored:
                self.warnings.append(f'{self.path}: metadata.yaml lists {info.count} messages on {info.name} '
                                     f'[{info.msgtype}] but no storage file has that topic')

    @staticmethod
    def _mcap_ros_distro(files: list[Path]) -> str:
        """``ros_distro`` from the ``rosbag2`` metadata record of the first MCAP file, or ``''``."""
        from mcap.reader import make_reader
        from ruamel.yaml import YAML

        try:
            with files[0].open('rb') as fh:
                for record in make_reader(fh).iter_metadata():
                    if record.name == 'rosbag2':
                        data = YAML(typ='safe').load(record.metadata.get('serialized_metadata', ''))
                        return str(data.get('ros_distro', '') or '') if isinstance(data, dict) else ''
        except Exception:  # noqa: BLE001  (informational only)
            return ''
        return ''

    @staticmethod
    def _metadata(path: Path) -> dict[str, Any]:
        from ruamel.yaml import YAML  # rosbags' own YAML dependency

        try:
            data = YAML(typ='safe').load((path / 'metadata.yaml').read_text(encoding='utf-8'))
            info = dict(data['rosbag2_bagfile_information'])
            if not isinstance(info.get('relative_file_paths', []), list):
                info['relative_file_paths'] = []
            return info
        except Exception:  # noqa: BLE001
            return {}

    def _metadata_files(self, path: Path) -> list[str]:
        return [str(p) for p in self._metadata(path).get('relative_file_paths', [])]

    def _listed_mcap_files(self, path: Path) -> list[Path]:
        if not path.is_dir():
            return [path] if path.suffix == '.mcap' else []
        listed = [path / Path(p).name for p in self._metadata_files(path)]
        mcaps = [p for p in listed if p.suffix == '.mcap' and p.is_file()]
        return mcaps or sorted(path.glob('*.mcap'))

    def _open_mcap_files(self, files: list[Path]) -> None:
        for f in files:
            if f.stat().st_size == 0:
                raise BagError(f'{f}: empty file, not a bag')
            with f.open('rb') as fh:
                if fh.read(len(_MCAP_MAGIC)) != _MCAP_MAGIC:
                    raise BagError(f'{f}: not an MCAP file (bad magic)')
        if len(files) == 1:
            try:
                reader = Reader(files[0])
                reader.open()
            except Exception as exc:  # noqa: BLE001  (any failure: fall back to the non-seeking reader)
                self._open_truncated(files, _reason(exc))
                return
            reader.close()
            self._open_rosbags(files[0])
            return
        self._open_truncated(files, 'several .mcap files without metadata.yaml', damaged=False)

    def _open_truncated(self, files: list[Path], reason: str, damaged: bool = True) -> None:
        """Scan MCAP files with the non-seeking reader: topics, counts and times of what is readable.

        Raises
        ------
        BagError
            If no message at all is intact.
        """
        self.storage = 'mcap'
        self.files = list(files)
        self._damage = []
        count = 0
        start, end = None, None
        for f in files:
            for topic, _msgtype, stamp, _data, _schema in self._scan(f, collect=True):
                info = self.topics[topic]
                info.count += 1
                count += 1
                start = stamp if start is None else min(start, stamp)
                end = stamp if end is None else max(end, stamp)
        self.truncated = damaged or bool(self._damage)
        self.message_count = count
        self.start_ns = start or 0
        self.end_ns = end or 0
        size = sum(f.stat().st_size for f in files)
        if count == 0 and self.truncated:
            where = self._damage[0] if self._damage else reason
            raise BagError(f'{self.path}: no message in the bag is intact: the MCAP data ({size} bytes) is cut or '
                           f'damaged before the end of its first chunk ({where})')
        if self.truncated:
            self.warnings.insert(0, f'{self.path}: bag is damaged or incomplete ({reason}); '
                                    f'read {count} messages that are intact')
        self.warnings.extend(self._damage)

    def _scan(self, file: Path, collect: bool = False) -> Iterator[tuple[str, str, int, bytes, str]]:
        from mcap.reader import NonSeekingReader

        with file.open('rb') as fh:
            reader = NonSeekingReader(fh, validate_crcs=True)
            it = reader.iter_messages(log_time_order=False)
            n = 0
            while True:
                try:
                    schema, channel, message = next(it)
                except StopIteration:
                    return
                except Exception as exc:  # noqa: BLE001  (cut or corrupt record: stop at the last intact message)
                    if collect:
                        self._damage.append(f'{file}: stopped reading after {n} messages at byte '
                                            f'{fh.tell()}: {_reason(exc)}')
                    return
                n += 1
                msgtype = schema.name if schema is not None else ''
                msgdef = schema.data.decode('utf-8', 'replace') if schema is not None and \
                    schema.encoding == 'ros2msg' else ''
                if collect and channel.topic not in self.topics:
                    qos: list[Qos] = []
                    try:
                        from rosbags.rosbag2.metadata import parse_qos

                        qos = normalize_qos(parse_qos(channel.metadata.get('offered_qos_profiles', '')))
                    except Exception:  # noqa: BLE001  (QoS is informational here)
                        qos = []
                    self.topics[channel.topic] = TopicInfo(channel.topic, msgtype, 0, msgdef,
                                                           channel.metadata.get('topic_type_hash', ''), qos,
                                                           channel.message_encoding)
                yield channel.topic, msgtype, message.log_time, message.data, msgdef

    # messages ----------------------------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None) -> Iterator[BagMessage]:
        """Yield the messages (of ``topics``, at or after ``start_ns``) in bag order.

        Raises
        ------
        BagError
            If a requested topic is not in the bag.
        """
        wanted = set(topics) if topics is not None else set(self.topics)
        unknown = wanted - set(self.topics)
        if unknown:
            raise BagError(f'{self.path}: no topic {", ".join(sorted(unknown))} in the bag '
                           f'(topics: {", ".join(sorted(self.topics))})')
        if self.truncated:
            for f in self.files:
                for topic, msgtype, stamp, data, _ in self._scan(f):
                    if topic in wanted and (start_ns is None or stamp >= start_ns):
                        yield BagMessage(topic, msgtype, stamp, bytes(data))
            return
        if self._reader is None:
            raise BagError(f'{self.path}: reader is closed')
        try:
            storages = self._storages()
            if storages:
                yield from self._directory_messages(storages, wanted, start_ns)
                return
            conns = [c for c in self._reader.connections if c.topic in wanted]
            if not conns:
                return
            for conn, stamp, data in self._reader.messages(connections=conns, start=start_ns):
                yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(data))
        except BagError:
            raise
        except Exception as exc:  # rosbags lets sqlite3/struct/zstd errors through
            what = 'a chunk fails its CRC check: the file is damaged' if any(
                w in str(exc).lower() for w in ('crc', 'checksum')) else \
                _reason(exc)
            raise BagError(f'{self.path}: error while reading messages: {what}') from exc

    def _directory_messages(self, storages: list[Any], wanted: set[str],
                            start_ns: int | None) -> Iterator[BagMessage]:
        """Messages of a rosbag2 folder, its storage topics paired with metadata.yaml by name and type only."""
        types = {t.name: t.msgtype for t in self.topics.values()}
        decompress = None
        if getattr(self._reader, 'compression_mode', None) == 'message':
            from rosbags.rosbag2.reader import zstd

            decompress = zstd.decompress
        for storage in storages:
            conns = [c for c in storage.connections if c.topic in wanted and types.get(c.topic) == c.msgtype]
            if not conns:
                continue
            for conn, stamp, data in storage.messages(conns, start_ns, None):
                yield BagMessage(conn.topic, conn.msgtype, stamp,
                                 bytes(decompress(data) if decompress is not None else data))

    # decoding ----------------------------------------------------------------------------------------------
    @property
    def typestore(self) -> Typestore:
        """A Jazzy typestore with our types and the bag's embedded definitions registered."""
        if self._typestore is None:
            store = make_typestore()
            self.warnings.extend(register_from_definitions(
                store, [(t.msgtype, t.msgdef) for t in self.topics.values() if t.msgdef]))
            self._typestore = store
        return self._typestore

    def deserialize(self, message: BagMessage) -> object:
        """Decode a message with the typestore (``rosbags`` dataclass objects).

        Raises
        ------
        BagError
            If the type has no definition in the bag and is not installed.
        """
        store = self.typestore
        ensure_types(store, [message.msgtype])  # raises BagError on an unknown or unparsable type
        try:
            return store.deserialize_cdr(message.data, message.msgtype)
        except Exception as exc:
            raise BagError(f'{self.path}: cannot decode a {message.msgtype} message on {message.topic}: '
                           f'{exc}') from exc
