"""A rosbags typestore for ROS 2 Jazzy with this project's ``zone_group_msgs`` types registered.

The bags this package writes embed the full message definitions (``ros2msg`` schemas in the MCAP file, with
the RIHS01 type hash in ``metadata.yaml``), so ``ros2 bag info/play`` on a real ROS install and any MCAP tool
can read them without our interface package installed.

Message definitions are looked up, in order, in ``<prefix>/share/<pkg>/msg/<Name>.msg`` for every prefix of
``AMENT_PREFIX_PATH`` and the running interpreter's prefix (where ``zone_group_msgs`` is installed into the
venv), then in this source tree's ``msg_defs/msg`` (for ``zone_group_msgs`` only).
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from zone_group_ros.errors import BagError

#: Our interface package.
MSGS_PACKAGE = 'zone_group_msgs'
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg'
_PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
    'int64', 'uint64', 'string', 'wstring', 'time', 'duration',
})


def prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>/msg``: ``AMENT_PREFIX_PATH``, then ``sys.prefix``."""
    out = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    out.append(Path(sys.prefix))
    return list(dict.fromkeys(out))


def find_msg_file(msgtype: str) -> Path | None:
    """Find the ``.msg`` file of ``pkg/msg/Name`` in the install prefixes (or the source tree), if any."""
    pkg, _, name = _split(msgtype)
    for prefix in prefixes():
        candidate = prefix / 'share' / pkg / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate
    if pkg == MSGS_PACKAGE and (_SOURCE_MSG_DIR / f'{name}.msg').is_file():
        return _SOURCE_MSG_DIR / f'{name}.msg'
    return None


def _split(msgtype: str) -> tuple[str, str, str]:
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f'message type must look like pkg/msg/Name, got {msgtype!r}')
    return parts[0], parts[1], parts[2]


def _field_types(text: str, pkg: str) -> list[str]:
    """Non-primitive field types named in a .msg text, as ``pkg/msg/Name`` (constants skipped)."""
    out = []
    for raw in text.splitlines():
        line = raw.split('#', 1)[0]
        tokens = line.split()
        if len(tokens) < 2 or '=' in line:
            continue
        typ = re.sub(r'(<=\d+)?(\[[^\]]*\])?$', '', tokens[0])
        if typ in _PRIMITIVES:
            continue
        if typ == 'Header':
            out.append('std_msgs/msg/Header')
        elif '/' in typ:
            parts = typ.split('/')
            out.append(f'{parts[0]}/msg/{parts[-1]}')
        else:
            out.append(f'{pkg}/msg/{typ}')
    return out


def ensure_types(store: Typestore, msgtypes: Iterable[str]) -> None:
    """Register ``msgtypes`` (and the types they use) in ``store`` from installed ``.msg`` files.

    Types already in the store are left alone.

    Raises
    ------
    BagError
        If a type is neither in the store nor installed.
    """
    pending = [t for t in msgtypes if t not in store.fielddefs]
    found: dict[str, str] = {}
    while pending:
        msgtype = pending.pop()
        if msgtype in found or msgtype in store.fielddefs:
            continue
        path = find_msg_file(msgtype)
        if path is None:
            raise BagError(f'message type {msgtype} is not known: no definition in the bag and no '
                           f'share/{_split(msgtype)[0]}/msg/{_split(msgtype)[2]}.msg under '
                           f'{", ".join(str(p) for p in prefixes())}')
        text = path.read_text(encoding='utf-8')
        found[msgtype] = text
        pending.extend(_field_types(text, _split(msgtype)[0]))
    typs = {}
    for msgtype, text in found.items():
        typs.update(get_types_from_msg(text, msgtype))
    if typs:
        store.register(typs)


def register_from_definitions(store: Typestore, definitions: Iterable[tuple[str, str]]) -> None:
    """Register types from embedded ``ros2msg`` definitions ``(msgtype, text)`` (rosbag2 MCAP schemas)."""
    typs = {}
    for msgtype, text in definitions:
        if msgtype not in store.fielddefs and text.strip():
            typs.update(get_types_from_msg(text, msgtype))
    if typs:
        store.register({k: v for k, v in typs.items() if k not in store.fielddefs})


@lru_cache(maxsize=1)
def _base_store() -> Typestore:
    store = get_typestore(Stores.ROS2_JAZZY)
    names = [f'{MSGS_PACKAGE}/msg/{n}' for n in ('ImageBox', 'Pedestrian', 'PedestrianArray', 'Group',
                                                   'GroupArray')]
    ensure_types(store, names)
    return store


def make_typestore() -> Typestore:
    """A fresh ROS 2 Jazzy typestore with the ``zone_group_msgs`` types registered.

    Returns a new store each call (types registered later by a caller do not leak into other callers).
    """
    base = _base_store()
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({k: v for k, v in base.fielddefs.items() if k not in store.fielddefs})
    return store
