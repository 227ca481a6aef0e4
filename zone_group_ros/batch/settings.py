"""``--set NODE.PARAM=V1,V2,...``: parameter overrides and sweeps, validated before any task starts.

``grouping_node.<name>`` sets a :class:`~zone_group_ros.grouping.groups.GroupingParams` field (the grouping node's
parameter names, as in ``config/*.yaml``); ``detector_node.<name>`` sets a keyword of the detector backend chosen
with ``--boxes`` (``hog_scale`` is the node's name for hog's ``scale``). Several values make a sweep; several
``--set`` options make the grid of every combination, in the order given (the last option varies fastest).

Values are read as YAML scalars (``1.5``, ``true``, ``z-dbscan``, ``[0.6, 0.7]``), split at the commas that are
not inside brackets.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from zone_group_ros.errors import BatchError, ConfigError
from zone_group_ros.grouping.groups import GroupingParams

GROUPING_NODE = 'grouping_node'
DETECTOR_NODE = 'detector_node'
NODES = (GROUPING_NODE, DETECTOR_NODE)
#: detector_node parameter names that differ from the backend's keyword.
DETECTOR_ALIASES = {'hog_scale': 'scale'}


@dataclass(frozen=True)
class SweepAxis:
    """One ``--set`` option: a parameter and the values it takes."""

    node: str
    param: str
    values: tuple[Any, ...]

    @property
    def name(self) -> str:
        """``node.param``."""
        return f'{self.node}.{self.param}'


def split_values(text: str) -> list[str]:
    """Split at the commas outside ``[...]``; ``'1.0,[0.6, 0.7]'`` -> ``['1.0', '[0.6, 0.7]']``."""
    parts: list[str] = []
    depth = 0
    current: list[str] = []
    for char in text:
        if char == ',' and depth == 0:
            parts.append(''.join(current))
            current = []
            continue
        depth += {'[': 1, ']': -1}.get(char, 0)
        if depth < 0:
            raise BatchError(f'unbalanced ] in {text!r}')
        current.append(char)
    if depth:
        raise BatchError(f'unbalanced [ in {text!r}')
    parts.append(''.join(current))
    return [p.strip() for p in parts]


def parse_value(text: str) -> Any:
    """One value as a YAML scalar or flow list; numbers YAML 1.1 reads as text (``1e3``) become numbers."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        reason = ' '.join(str(exc).split())
        raise BatchError(f'cannot read the value {text!r}: {reason}') from None
    if isinstance(value, str):
        for kind in (int, float):
            try:
                return kind(value)
            except ValueError:
                continue
    if isinstance(value, dict) or value is None:
        raise BatchError(f'the value {text!r} is not a number, boolean, text or list')
    return value


def parse_set(text: str) -> SweepAxis:
    """Parse one ``--set`` option (the parameter name is checked by :func:`validate`).

    Raises
    ------
    BatchError
        If it is not ``node.param=value[,value...]``, the node is unknown or a value is empty or unreadable.
    """
    name, sep, raw = text.partition('=')
    node, dot, param = name.strip().partition('.')
    if not sep or not dot or not node or not param.strip():
        raise BatchError(f'--set {text!r}: expected NODE.PARAM=VALUE[,VALUE...], e.g. grouping_node.eps_ratio=1.0,1.5')
    if node not in NODES:
        raise BatchError(f"--set {text!r}: unknown node '{node}' (known: {', '.join(NODES)})")
    items = split_values(raw)
    if any(not item for item in items):
        raise BatchError(f'--set {text!r}: empty value')
    try:
        values = tuple(parse_value(item) for item in items)
    except BatchError as exc:
        raise BatchError(f'--set {text!r}: {exc}') from None
    return SweepAxis(node, param.strip(), values)


def grid(axes: Sequence[SweepAxis]) -> list[dict[str, Any]]:
    """Every combination of the axes' values as ``{'node.param': value}`` (one empty setting without axes).

    Raises
    ------
    BatchError
        If a parameter is set twice.
    """
    names = [a.name for a in axes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise BatchError(f"--set names {', '.join(twice)} more than once (give every value in one --set)")
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(a.values for a in axes))]


def split_setting(setting: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A setting's grouping parameters and detector keywords (aliases resolved)."""
    grouping: dict[str, Any] = {}
    detector: dict[str, Any] = {}
    for name, value in setting.items():
        node, _, param = name.partition('.')
        if node == GROUPING_NODE:
            grouping[param] = value
        else:
            detector[DETECTOR_ALIASES.get(param, param)] = value
    return grouping, detector


def grouping_params(base: GroupingParams, setting: Mapping[str, Any]) -> GroupingParams:
    """The grouping parameters of a setting (``base`` with its ``grouping_node`` values)."""
    grouping, _ = split_setting(setting)
    return GroupingParams.from_mapping(grouping, base) if grouping else base


def validate(settings: Sequence[Mapping[str, Any]], base: GroupingParams, boxes: str) -> None:
    """Check every setting of the grid before any task starts.

    Raises
    ------
    BatchError
        Naming the setting: an unknown grouping parameter, a value of the wrong type or out of range, a
        ``detector_node`` parameter with ``--boxes gt``/``det`` or one the backend does not take.
    """
    for setting in settings:
        label = setting_label(setting)
        try:
            grouping_params(base, setting)
        except ConfigError as exc:
            raise BatchError(f'--set {label}: {exc}') from None
        _, detector = split_setting(setting)
        if not detector:
            continue
        if boxes in ('gt', 'det'):
            raise BatchError(f'--set {label}: detector_node parameters need a detector backend in --boxes, '
                             f'not {boxes}')
        from zone_group_ros.detection.factory import backend_parameters

        try:
            accepted = backend_parameters(boxes)
        except ConfigError as exc:
            raise BatchError(str(exc)) from None
        unknown = sorted(set(detector) - set(accepted))
        if unknown:
            raise BatchError(f"--set {label}: detector backend '{boxes}' does not take {', '.join(unknown)} "
                             f"(it takes: {', '.join(accepted)})")
        # The values themselves are checked when a task builds its detector (building one here, loading a model,
        # would be slow); a bad value makes every job of that setting fail with the backend's message.


def setting_label(setting: Mapping[str, Any]) -> str:
    """``grouping_node.eps_ratio=1.5,detector_node.hog_scale=1.05`` (``default`` for the empty setting)."""
    if not setting:
        return 'default'
    return ','.join(f'{name}={_text(value)}' for name, value in setting.items())


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple):
        return '[' + ', '.join(_text(v) for v in value) + ']'
    return str(value)
