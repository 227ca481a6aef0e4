"""Writing rosbag2 MCAP bags (``metadata.yaml`` + one ``.mcap`` file) with the ``rosbags`` library.

Two modes:

- ``atomic=True`` (the converter): the bag is written inside a hidden temporary folder next to the target and
  renamed into place when it is closed, so a failure or interruption never leaves a half-written bag;
- ``atomic=False`` (the recorder): the bag is written in place and :meth:`BagWriter.flush` pushes the
  buffered MCAP chunk to disk, so a recorder that is killed leaves an MCAP file without footer that
  :mod:`zone_group_ros.bags.reader` can still replay up to the last flush.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys.store import Typestore

from zone_group_ros.bags.typestore import ensure_types, make_typestore
from zone_group_ros.errors import BagError

#: rosbag2 metadata version written: 9 is what ROS 2 Jazzy's rosbag2 writes and reads.
BAG_VERSION = 9


class BagWriter:
    """Write a rosbag2 MCAP bag; use as a context manager.

    Parameters
    ----------
    path:
        The bag folder to create; it must not exist.
    atomic:
        Write into a temporary folder and rename on success (see module docstring).
    typestore:
        Store with the message types to write; default :func:`make_typestore`. Types not in it are looked
        up in the installed ``.msg`` files when a topic is added.

    Raises
    ------
    BagError
        If ``path`` exists, or on any write error.
    """

    def __init__(self, path: Path, *, atomic: bool = True, typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists already, not overwriting')
        self.atomic = atomic
        self.typestore = typestore if typestore is not None else make_typestore()
        self._tmpdir: Path | None = None
        self._writer: Writer | None = None
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}
        self.bytes_written = 0

    # context manager -------------------------------------------------------------------------------------
    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def open(self) -> None:
        """Create the bag (in its temporary folder when atomic)."""
        target = self.path
        if self.atomic:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmpdir = Path(tempfile.mkdtemp(prefix=f'.{self.path.name}.partial-', dir=self.path.parent))
            target = self._tmpdir / self.path.name
        self._writer = Writer(target, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            self._cleanup_tmp()
            raise BagError(f'cannot create bag {self.path}: {exc}') from exc

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type of the topics added so far."""
        return {t: c.msgtype for t, c in self._connections.items()}

    def add_topic(self, topic: str, msgtype: str, *, msgdef: str | None = None, rihs01: str | None = None,
                  qos: Any = ()) -> None:
        """Add a topic of a given type; the type's full definition is embedded in the bag.

        ``msgdef``/``rihs01`` may be given to copy a definition from another bag (types unknown here).
        """
        if self._writer is None:
            raise BagError('bag is not open')
        if topic in self._connections:
            raise BagError(f'topic {topic} added twice')
        try:
            if msgdef is None or not rihs01:
                ensure_types(self.typestore, [msgtype])
                conn = self._writer.add_connection(topic, msgtype, typestore=self.typestore,
                                                   offered_qos_profiles=qos)
            else:
                conn = self._writer.add_connection(topic, msgtype, msgdef=msgdef, rihs01=rihs01,
                                                   offered_qos_profiles=qos)
        except WriterError as exc:
            raise BagError(f'{self.path}: cannot add topic {topic}: {exc}') from exc
        self._connections[topic] = conn
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized (CDR) message at bag time ``timestamp_ns``."""
        conn = self._connections.get(topic)
        if conn is None or self._writer is None:
            raise BagError(f'topic {topic} was not added to {self.path}')
        self._writer.write(conn, int(timestamp_ns), data)
        self.counts[topic] += 1
        self.bytes_written += len(data)

    def write_message(self, topic: str, timestamp_ns: int, message: object) -> None:
        """Serialize a typestore message object and write it.

        The CDR bytes are zero-padded to a multiple of 4, as Fast DDS pads every sample on the wire: a
        message played and recorded again then has the very same bytes in both bags.
        """
        msgtype = self._connections[topic].msgtype if topic in self._connections else None
        if msgtype is None:
            raise BagError(f'topic {topic} was not added to {self.path}')
        data = bytes(self.typestore.serialize_cdr(message, msgtype))
        pad = -len(data) % 4
        self.write(topic, timestamp_ns, data + b'\0' * pad if pad else data)

    def flush(self) -> None:
        """Push buffered messages to disk as a complete MCAP chunk (recorder crash safety).

        rosbags buffers up to 1 MiB per chunk in memory and has no public flush, so this closes the pending
        chunk through the storage plugin (``McapWriter.close_chunk``) and flushes the file.
        """
        storage = self._writer.storage if self._writer is not None else None
        if isinstance(storage, McapWriter):
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()

    def close(self) -> None:
        """Finish the bag: MCAP summary and footer, ``metadata.yaml``; move it into place when atomic."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        try:
            writer.close()
            if self._tmpdir is not None:
                if self.path.exists():
                    raise BagError(f'{self.path} appeared while writing, not overwriting')
                (self._tmpdir / self.path.name).rename(self.path)
        except BaseException:
            self._cleanup_tmp()
            raise
        self._cleanup_tmp()

    def abort(self) -> None:
        """Stop writing; an atomic bag is removed, an in-place bag is left without footer and metadata."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except Exception:  # noqa: BLE001  (abort must not hide the original error)
                pass
        self._cleanup_tmp()

    def _cleanup_tmp(self) -> None:
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None
