"""Declarative parameter specs: one :class:`ParamTable` per component and per node, the single source of its
parameters' defaults, descriptions (with units), ranges, choices and read-only flags.

From a table come: the defaults (:meth:`ParamTable.defaults`, e.g. ``TrackingConfig``'s), the checks
(:func:`validate`, the one place a parameter value is checked, in one message style), the rclpy
``ParameterDescriptor``\\ s (``ros/node_base.py``: ``floating_point_range``, ``integer_range``, ``read_only``,
``additional_constraints``) and ``docs/parameters.md`` (``ros/param_docs.py``). A component's table sits beside
the component (``tracking/config.py``, ``grouping/parameters.py``, ``geometry/parameters.py``,
``detection/parameters.py``); a node's table is the component tables it uses plus its own topics, QoS and periods.

This module is at the top level because every layer uses it (the ROS-free core for its defaults and checks, the
nodes for their descriptors); it imports nothing but ``errors``.

Messages name the parameter: ``tracker must be one of csrt, kcf, flow, got 'csrtt'``, ``scale must be in (0, 1],
got 1.5``, ``qos_depth must be >= 1, got 0``, ``rate must be finite, got nan``, ``eps_ratio must be a number, got
'abc'``. Two rules keep descriptions honest (checked when a spec is built): a parameter is ``read_only`` exactly
when its description says "read at start-up", and a number with neither bound says "unbounded".
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from zone_group_ros.errors import ConfigError

Kind = Literal['bool', 'int', 'double', 'string', 'int_array', 'double_array', 'string_array']
#: The words that mark a parameter read only at start-up (and so ``read_only``) in its description.
READ_AT_STARTUP = 'read at start-up'
#: The word a number parameter without any bound must carry in its description.
UNBOUNDED = 'unbounded'
#: Longest time a seconds parameter may give (about 11.6 days): far beyond any wait or period a pipeline needs,
#: and far inside what rclpy timers and Durations (int64 nanoseconds) and threading waits can hold.
MAX_SECONDS = 1e6
_NUMERIC = ('int', 'double', 'int_array', 'double_array')
_INT64 = (-2 ** 63, 2 ** 63 - 1)
_WHAT = {'bool': 'a boolean', 'int': 'an integer', 'double': 'a number', 'string': 'a string'}


def _kind_of(default: Any) -> Kind:
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'double'
    if isinstance(default, str):
        return 'string'
    if isinstance(default, (list, tuple)) and default:
        element = _kind_of(default[0])
        if element in ('int', 'double', 'string'):
            return f'{element}_array'  # type: ignore[return-value]
    raise ConfigError(f'cannot infer the parameter type of default {default!r}: give kind')


def number_text(x: float) -> str:
    """A bound as people write it: ``0``, ``0.5``, ``1e6``, ``4294967295``."""
    if isinstance(x, int) or (x == int(x) and abs(x) < 1e5):
        return str(int(x))
    text = f'{x:g}'
    return text.replace('e+0', 'e').replace('e+', 'e').replace('e-0', 'e-')


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, default, description (with units) and what values it takes.

    Attributes
    ----------
    name, default, description
        Sequences as defaults are kept as tuples (hashable); :attr:`ros_default` is the list ROS takes.
    kind
        Inferred from the default; give it for an empty array default.
    minimum, maximum
        Bounds of a number (of each element of a number array); None: no bound on that side.
    exclusive_minimum, exclusive_maximum
        Whether that bound itself is refused (``(0, 1]``: exclusive minimum).
    choices
        The strings a string parameter (each element of a string array) may take; empty: any.
    read_only
        Read at start-up only: refused while the node runs (its description must say "read at start-up").
    length
        Arrays: the exact number of elements, or None.
    """

    name: str
    default: Any
    description: str
    kind: Kind | None = None
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
    length: int | None = None

    def __post_init__(self) -> None:
        """Infer the kind, normalise the default, and check the spec itself (a programming error raises)."""
        if isinstance(self.default, list):
            object.__setattr__(self, 'default', tuple(self.default))
        if self.kind is None:
            object.__setattr__(self, 'kind', _kind_of(self.default))
        says_startup = READ_AT_STARTUP in self.description
        if says_startup != self.read_only:
            raise ConfigError(f'parameter spec {self.name}: read_only={self.read_only} but the description '
                              f"{'says' if says_startup else 'does not say'} '{READ_AT_STARTUP}'")
        if self.kind in ('int', 'double') and self.minimum is None and self.maximum is None \
                and UNBOUNDED not in self.description:
            raise ConfigError(f"parameter spec {self.name}: a number without bounds must say '{UNBOUNDED}'")
        if (self.minimum is not None or self.maximum is not None) and self.kind not in _NUMERIC:
            raise ConfigError(f'parameter spec {self.name}: bounds on a {self.kind} parameter')
        if self.choices and self.kind not in ('string', 'string_array'):
            raise ConfigError(f'parameter spec {self.name}: choices on a {self.kind} parameter')
        self.check(self.default)

    @property
    def ros_default(self) -> Any:
        """The default in the form ROS parameters and YAML take (sequences as lists)."""
        return list(self.default) if isinstance(self.default, tuple) else self.default

    @property
    def is_array(self) -> bool:
        """Whether the parameter holds a list."""
        return str(self.kind).endswith('_array')

    def interval(self) -> str:
        """The allowed values as text: ``(0, 1]``, ``>= 1``, ``> 0``, ``one of raw, compressed``, or ''."""
        if self.choices:
            return f"one of {', '.join(self.choices)}"
        low, high = self.minimum, self.maximum
        if low is not None and high is not None:
            return (f"{'(' if self.exclusive_minimum else '['}{number_text(low)}, {number_text(high)}"
                    f"{')' if self.exclusive_maximum else ']'}")
        if low is not None:
            return f"{'>' if self.exclusive_minimum else '>='} {number_text(low)}"
        if high is not None:
            return f"{'<' if self.exclusive_maximum else '<='} {number_text(high)}"
        return ''

    def check(self, value: Any) -> Any:
        """The value converted to this parameter's type (an integer for a double becomes a float; arrays
        become lists), or ConfigError naming the parameter and what is wrong."""
        if self.is_array:
            if value is None:
                value = []
            if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
                raise ConfigError(f'{self.name} must be a list, got {value!r}')
            items = list(value)
            if self.length is not None and len(items) != self.length:
                raise ConfigError(f'{self.name} must have {self.length} elements, got {items!r}')
            element = str(self.kind).removesuffix('_array')
            return [self._scalar(f'{self.name}[{i}]', element, v) for i, v in enumerate(items)]
        return self._scalar(self.name, str(self.kind), value)

    def _scalar(self, name: str, kind: str, value: Any) -> Any:
        if kind == 'bool':
            ok = isinstance(value, bool)
        elif kind == 'int':
            ok = isinstance(value, int) and not isinstance(value, bool)
            if ok and not _INT64[0] <= value <= _INT64[1]:  # what a ROS integer parameter can hold
                raise ConfigError(f'{name} must be a 64-bit integer, got {value}')
        elif kind == 'double':
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            raise ConfigError(f'{name} must be {_WHAT[kind]}, got {value!r}')
        if kind == 'double':
            try:
                value = float(value)
            except OverflowError:  # an integer beyond 1.8e308
                value = math.inf if value > 0 else -math.inf
            if not math.isfinite(value):
                raise ConfigError(f'{name} must be finite, got {value}')
        if kind in ('int', 'double') and not self._in_range(value):
            bound = self.interval()
            raise ConfigError(f"{name} must be {'in ' if bound[0] in '([' else ''}{bound}, got {value}")
        if self.choices and value not in self.choices:
            raise ConfigError(f'{name} must be one of {", ".join(self.choices)}, got {value!r}')
        return value

    def _in_range(self, value: float) -> bool:
        low, high = self.minimum, self.maximum
        if low is not None and (value < low or (self.exclusive_minimum and value == low)):
            return False
        return not (high is not None and (value > high or (self.exclusive_maximum and value == high)))


#: A cross-field rule: the values in, a problem message (naming the parameters) or None out.
Rule = Callable[[Mapping[str, Any]], 'str | None']


@dataclass(frozen=True)
class Check:
    """A named rule over several parameters, run by :func:`validate` once every value is known good on its own
    (and only when the table holds every name it reads)."""

    name: str
    reads: tuple[str, ...]
    rule: Rule


@dataclass(frozen=True)
class ParamTable(Mapping[str, ParamSpec]):
    """The parameters of a component or node, in declaration order, with their cross-field checks."""

    specs: tuple[ParamSpec, ...]
    checks: tuple[Check, ...] = ()
    _by_name: dict[str, ParamSpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Index the specs by name; a name given twice is a programming error."""
        by_name: dict[str, ParamSpec] = {}
        for spec in self.specs:
            if spec.name in by_name:
                raise ConfigError(f'parameter {spec.name} is specified twice')
            by_name[spec.name] = spec
        object.__setattr__(self, '_by_name', by_name)

    def __getitem__(self, name: str) -> ParamSpec:
        return self._by_name[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._by_name)

    def __len__(self) -> int:
        return len(self._by_name)

    def __add__(self, other: ParamTable) -> ParamTable:
        return ParamTable(self.specs + other.specs, self.checks + other.checks)

    def defaults(self) -> dict[str, Any]:
        """Name -> default (sequences as tuples)."""
        return {s.name: s.default for s in self.specs}

    def ros_defaults(self) -> dict[str, Any]:
        """Name -> default in ROS form (sequences as lists)."""
        return {s.name: s.ros_default for s in self.specs}

    def replace(self, name: str, **changes: Any) -> ParamTable:
        """This table with one spec changed (e.g. a node's own default or description)."""
        return ParamTable(tuple(replace(s, **changes) if s.name == name else s for s in self.specs), self.checks)

    def without(self, *names: str) -> ParamTable:
        """This table without the named specs (and the checks that read them)."""
        return ParamTable(tuple(s for s in self.specs if s.name not in names),
                          tuple(c for c in self.checks if not set(c.reads) & set(names)))

    def with_checks(self, *checks: Check) -> ParamTable:
        """This table with more cross-field checks."""
        return ParamTable(self.specs, self.checks + checks)

    def validate(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """See :func:`validate`."""
        return validate(self, values)


def validate(table: ParamTable, values: Mapping[str, Any]) -> dict[str, Any]:
    """The one place parameter values are checked: each value of ``table``'s parameters in ``values`` (type, an
    integer for a double, finite doubles, range, choices, array length), then the cross-field checks whose
    parameters are all in ``values``. Names not in the table pass through untouched.

    Returns
    -------
    dict
        ``values`` with the table's values converted (integers for doubles as floats, arrays as lists).

    Raises
    ------
    ConfigError
        Naming the first bad parameter: ``scale must be in (0, 1], got 1.5``.
    """
    out = dict(values)
    for name, value in values.items():
        if name in table:
            out[name] = table[name].check(value)
    for check in table.checks:
        if all(n in out for n in check.reads):
            problem = check.rule(out)
            if problem is not None:
                raise ConfigError(problem)
    return out


def unknown_parameter_message(owner: str, names: Sequence[str], known: Iterable[str]) -> str:
    """The one wording of an unknown parameter name, with the closest known name when one is close:
    ``/tracker_node has no parameter keyframe_intervall (did you mean keyframe_interval?)``; without an
    ``owner``: ``keyframe_intervall, which no node declares (did you mean keyframe_interval?)``."""
    listed = ', '.join(names)
    text = f'{owner} has no parameter {listed}' if owner else f'{listed}, which no node declares'
    close = difflib.get_close_matches(names[0], list(known), n=1, cutoff=0.75) if names else []
    return f'{text} (did you mean {close[0]}?)' if close else text


def seconds(name: str, default: float, description: str, *, zero_ok: bool = False,
            read_only: bool = False) -> ParamSpec:
    """A seconds parameter in (0, MAX_SECONDS] (``[0, MAX_SECONDS]`` with ``zero_ok``)."""
    return ParamSpec(name, default, description, minimum=0.0, exclusive_minimum=not zero_ok,
                     maximum=MAX_SECONDS, read_only=read_only)


def at_most(low: str, high: str) -> Check:
    """A check that parameter ``high`` is not below parameter ``low``: ``kmeans_k_max (2) must not be below
    kmeans_k_min (4)``."""
    def rule(v: Mapping[str, Any]) -> str | None:
        return f'{high} ({v[high]}) must not be below {low} ({v[low]})' if v[high] < v[low] else None
    return Check(f'{low} <= {high}', (low, high), rule)
