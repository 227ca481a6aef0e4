"""A rosbags typestore for ROS 2 Jazzy with this project's ``zone_group_msgs`` types registered.

The bags this package writes embed the full message definitions (``ros2msg`` schemas in the MCAP file, with
the RIHS01 type hash in ``metadata.yaml``), so ``ros2 bag info/play`` on a real ROS install and any MCAP tool
can read them without our interface package installed.

Message definitions are looked up, in order, in ``<prefix>/share/<pkg>/msg/<Name>.msg`` for every prefix of
``AMENT_PREFIX_PATH`` and the running interpreter's prefix (where ``zone_group_msgs`` is installed into the
venv), then in this source tree's ``msg_defs/msg`` (for ``zone_group_msgs``) and ``msg_defs_upstream/<pkg>/msg``
(upstream's own vision_msgs and tf2_msgs definitions, for bags of Detection2DArray or TFMessage topics).
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.interfaces.typing import Typesdict
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from zone_group_ros.errors import BagError

#: Our interface package.
MSGS_PACKAGE = 'zone_group_msgs'
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / 'msg_defs' / 'msg'
#: upstream interface copies (vision_msgs, tf2_msgs) that tools/setup_env.sh builds when absent
_UPSTREAM_DIR = Path(__file__).resolve().parents[2] / 'msg_defs_upstream'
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
    upstream = _UPSTREAM_DIR / pkg / 'msg' / f'{name}.msg'
    return upstream if upstream.is_file() else None


def _split(msgtype: str) -> tuple[str, str, str]:
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f'message type must look like pkg/msg/Name, got {msgtype!r}')
    return parts[0], parts[1], parts[2]


_TYPE_TOKEN = re.compile(r'^([A-Za-z_][A-Za-z0-9_/]*)')


def _field_types(text: str, pkg: str) -> list[str]:
    """Non-primitive field types named in a .msg text, as ``pkg/msg/Name``.

    The whole ``.msg`` grammar is accepted: bounded and unbounded sequences (``T[]``, ``T[<=3]``), arrays
    (``T[3]``), bounded strings (``string<=5``, ``wstring<=5``), constants (``int32 X=1``) and default
    values (``int32 x 5``). Only the base type of the first token matters here: constants always have
    primitive types, so they never name a dependency. (rosbags' parser is not used for this walk because
    it reads ``wstring`` as a message type named ``wstring`` instead of refusing it.)
    """
    out = []
    for raw in text.splitlines():
        tokens = raw.split('#', 1)[0].split()
        if len(tokens) < 2:
            continue
        match = _TYPE_TOKEN.match(tokens[0])
        if match is None:
            continue
        typ = match.group(1)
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


def _msg_closure(msgtype: str) -> dict[str, str]:
    """``.msg`` texts of ``msgtype`` and every type it uses (depth first, ``msgtype`` first).

    Raises
    ------
    BagError
        If a definition is not installed, or a file cannot be read.
    """
    found: dict[str, str] = {}
    pending = [msgtype]
    while pending:
        typ = pending.pop(0)
        if typ in found:
            continue
        path = find_msg_file(typ)
        if path is None:
            raise BagError(f'message type {typ} is not known: no definition in the bag and no '
                           f'share/{_split(typ)[0]}/msg/{_split(typ)[2]}.msg under '
                           f'{", ".join(str(p) for p in prefixes())}')
        try:
            text = path.read_text(encoding='utf-8')
        except (OSError, UnicodeDecodeError) as exc:
            raise BagError(f'{path}: cannot read the definition of {typ}: {exc}') from exc
        found[typ] = text
        pending.extend(_field_types(text, _split(typ)[0]))
    return found


def message_definition(msgtype: str) -> str:
    """The ``ros2msg`` schema text rosbag2 embeds for ``msgtype``, built from the installed ``.msg`` files.

    As rosbag2_cpp's ``LocalMessageDefinitionSource::get_full_text``: the type's ``.msg`` text, then for
    each dependency not seen yet (sorted, depth first) a newline, a line of 80 ``=``, ``MSG: pkg/Name``
    and that type's text (recursively).

    Raises
    ------
    BagError
        If a definition is not installed.
    """
    texts = _msg_closure(msgtype)
    seen: set[str] = set()

    def full(typ: str) -> str:
        text = texts[typ]
        for dep in sorted(set(_field_types(text, _split(typ)[0]))):
            if dep not in seen:
                seen.add(dep)
                pkg, _, name = _split(dep)
                text += f'\n{"=" * 80}\nMSG: {pkg}/{name}\n' + full(dep)
        return text

    return full(msgtype)


def installed_type_hash(msgtype: str) -> str:
    """The RIHS01 hash rosidl generated for an installed type (``share/<pkg>/msg/<Name>.json``), or ``''``."""
    pkg, sub, name = _split(msgtype)
    for prefix in prefixes():
        candidate = prefix / 'share' / pkg / sub / f'{name}.json'
        if candidate.is_file():
            try:
                data = json.loads(candidate.read_text(encoding='utf-8'))
                for entry in data.get('type_hashes', []):
                    if entry.get('type_name') == msgtype and str(entry.get('hash_string', '')).startswith('RIHS01_'):
                        return str(entry['hash_string'])
            except (OSError, ValueError, AttributeError, TypeError):
                continue
    return ''


def type_hash(msgtype: str, store: Typestore | None = None) -> str:
    """RIHS01 type description hash of ``msgtype`` as rosidl computes it, or ``''`` when it cannot be known.

    The hash rosidl generated for an installed type is used as it is. Otherwise it is computed with
    rosbags' ``Typestore.hash_rihs01`` from ``store``, with one correction: rosidl maps ``char`` to
    ``uint8`` before hashing (``std_msgs/msg/Char``'s generated type description has type id 3, uint8),
    while rosbags hashes it as type id 13, so ``char`` fields are rewritten to ``uint8`` in a scratch
    store first. Types rosbags cannot describe (``wstring``) get ``''``: an empty hash rather than a
    wrong one.
    """
    installed = installed_type_hash(msgtype)
    if installed or store is None or msgtype not in store.fielddefs:
        return installed
    scratch = Typestore()
    pending = [msgtype]
    while pending:
        typ = pending.pop()
        if typ in scratch.fielddefs:
            continue
        if typ not in store.fielddefs:
            return ''
        consts, fields = store.fielddefs[typ]
        new_fields: list[tuple[str, Any]] = []
        for fname, field_desc in fields:
            # (rosbags types a field descriptor as a union that mypy cannot narrow by its node kind)
            desc: Any = field_desc
            node, rest = desc
            inner = rest[0] if node in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
            if inner[0] == Nodetype.NAME:
                if inner[1].rsplit('/', 1)[-1] in ('wstring', 'wchar'):
                    return ''
                pending.append(inner[1])
            elif inner[1][0] == 'char':
                fixed = (Nodetype.BASE, ('uint8', 0))
                desc = (node, (fixed, rest[1])) if node in (Nodetype.ARRAY, Nodetype.SEQUENCE) else fixed
            new_fields.append((fname, desc))
        scratch.fielddefs[typ] = (consts, new_fields)
    try:
        return scratch.hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001  (a field kind rosbags cannot hash: no hash rather than a wrong one)
        return ''


def _parse(text: str, msgtype: str) -> Typesdict:
    """rosbags' ``.msg`` parser, with its errors as :class:`BagError`; ``wstring`` fields are refused.

    rosbags cannot (de)serialize ``wstring`` and reads it as a message type named ``wstring``: such a
    type is refused here instead of being registered broken.
    """
    try:
        typs = get_types_from_msg(text, msgtype)
    except Exception as exc:  # rosbags raises TypesysError and parser errors
        raise BagError(f'cannot parse the definition of {msgtype}: {exc}') from exc
    for name, (_consts, fields) in typs.items():
        for fname, desc in fields:
            inner = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
            if inner[0] == Nodetype.NAME and str(inner[1]).rsplit('/', 1)[-1] in ('wstring', 'wchar'):
                raise BagError(f'cannot decode {name}: field {fname} is a {inner[1].rsplit("/", 1)[-1]}, '
                               f'which rosbags does not support')
    return typs


def ensure_types(store: Typestore, msgtypes: Iterable[str]) -> None:
    """Register ``msgtypes`` (and the types they use) in ``store`` from installed ``.msg`` files.

    Types already in the store are left alone.

    Raises
    ------
    BagError
        If a type is neither in the store nor installed, or its definition cannot be parsed.
    """
    typs = {}
    for msgtype in msgtypes:
        if msgtype in store.fielddefs:
            continue
        for typ, text in _msg_closure(msgtype).items():
            if typ not in store.fielddefs and typ not in typs:
                typs.update(_parse(text, typ))
    if typs:
        try:
            store.register({k: v for k, v in typs.items() if k not in store.fielddefs})
        except Exception as exc:
            raise BagError(f'cannot register {", ".join(sorted(typs))}: {exc}') from exc


def register_from_definitions(store: Typestore, definitions: Iterable[tuple[str, str]]) -> list[str]:
    """Register types from embedded ``ros2msg`` definitions ``(msgtype, text)`` (rosbag2 MCAP schemas).

    Returns one warning per definition that cannot be used (its messages then cannot be decoded; their
    raw bytes can still be played).
    """
    warnings = []
    for msgtype, text in definitions:
        if msgtype in store.fielddefs or not text.strip():
            continue
        try:
            typs = _parse(text, msgtype)
            store.register({k: v for k, v in typs.items() if k not in store.fielddefs})
        except Exception as exc:  # noqa: BLE001  (a bad embedded definition must not stop reading)
            warnings.append(f'the embedded definition of {msgtype} is not usable: {exc}')
    return warnings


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
