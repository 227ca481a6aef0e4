"""Reading rosbag2 bags (MCAP or sqlite3) as raw serialized messages, including truncated MCAP files.

Bags are read with ``rosbags`` (``rosbags.rosbag2.Reader``): a rosbag2 folder with ``metadata.yaml``, or a
single ``.mcap``/``.db3`` file. A recorder that was killed leaves an MCAP file without summary and footer
(and usually no ``metadata.yaml``); ``rosbags`` refuses such a file, so it is read instead with the ``mcap``
library's :class:`mcap.reader.NonSeekingReader`, which walks the records from the start and yields every
complete message up to the damage. :attr:`BagReader.truncated` is then True and :attr:`BagReader.warnings`
says where reading stopped.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys.store import Typestore

from zone_group_ros.bags.typestore import (
    ensure_types,
    make_typestore,
    register_from_definitions,
)
from zone_group_ros.errors import BagError

_MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass
class TopicInfo:
    """One topic of a bag: name, type, message count, embedded definition (``''`` if none), hash, QoS."""

    name: str
    msgtype: str
    count: int
    msgdef: str = ''
    digest: str = ''
    qos: list[Any] = field(default_factory=list)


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
        True if an MCAP file had no valid footer and was read with the non-seeking reader.
    warnings:
        Human-readable notes on damage found (truncation point).

    Raises
    ------
    BagError
        If the path does not exist, is an empty file, is not a bag, or its metadata is invalid.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.topics: dict[str, TopicInfo] = {}
        self.storage = ''
        self.files: list[Path] = []
        self.truncated = False
        self.warnings: list[str] = []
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
        except (ReaderError, FileNotFoundError) as exc:
            mcaps = self._listed_mcap_files(path)
            if mcaps:
                self._open_truncated(mcaps, str(exc))
                return
            raise BagError(f'{path}: cannot read bag: {exc}') from exc
        except Exception as exc:  # noqa: BLE001  (rosbags lets struct/yaml errors through on damaged files)
            raise BagError(f'{path}: cannot read bag: {exc}') from exc
        self._reader = reader
        self.storage = 'sqlite3' if path.suffix == '.db3' else 'mcap'
        if path.is_dir():
            meta_storage = self._metadata_storage(path)
            self.storage = meta_storage or self.storage
            self.files = [path / Path(p).name for p in self._metadata_files(path)]
        else:
            self.files = [path]
        for conn in reader.connections:
            info = self.topics.get(conn.topic)
            if info is None:
                self.topics[conn.topic] = TopicInfo(
                    conn.topic, conn.msgtype, conn.msgcount,
                    conn.msgdef.data if conn.msgdef.format == MessageDefinitionFormat.MSG else '',
                    conn.digest, list(getattr(conn.ext, 'offered_qos_profiles', [])))
            else:
                info.count += conn.msgcount
        self.message_count = reader.message_count
        if reader.message_count:
            self.start_ns = reader.start_time
            self.end_ns = reader.end_time - 1  # rosbags reports end as last + 1 ns
        else:
            self.start_ns = self.end_ns = 0

    @staticmethod
    def _metadata(path: Path) -> dict[str, Any]:
        from ruamel.yaml import YAML  # noqa: PLC0415  (rosbags' own YAML dependency)

        try:
            data = YAML(typ='safe').load((path / 'metadata.yaml').read_text(encoding='utf-8'))
            return dict(data['rosbag2_bagfile_information'])
        except Exception:  # noqa: BLE001
            return {}

    def _metadata_storage(self, path: Path) -> str:
        return str(self._metadata(path).get('storage_identifier', ''))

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
                self._open_truncated(files, str(exc))
                return
            reader.close()
            self._open_rosbags(files[0])
            return
        self._open_truncated(files, 'several .mcap files without metadata.yaml')

    def _open_truncated(self, files: list[Path], reason: str) -> None:
        """Scan MCAP files with the non-seeking reader: topics, counts and times of what is readable."""
        self.truncated = True
        self.storage = 'mcap'
        self.files = list(files)
        count = 0
        start, end = None, None
        for f in files:
            for topic, msgtype, stamp, _data, _schema in self._scan(f, collect=True):
                info = self.topics[topic]
                info.count += 1
                count += 1
                start = stamp if start is None else min(start, stamp)
                end = stamp if end is None else max(end, stamp)
        self.message_count = count
        self.start_ns = start or 0
        self.end_ns = end or 0
        self.warnings.insert(0, f'{self.path}: bag is damaged or incomplete ({reason}); '
                                f'read {count} messages that are intact')

    def _scan(self, file: Path, collect: bool = False) -> Iterator[tuple[str, str, int, bytes, str]]:
        from mcap.reader import NonSeekingReader  # noqa: PLC0415

        with file.open('rb') as fh:
            reader = NonSeekingReader(fh, validate_crcs=False)
            it = reader.iter_messages(log_time_order=False)
            n = 0
            while True:
                try:
                    schema, channel, message = next(it)
                except StopIteration:
                    return
                except Exception as exc:  # noqa: BLE001  (truncated record: stop at the last intact message)
                    if collect:
                        self.warnings.append(f'{file}: stopped reading after {n} messages at byte '
                                             f'{fh.tell()}: {type(exc).__name__}: {exc}')
                    return
                n += 1
                msgtype = schema.name if schema is not None else ''
                msgdef = schema.data.decode('utf-8', 'replace') if schema is not None and \
                    schema.encoding == 'ros2msg' else ''
                if collect and channel.topic not in self.topics:
                    self.topics[channel.topic] = TopicInfo(channel.topic, msgtype, 0, msgdef)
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
        conns = [c for c in self._reader.connections if c.topic in wanted]
        if not conns:
            return
        try:
            for conn, stamp, data in self._reader.messages(connections=conns, start=start_ns):
                yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(data))
        except ReaderError as exc:
            raise BagError(f'{self.path}: error while reading messages: {exc}') from exc

    # decoding ----------------------------------------------------------------------------------------------
    @property
    def typestore(self) -> Typestore:
        """A Jazzy typestore with our types and the bag's embedded definitions registered."""
        if self._typestore is None:
            store = make_typestore()
            register_from_definitions(store, [(t.msgtype, t.msgdef) for t in self.topics.values() if t.msgdef])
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
        ensure_types(store, [message.msgtype])
        try:
            return store.deserialize_cdr(message.data, message.msgtype)
        except Exception as exc:  # noqa: BLE001
            raise BagError(f'{self.path}: cannot decode a {message.msgtype} message on {message.topic}: '
                           f'{exc}') from exc
