"""Writing rosbag2 MCAP bags (``metadata.yaml`` + one ``.mcap`` file) as ROS 2 Jazzy's rosbag2 writes them.

The MCAP file is written with the ``mcap`` library's :class:`mcap.writer.Writer` (chunk CRCs on, so a bit
flip is detected when the bag is read); ``metadata.yaml`` (version 9) is written here. rosbags' own writer
is deliberately not used: it writes chunk CRCs as 0, ``ros_distro: rosbags``, no ``topic_type_hash`` in
the channel metadata and the log time as the publish time. What is written, as rosbag2 Jazzy does
(``rosbag2_storage`` yaml.hpp/qos.cpp, ``rosbag2_storage_mcap`` mcap_storage.cpp):

- one ``ros2msg`` schema per type (the ``.msg`` texts, or rosbags' generated definition for types that
  are only in the typestore), channels with ``cdr`` encoding and the metadata ``offered_qos_profiles``
  (YAML text) and ``topic_type_hash`` (RIHS01, see :func:`~zone_group_ros.bags.typestore.type_hash`);
- messages with log time (bag time) and publish time (the sender's source timestamp for recordings);
- an MCAP metadata record ``rosbag2`` with ``serialized_metadata`` and ``metadata.yaml``, both with
  ``offered_qos_profiles`` and ``type_description_hash`` per topic and ``ros_distro: jazzy``.

Two modes:

- ``atomic=True`` (the converter): the bag is written inside a hidden temporary folder next to the target and
  renamed into place when it is closed, so a failure or interruption never leaves a half-written bag;
- ``atomic=False`` (the recorder): the bag is written in place and :meth:`BagWriter.flush` pushes the
  buffered MCAP chunk to disk, so a recorder that is killed leaves an MCAP file without footer that
  :mod:`zone_group_ros.bags.reader` can still replay up to the last flush.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from zone_group_ros.bags.typestore import ensure_types, make_typestore, message_definition, type_hash
from zone_group_ros.errors import BagError, ZoneGroupError

#: rosbag2 metadata version written: 9 is what ROS 2 Jazzy's rosbag2 writes and reads.
BAG_VERSION = 9
#: ``ros_distro`` written (``$ROS_DISTRO`` when it is set, as rosbag2 does).
ROS_DISTRO = 'jazzy'
#: rmw's RMW_DURATION_INFINITE, as rosbag2 writes it.
INFINITE = QosTime(9223372036, 854775807)
#: The player's default offer (reliable, keep-last 100, volatile): the QoS written for converted bags.
PLAYER_QOS = Qos(QosHistory.KEEP_LAST, 100, QosReliability.RELIABLE, QosDurability.VOLATILE, INFINITE, INFINITE,
                 QosLiveliness.AUTOMATIC, INFINITE, False)
_CHUNK_SIZE = 1024 * 1024


def dump_qos(profiles: Sequence[Qos]) -> str:
    """QoS profiles as the YAML text rosbag2 (metadata version 9) stores in ``offered_qos_profiles``."""
    if not profiles:
        return ''
    stream = io.StringIO()
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.dump(dump_qos_v9(list(profiles)), stream)
    return stream.getvalue().strip()


@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    digest: str
    qos: str
    count: int = 0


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
        self._dir: Path | None = None
        self._stream: BinaryIO | None = None
        self._mcap: McapWriter | None = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.bytes_written = 0
        self._start = 2**63 - 1
        self._end = 0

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

    @property
    def _mcap_path(self) -> Path:
        assert self._dir is not None
        return self._dir / f'{self.path.name}.mcap'

    def open(self) -> None:
        """Create the bag (in its temporary folder when atomic)."""
        try:
            if self.atomic:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._tmpdir = Path(tempfile.mkdtemp(prefix=f'.{self.path.name}.partial-', dir=self.path.parent))
                self._dir = self._tmpdir / self.path.name
            else:
                self._dir = self.path
            self._dir.mkdir(parents=not self.atomic)
            self._stream = self._mcap_path.open('xb')
            self._mcap = McapWriter(self._stream, chunk_size=_CHUNK_SIZE, compression=CompressionType.NONE,
                                    enable_crcs=True)
            self._mcap.start(profile='ros2', library='zone_group_ros (mcap python writer)')
        except OSError as exc:
            self._cleanup_tmp()
            raise BagError(f'cannot create bag {self.path}: {exc}') from exc

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> message type of the topics added so far."""
        return {t: c.msgtype for t, c in self._topics.items()}

    def add_topic(self, topic: str, msgtype: str, *, msgdef: str | None = None, rihs01: str | None = None,
                  qos: Sequence[Qos] | None = None) -> None:
        """Add a topic of a given type; the type's full definition and hash are embedded in the bag.

        ``msgdef``/``rihs01`` may be given to copy a definition from another bag (types unknown here).
        ``qos`` are the offered QoS profiles: the publishers', for a recording; default (None) the
        player's default offer :data:`PLAYER_QOS`, for bags written here (conversions).

        Raises
        ------
        BagError
            If the bag is not open, the topic was added already, or the type is unknown or unparsable.
        """
        if self._mcap is None:
            raise BagError('bag is not open')
        if topic in self._topics:
            raise BagError(f'topic {topic} added twice')
        try:
            if msgdef is None:
                msgdef, rihs01 = self._definition(msgtype, rihs01)
            elif rihs01 is None:
                rihs01 = type_hash(msgtype, self.typestore)
            schema_id = self._schemas.get(msgtype)
            if schema_id is None:
                schema_id = self._mcap.register_schema(msgtype, 'ros2msg', msgdef.encode('utf-8'))
                self._schemas[msgtype] = schema_id
            qos_text = dump_qos([PLAYER_QOS] if qos is None else qos)
            channel = self._mcap.register_channel(topic, 'cdr', schema_id, {
                'offered_qos_profiles': qos_text, 'topic_type_hash': rihs01 or ''})
        except ZoneGroupError:
            raise
        except Exception as exc:  # a definition that cannot be encoded must not kill a recorder
            raise BagError(f'{self.path}: cannot add topic {topic} [{msgtype}]: {exc}') from exc
        self._topics[topic] = _Topic(topic, msgtype, channel, rihs01 or '', qos_text)
        self.counts[topic] = 0

    def _definition(self, msgtype: str, rihs01: str | None) -> tuple[str, str]:
        """Schema text and hash: from the installed ``.msg`` files, else from the typestore."""
        try:
            text = message_definition(msgtype)
        except BagError:
            if msgtype not in self.typestore.fielddefs:
                ensure_types(self.typestore, [msgtype])  # raises the 'not known' error
            text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        if not rihs01:
            if msgtype not in self.typestore.fielddefs:
                # e.g. wstring fields: rosbags cannot hash them; installed_type_hash still may
                with contextlib.suppress(BagError):
                    ensure_types(self.typestore, [msgtype])
            rihs01 = type_hash(msgtype, self.typestore)
        return text, rihs01

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview, *,
              publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message at bag (log) time ``timestamp_ns``.

        ``publish_time_ns`` is the sender's source timestamp (default: the log time).
        """
        info = self._topics.get(topic)
        if info is None or self._mcap is None:
            raise BagError(f'topic {topic} was not added to {self.path}')
        stamp = int(timestamp_ns)
        publish = stamp if publish_time_ns is None else int(publish_time_ns)
        if not (0 <= stamp < 2**64 and 0 <= publish < 2**64):
            raise BagError(f'{topic}: time stamp {stamp} / {publish} ns is outside 0..2^64')
        payload = bytes(data)
        self._mcap.add_message(info.channel_id, log_time=stamp, data=payload, publish_time=publish,
                               sequence=info.count)
        info.count += 1
        self.counts[topic] += 1
        self.bytes_written += len(payload)
        self._start = min(self._start, stamp)
        self._end = max(self._end, stamp)

    def write_message(self, topic: str, timestamp_ns: int, message: object) -> None:
        """Serialize a typestore message object and write it.

        The CDR bytes are zero-padded to a multiple of 4, as Fast DDS pads every sample on the wire: a
        message played and recorded again then has the very same bytes in both bags.
        """
        msgtype = self._topics[topic].msgtype if topic in self._topics else None
        if msgtype is None:
            raise BagError(f'topic {topic} was not added to {self.path}')
        data = bytes(self.typestore.serialize_cdr(message, msgtype))
        pad = -len(data) % 4
        self.write(topic, timestamp_ns, data + b'\0' * pad if pad else data)

    def flush(self) -> None:
        """Push buffered messages to disk as a complete MCAP chunk (recorder crash safety)."""
        if self._mcap is not None:
            self._mcap.flush()

    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` written to ``metadata.yaml`` (version 9, as rosbag2 Jazzy)."""
        count = sum(self.counts.values())
        start = self._start if count else 0
        duration = self._end - self._start if count else 0
        name = f'{self.path.name}.mcap'
        return {
            'version': BAG_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.msgtype, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': t.qos, 'type_description_hash': t.digest},
                 'message_count': t.count}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': {},
            'ros_distro': os.environ.get('ROS_DISTRO') or ROS_DISTRO,
        }

    def close(self) -> None:
        """Finish the bag: MCAP summary and footer, ``metadata.yaml``; move it into place when atomic."""
        if self._mcap is None:
            return
        mcap, self._mcap = self._mcap, None
        try:
            info = self.metadata()
            yaml = YAML(typ='safe')
            yaml.default_flow_style = False
            text = io.StringIO()
            yaml.dump(info, text)
            mcap.add_metadata('rosbag2', {'serialized_metadata': text.getvalue()})
            mcap.finish()
            assert self._stream is not None and self._dir is not None
            self._stream.close()
            full = io.StringIO()
            yaml.dump({'rosbag2_bagfile_information': info}, full)
            tmp = self._dir / 'metadata.yaml.tmp'
            tmp.write_text(full.getvalue(), encoding='utf-8')
            tmp.replace(self._dir / 'metadata.yaml')
            if self._tmpdir is not None:
                if self.path.exists():
                    raise BagError(f'{self.path} appeared while writing, not overwriting')
                self._dir.rename(self.path)
        except OSError as exc:
            self._cleanup_tmp()
            raise BagError(f'cannot finish bag {self.path}: {exc}') from exc
        except BaseException:
            self._cleanup_tmp()
            raise
        self._cleanup_tmp()

    def abort(self) -> None:
        """Stop writing; an atomic bag is removed, an in-place bag is left without footer and metadata."""
        self._mcap = None
        stream, self._stream = self._stream, None
        if stream is not None:
            with contextlib.suppress(Exception):  # abort must not hide the original error
                stream.close()
        self._cleanup_tmp()

    def _cleanup_tmp(self) -> None:
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            self._tmpdir = None
