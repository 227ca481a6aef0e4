"""Messages to and from plain dicts, and message classes from type names.

``rosidl_runtime_py`` (which has ``message_to_ordereddict`` / ``set_message_fields``) is not published as a
wheel, so this small equivalent is written here on purpose; it uses only the generated classes'
``get_fields_and_field_types()`` introspection.
"""

from __future__ import annotations

import importlib
from typing import Any

from zone_group_ros.errors import ZoneGroupError


def message_class(type_name: str) -> type:
    """Return the message class for ``pkg/msg/Name`` (or ``pkg/Name``)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ZoneGroupError(f'message type must look like pkg/msg/Name, got {type_name!r}')
    pkg, kind, name = parts
    try:
        module = importlib.import_module(f'{pkg}.{kind}')
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise ZoneGroupError(f'unknown message type {type_name!r}: {exc}') from exc


def type_name_of(msg_or_cls: Any) -> str:
    """Return ``pkg/msg/Name`` of a message instance or class."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    pkg, kind = cls.__module__.split('.')[:2]
    return f'{pkg}/{kind}/{cls.__name__}'


def _is_message(value: Any) -> bool:
    return hasattr(type(value), 'get_fields_and_field_types')


def message_to_dict(msg: Any) -> dict[str, Any]:
    """Convert a message to nested dicts and lists of plain Python values."""
    out: dict[str, Any] = {}
    for field in msg.get_fields_and_field_types():
        out[field] = _to_plain(getattr(msg, field))
    return out


def _to_plain(value: Any) -> Any:
    if _is_message(value):
        return message_to_dict(value)
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        seq = value.tolist() if hasattr(value, 'tolist') else value
        return [_to_plain(v) for v in seq]
    return value


def dict_to_message(cls_or_name: type | str, data: dict[str, Any]) -> Any:
    """Build a message of the given class from a (possibly partial) dict; unknown keys raise."""
    cls = message_class(cls_or_name) if isinstance(cls_or_name, str) else cls_or_name
    msg = cls()
    fields = msg.get_fields_and_field_types()
    for key, value in data.items():
        if key not in fields:
            raise ZoneGroupError(f'{type_name_of(cls)} has no field {key!r} (fields: {", ".join(fields)})')
        current = getattr(msg, key)
        setattr(msg, key, _from_plain(current, fields[key], value))
    return msg


def _from_plain(current: Any, field_type: str, value: Any) -> Any:
    if _is_message(current):
        return dict_to_message(type(current), value)
    if field_type.startswith('sequence<') and isinstance(value, list):
        inner = field_type[len('sequence<'):].split(',')[0].rstrip('>')
        if '/' in inner:
            return [dict_to_message(inner, v) for v in value]
    return value
