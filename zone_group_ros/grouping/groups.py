"""The single grouping entry point used by the CLI, the grouping node and the benchmarks.

``group_frame(frame, params)`` validates the boxes, filters the pedestrians (Section III.B), detects zones for
the zone-based methods (Section IV.A), clusters the foot points with the chosen method and builds one
:class:`~zone_group_ros.types.Group` per cluster: the union of the member boxes, the member ids and the zone.

:class:`GroupingParams` holds every knob; its field names are the grouping node's ROS parameter names, and
:meth:`GroupingParams.from_yaml` reads them from a ``/grouping_node: ros__parameters:`` section of a
``config/*.yaml`` file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping import clustering
from zone_group_ros.grouping.filtering import (
    DEFAULT_PEDESTRIAN_CLASSES,
    FilterRules,
    keep_mask,
    validate_frame,
)
from zone_group_ros.grouping.zones import (
    DEFAULT_FIXED_DIVIDERS,
    DEFAULT_GAP_RATIO,
    DEFAULT_MIN_DIVIDERS,
    assign_zones,
    zone_dividers,
)
from zone_group_ros.types import Box, Frame, Group, Pedestrian

#: Method names, as in ``zone_group_msgs/GroupArray.method``.
#: The paper's five image-plane methods (what the evaluation, benchmarks and ``zone-group group`` iterate over).
METHODS: tuple[str, ...] = ('kmeans', 'dbscan', 'grid', 'z-kmeans', 'z-dbscan')
#: Methods that cluster ground positions (metres) and need ``group_frame(..., ground=...)``.
GROUND_METHODS: tuple[str, ...] = ('ground-dbscan',)
#: The online method that keeps state across keyframes (``zone_group_ros.grouping.temporal``).
TEMPORAL = 'temporal'
#: The methods that need the boxes only (what the offline CLI, the evaluation and the benchmarks run).
BOX_METHODS: tuple[str, ...] = METHODS + (TEMPORAL,)
#: Every method name the grouping node accepts.
ALL_METHODS: tuple[str, ...] = BOX_METHODS + GROUND_METHODS
#: Methods that split the image into zones first.
ZONE_METHODS: frozenset[str] = frozenset({'z-kmeans', 'z-dbscan'})
#: Largest eps_ratio and zone_gap_ratio: a million box widths already joins (or never splits) everything, and
#: the bound keeps ratio x width finite for every valid box (widths up to 2**52 px, see filtering.MAX_COORDINATE).
MAX_RATIO = 1e6
#: Largest image_width / image_height: the messages' uint32 fields.
MAX_IMAGE_SIZE = 2 ** 32 - 1
#: Default node name whose section :meth:`GroupingParams.from_yaml` reads.
NODE_NAME = 'grouping_node'


@dataclass(frozen=True)
class GroupingParams:
    """Every grouping knob; the field names are the grouping node's parameter names.

    Attributes
    ----------
    method
        One of :data:`ALL_METHODS`.
    pedestrian_classes
        Class names kept by the filter (case-insensitive); empty keeps every class.
    require_consider
        Drop pedestrians with score exactly 0 (MOT ground truth's *consider* flag).
    min_visibility
        Drop pedestrians whose known visibility is below this (0 keeps all).
    horizon_ratio
        Far-away filter: drop foot lines above ``horizon_ratio * image height`` (paper: 0.5; 0 disables).
    eps_ratio
        Z-DBSCAN: epsilon = mean box width in the zone x eps_ratio. The paper uses "a ratio" without a value;
        1.5 is our choice (centres of people walking side by side are about one to two box widths apart). On
        two 60-frame synthetic street sequences (``zone-group synth`` seeds 0 and 1, human view) 1.5 scored the
        best mean ARI (0.845, 0.979; 1.0 gave 0.537, 0.699; 2.0 gave 0.845, 0.962); on the overhead ETH/UCY
        scenes 2.0 did better (seq_eth 0.617 vs 0.493), which suits their different geometry.
    kmeans_k_min, kmeans_k_max
        K-Means k window for the elbow (paper: 4..8 on MOT17-02).
    zone_kmeans_k_min, zone_kmeans_k_max
        Z-K-Means k window per zone (not given by the paper; zones hold few pedestrians, so 1..4).
    grid_columns, grid_rows
        Grid method cells across and down the image (paper's best: 4 x 7 on MOT17-02, 6 x 4 on KITTI).
    zone_gap_ratio
        Zone divider where the foot-line gap exceeds this x the mean width of the two boxes (paper: 0.5).
    min_zone_dividers
        Fewer detected dividers than this selects the fixed dividers (paper: 2).
    fixed_zone_dividers
        The fixed fallback dividers as fractions of the image height (paper: three unspecified values).
    image_width, image_height
        Image size used when the input does not carry one (0: unknown).
    ground_eps
        ground-dbscan: DBSCAN epsilon (MinPts 1) on the ground positions, metres. 1.5 m: people walking together
        keep within about 1-1.5 m of their nearest companion (social-force and group-walking studies put the
        mean companion distance near 0.75-1 m), while strangers passing keep more than 2 m when they can.
    temporal_base_method
        ``temporal``: the single-frame method clustered on each keyframe (one of :data:`METHODS`).
    track_ids
        ``temporal``: ``associate`` (track ids from the association; input ids ignored) or ``given`` (the
        input ids are track ids, e.g. ground truth).
    assoc_gate, assoc_gate_speed, assoc_min_height_ratio, assoc_max_age, assoc_velocity_tau
        The association's gate (box heights), its growth per second unseen (heights/s), the smallest box-height
        ratio of a match, the seconds a track is kept unseen (also how long a lost group's id is remembered)
        and the velocity smoothing time constant (s); see :mod:`zone_group_ros.grouping.association`.
    temporal_tau
        Forgetting time constant of the pair evidence, seconds.
    temporal_prior
        Seconds of "not together" every pair starts with (shrinks the evidence of short meetings).
    temporal_current_weight
        Extra seconds of weight of the current keyframe's observation in the pair evidence.
    temporal_max_dt
        Largest weight (seconds) of one keyframe's observation (after a long gap).
    temporal_base_weight
        Weight of the base clustering's co-membership in a pair observation, in [0, 1]; the proximity test
        gets the rest.
    temporal_max_distance, temporal_min_height_ratio, temporal_max_speed_diff
        The proximity test: foot distance (box heights), smallest box-height ratio, velocity difference
        (heights per second).
    temporal_companion_distance
        Pairs walking in step (known velocities within half of ``temporal_max_speed_diff``) count as close up to
        this foot distance (box heights); at most ``temporal_max_distance`` disables it.
    temporal_link_threshold
        Smallest mean pair evidence that joins two parts into one group, in (0, 1].
    temporal_split_distance
        Pairs farther apart than this (box heights) cannot be linked on a keyframe.

    The temporal defaults were chosen by a grid search (``tools/tune_temporal.py``) on the ETH/UCY scenes, the
    synthetic scene, MOT17-02 and KITTI-0013; see :mod:`zone_group_ros.grouping.temporal`.
    """

    method: str = 'z-dbscan'
    pedestrian_classes: tuple[str, ...] = DEFAULT_PEDESTRIAN_CLASSES
    require_consider: bool = True
    min_visibility: float = 0.0
    horizon_ratio: float = 0.5
    eps_ratio: float = 1.5
    kmeans_k_min: int = 4
    kmeans_k_max: int = 8
    zone_kmeans_k_min: int = 1
    zone_kmeans_k_max: int = 4
    grid_columns: int = 4
    grid_rows: int = 7
    zone_gap_ratio: float = DEFAULT_GAP_RATIO
    min_zone_dividers: int = DEFAULT_MIN_DIVIDERS
    fixed_zone_dividers: tuple[float, ...] = field(default=DEFAULT_FIXED_DIVIDERS)
    image_width: int = 0
    image_height: int = 0
    ground_eps: float = 1.5
    temporal_base_method: str = 'z-dbscan'
    track_ids: str = 'associate'
    assoc_gate: float = 1.0
    assoc_gate_speed: float = 1.0
    assoc_min_height_ratio: float = 0.5
    assoc_max_age: float = 2.0
    assoc_velocity_tau: float = 0.5
    temporal_tau: float = 10.0
    temporal_prior: float = 0.5
    temporal_current_weight: float = 0.5
    temporal_max_dt: float = 1.0
    temporal_base_weight: float = 0.1
    temporal_max_distance: float = 1.0
    temporal_companion_distance: float = 1.35
    temporal_min_height_ratio: float = 0.7
    temporal_max_speed_diff: float = 0.5
    temporal_link_threshold: float = 0.5
    temporal_split_distance: float = 3.0

    def __post_init__(self) -> None:
        """Check every value; raises ConfigError naming the parameter and the reason."""
        # Normalise sequences given as lists (YAML, ROS arrays) to tuples.
        object.__setattr__(self, 'pedestrian_classes', tuple(str(c) for c in self.pedestrian_classes))
        try:
            dividers = tuple(float(d) for d in self.fixed_zone_dividers)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f'fixed_zone_dividers must be a list of numbers, got {self.fixed_zone_dividers!r}') from exc
        object.__setattr__(self, 'fixed_zone_dividers', dividers)
        problem = self._problem()
        if problem is not None:
            raise ConfigError(problem)

    def _problem(self) -> str | None:
        if self.method not in ALL_METHODS:
            return f"method '{self.method}' is not one of {', '.join(ALL_METHODS)}"
        problem = self._temporal_problem()
        if problem is not None:
            return problem
        for name in ('min_visibility', 'horizon_ratio', 'eps_ratio', 'zone_gap_ratio', 'ground_eps'):
            value = getattr(self, name)
            if not math.isfinite(value):
                return f'{name} must be finite, got {value}'
        if not 0.0 <= self.min_visibility <= 1.0:
            return f'min_visibility must be in [0, 1], got {self.min_visibility}'
        if not 0.0 <= self.horizon_ratio < 1.0:
            return f'horizon_ratio must be in [0, 1), got {self.horizon_ratio}'
        if self.eps_ratio <= 0:
            return f'eps_ratio must be positive, got {self.eps_ratio}'
        if self.ground_eps <= 0:
            return f'ground_eps must be positive metres, got {self.ground_eps}'
        if self.zone_gap_ratio < 0:
            return f'zone_gap_ratio must not be negative, got {self.zone_gap_ratio}'
        for name in ('eps_ratio', 'zone_gap_ratio'):
            if getattr(self, name) > MAX_RATIO:
                return f'{name} must be at most {MAX_RATIO:g}, got {getattr(self, name)}'
        for low, high in (('kmeans_k_min', 'kmeans_k_max'), ('zone_kmeans_k_min', 'zone_kmeans_k_max')):
            lo, hi = getattr(self, low), getattr(self, high)
            if lo < 1:
                return f'{low} must be at least 1, got {lo}'
            if hi < lo:
                return f'{high} ({hi}) must not be below {low} ({lo})'
        for name in ('grid_columns', 'grid_rows'):
            if getattr(self, name) < 1:
                return f'{name} must be at least 1, got {getattr(self, name)}'
        if self.min_zone_dividers < 0:
            return f'min_zone_dividers must not be negative, got {self.min_zone_dividers}'
        if self.min_zone_dividers > 0 and not self.fixed_zone_dividers:
            return 'fixed_zone_dividers must not be empty while min_zone_dividers > 0'
        for value in self.fixed_zone_dividers:
            if not (math.isfinite(value) and 0.0 < value < 1.0):
                return f'fixed_zone_dividers must be fractions of the image height in (0, 1), got {value}'
        for name in ('image_width', 'image_height'):
            if getattr(self, name) < 0:
                return f'{name} must not be negative, got {getattr(self, name)}'
            if getattr(self, name) > MAX_IMAGE_SIZE:
                return f'{name} must be at most {MAX_IMAGE_SIZE} (uint32, as in the messages), got {getattr(self, name)}'
        return None

    def _temporal_problem(self) -> str | None:
        from zone_group_ros.grouping.association import association_problem

        if self.temporal_base_method not in METHODS:
            return f"temporal_base_method '{self.temporal_base_method}' is not one of {', '.join(METHODS)}"
        # association_problem checks the values of an AssociationParams without building one (which raises)
        from zone_group_ros.grouping.association import AssociationParams

        probe = object.__new__(AssociationParams)
        for key, value in self._association_values().items():
            object.__setattr__(probe, key, value)
        problem = association_problem(probe)
        if problem is not None:
            return problem
        for name in ('temporal_tau', 'temporal_prior', 'temporal_current_weight', 'temporal_max_dt', 'temporal_base_weight',
                     'temporal_max_distance', 'temporal_companion_distance', 'temporal_min_height_ratio', 'temporal_max_speed_diff',
                     'temporal_link_threshold', 'temporal_split_distance'):
            value = getattr(self, name)
            if not math.isfinite(value):
                return f'{name} must be finite, got {value}'
        for name in ('temporal_tau', 'temporal_max_dt', 'temporal_max_distance', 'temporal_companion_distance',
                     'temporal_max_speed_diff',
                     'temporal_split_distance'):
            if getattr(self, name) <= 0:
                return f'{name} must be positive, got {getattr(self, name)}'
        for name in ('temporal_prior', 'temporal_current_weight'):
            if getattr(self, name) < 0:
                return f'{name} must not be negative, got {getattr(self, name)}'
        for name in ('temporal_min_height_ratio', 'temporal_link_threshold'):
            if not 0.0 < getattr(self, name) <= 1.0:
                return f'{name} must be in (0, 1], got {getattr(self, name)}'
        if not 0.0 <= self.temporal_base_weight <= 1.0:
            return f'temporal_base_weight must be in [0, 1], got {self.temporal_base_weight}'
        return None

    def _association_values(self) -> dict[str, Any]:
        return {'mode': self.track_ids, 'gate': self.assoc_gate, 'gate_speed': self.assoc_gate_speed,
                'min_height_ratio': self.assoc_min_height_ratio, 'max_age': self.assoc_max_age,
                'velocity_tau': self.assoc_velocity_tau}

    @property
    def association_params(self) -> Any:
        """The association part of the parameters (a ``zone_group_ros.grouping.association.AssociationParams``)."""
        from zone_group_ros.grouping.association import AssociationParams

        return AssociationParams(**self._association_values())

    @property
    def filter_rules(self) -> FilterRules:
        """The object-filtering part of the parameters."""
        return FilterRules(self.pedestrian_classes, self.require_consider, self.min_visibility, self.horizon_ratio)

    def to_dict(self) -> dict[str, Any]:
        """Parameter name -> value, sequences as lists (the form ROS parameters and YAML take)."""
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v
                for f in dataclasses.fields(self)}

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: GroupingParams | None = None) -> GroupingParams:
        """Parameters from a name -> value mapping, starting from ``base`` (default: the defaults).

        Raises
        ------
        ConfigError
            On an unknown parameter name, a value of the wrong type or an invalid value.
        """
        base = base or cls()
        types = {f.name: type(getattr(base, f.name)) for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(types))
        if unknown:
            raise ConfigError(f"unknown grouping parameter(s): {', '.join(unknown)}")
        changes: dict[str, Any] = {}
        for name, value in values.items():
            changes[name] = _coerce(name, value, types[name])
        return dataclasses.replace(base, **changes)

    @classmethod
    def from_yaml(cls, path: Path, node_name: str = NODE_NAME) -> GroupingParams:
        """Read the ``/<node_name>: ros__parameters:`` section of a ROS 2 parameter file.

        A file without that section gives the defaults.

        Raises
        ------
        ConfigError
            When the file cannot be read or parsed, or holds an invalid value.
        """
        import yaml

        try:
            raw = Path(path).read_bytes()
        except OSError as exc:
            raise ConfigError(f'cannot read parameter file {path}: {exc.strerror or exc}') from None
        try:
            data = yaml.safe_load(raw.decode('utf-8')) or {}
        except UnicodeDecodeError as exc:
            line = raw.count(b'\n', 0, exc.start) + 1
            raise ConfigError(f'parameter file {path}, line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x})') from None
        except yaml.YAMLError as exc:
            mark = getattr(exc, 'problem_mark', None)
            where = f', line {mark.line + 1}' if mark is not None else ''
            problem = getattr(exc, 'problem', None) or ' '.join(str(exc).split())
            raise ConfigError(f'parameter file {path}{where}: not valid YAML: {problem}') from None
        if not isinstance(data, dict):
            raise ConfigError(f'parameter file {path} is not a mapping of node names')
        section = data.get(f'/{node_name}', data.get(node_name))
        if section is None:
            return cls()
        values = section.get('ros__parameters', None) if isinstance(section, dict) else None
        if isinstance(section, dict) and section.get('ros__parameters', {}) is None:
            values = {}  # an empty 'ros__parameters:' section
        if not isinstance(values, dict):
            raise ConfigError(f'parameter file {path}: /{node_name} has no ros__parameters mapping')
        from zone_group_ros.geometry.parameters import PARAMETERS as GROUND_PARAMETERS  # noqa: PLC0415

        values = {k: v for k, v in values.items() if k not in GROUND_PARAMETERS}  # the node's camera parameters
        try:
            return cls.from_mapping(values)
        except ConfigError as exc:
            raise ConfigError(f'parameter file {path}: {exc}') from exc


def _coerce(name: str, value: Any, kind: type) -> Any:
    """Check and convert one parameter value to the field's type."""
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f'{name} must be a boolean, got {value!r}')
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{name} must be an integer, got {value!r}')
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{name} must be a number, got {value!r}')
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f'{name} must be a string, got {value!r}')
        return value
    if kind is tuple:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__'):
            raise ConfigError(f'{name} must be a list, got {value!r}')
        return tuple(value)
    raise ConfigError(f'{name}: unsupported parameter type {kind.__name__}')  # pragma: no cover


@dataclass(frozen=True)
class GroupingResult:
    """What :func:`group_frame` found in one frame.

    Attributes
    ----------
    pedestrians
        The pedestrians that survived filtering, in input order.
    labels
        Group id of each kept pedestrian (0..K-1).
    zones
        Zone of each kept pedestrian (0 = nearest); -1 for methods without zones.
    groups
        One group per label, ``groups[i].id == i``.
    dividers
        Zone divider y positions (ascending); empty for methods without zones.
    """

    pedestrians: tuple[Pedestrian, ...]
    labels: NDArray[np.int64]
    zones: NDArray[np.int64]
    groups: tuple[Group, ...]
    dividers: NDArray[np.float64]

    def label_map(self) -> dict[int, int]:
        """Pedestrian id -> group id."""
        return {p.id: int(g) for p, g in zip(self.pedestrians, self.labels)}


def foot_points(pedestrians: tuple[Pedestrian, ...] | list[Pedestrian]) -> NDArray[np.float64]:
    """(N, 2) array of foot points (bottom centre of each box)."""
    if not pedestrians:
        return np.zeros((0, 2), dtype=np.float64)
    return np.array([p.box.foot for p in pedestrians], dtype=np.float64)


def build_groups(pedestrians: tuple[Pedestrian, ...] | list[Pedestrian], labels: NDArray[np.int64],
                 zones: NDArray[np.int64]) -> tuple[Group, ...]:
    """One group per label 0..K-1: union of member boxes, member ids in input order, zone of its members."""
    if not pedestrians:
        return ()
    corners = np.array([(p.box.x, p.box.y, p.box.x2, p.box.y2) for p in pedestrians], dtype=np.float64)
    order = np.argsort(labels, kind='stable')
    sorted_labels = labels[order]
    starts = np.flatnonzero(np.r_[True, sorted_labels[1:] != sorted_labels[:-1]])
    low = np.minimum.reduceat(corners[order, :2], starts, axis=0)
    high = np.maximum.reduceat(corners[order, 2:], starts, axis=0)
    ends = np.r_[starts[1:], order.size]
    groups: list[Group] = []
    for g, (start, end) in enumerate(zip(starts, ends)):
        members = order[start:end]
        x1, y1 = low[g]
        x2, y2 = high[g]
        groups.append(Group(id=int(sorted_labels[start]), box=Box(float(x1), float(y1), float(x2 - x1), float(y2 - y1)),
                            member_ids=tuple(pedestrians[i].id for i in members), zone=int(zones[members[0]])))
    return tuple(groups)


def ground_dbscan(positions: NDArray[np.float64], eps: float) -> NDArray[np.int64]:
    """DBSCAN (MinPts 1) on ground positions (N, 2) in metres; rows with NaN (no position) are groups of one."""
    ok = np.isfinite(positions).all(axis=1)
    labels = np.empty(len(positions), dtype=np.int64)
    labels[ok] = clustering.dbscan_min_pts_1(positions[ok], eps) if ok.any() else np.zeros(0, dtype=np.int64)
    start = int(labels[ok].max()) + 1 if ok.any() else 0
    labels[~ok] = np.arange(start, start + int((~ok).sum()))
    return clustering.relabel_first_appearance(labels)


def group_frame(frame: Frame, params: GroupingParams | None = None, *, method: str | None = None,
                apply_filter: bool = True, ground: NDArray[np.float64] | None = None,
                with_groups: bool = True) -> GroupingResult:
    """Group the pedestrians of one frame.

    Parameters
    ----------
    frame
        The frame. Its image size is used when known, else ``params.image_width`` / ``image_height``.
    params
        The grouping parameters (default: :class:`GroupingParams` defaults).
    method
        Overrides ``params.method`` when given.
    apply_filter
        False skips the object filtering (all valid pedestrians are grouped).
    ground
        Ground positions of ``frame.pedestrians`` (N, 2: x right, z forward; or N, 3 camera-frame points, whose
        x and z are used), metres, NaN rows for pedestrians without one: needed by ``ground-dbscan`` only
        (see :mod:`zone_group_ros.geometry`); the other methods ignore it.
    with_groups
        False leaves ``groups`` empty (the labels only; the temporal method builds its own groups).

    Returns
    -------
    GroupingResult
        Kept pedestrians, labels, zones, groups and dividers. An empty frame gives no groups; one pedestrian
        gives one group.

    Raises
    ------
    InvalidBoxError
        When a box is not finite or has a non-positive size (naming the row).
    MissingImageSizeError
        When the far-away filter or the grid method needs an image size and none is known.
    ConfigError
        On an unknown method, or ``ground-dbscan`` without ``ground`` (or with one of the wrong shape).
    """
    params = params or GroupingParams()
    chosen = params.method if method is None else method
    if chosen == TEMPORAL:
        raise ConfigError("method 'temporal' keeps state across keyframes: use "
                          'zone_group_ros.grouping.temporal.TemporalGrouper, not group_frame')
    if chosen not in METHODS + GROUND_METHODS:
        raise ConfigError(f"method '{chosen}' is not one of {', '.join(METHODS + GROUND_METHODS)}")
    validate_frame(frame)
    width = frame.image_width or params.image_width
    height = frame.image_height or params.image_height
    if apply_filter:
        mask = np.asarray(keep_mask(frame.pedestrians, params.filter_rules, height), dtype=bool)
    else:
        mask = np.ones(len(frame.pedestrians), dtype=bool)
    kept = tuple(p for p, keep in zip(frame.pedestrians, mask) if keep)
    kept_ground = None
    if chosen in GROUND_METHODS and (kept or ground is not None):
        if ground is None:
            raise ConfigError(f'{chosen} needs ground positions (a camera model: CameraInfo and mounting)')
        g = np.asarray(ground, dtype=np.float64)
        if g.ndim != 2 or g.shape[0] != len(frame.pedestrians) or g.shape[1] not in (2, 3):
            raise ConfigError(f'ground positions must be (N, 2) or (N, 3) for {len(frame.pedestrians)} '
                              f'pedestrians, got shape {g.shape}')
        kept_ground = (g[:, [0, 2]] if g.shape[1] == 3 else g)[mask]
    points = foot_points(kept)
    widths = np.array([p.box.w for p in kept], dtype=np.float64)
    dividers = np.zeros(0, dtype=np.float64)
    zones = np.full(len(kept), -1, dtype=np.int64)
    if chosen in ZONE_METHODS and kept:
        dividers = zone_dividers(points[:, 1], widths, height, gap_ratio=params.zone_gap_ratio,
                                 min_dividers=params.min_zone_dividers, fixed_dividers=params.fixed_zone_dividers)
        zones = assign_zones(points[:, 1], dividers)
    if not kept:
        labels = np.zeros(0, dtype=np.int64)
    elif chosen == 'kmeans':
        labels = clustering.kmeans_elbow(points, params.kmeans_k_min, params.kmeans_k_max)
    elif chosen == 'dbscan':
        labels = clustering.dbscan_elbow(points)
    elif chosen == 'grid':
        labels = clustering.grid_cells(points, width, height, params.grid_columns, params.grid_rows)
    elif chosen == 'z-kmeans':
        labels = clustering.zone_kmeans(points, zones, params.zone_kmeans_k_min, params.zone_kmeans_k_max)
    elif kept_ground is not None:
        labels = ground_dbscan(kept_ground, params.ground_eps)
    else:
        labels = clustering.zone_dbscan(points, widths, zones, params.eps_ratio)
    groups = build_groups(kept, labels, zones) if with_groups else ()
    return GroupingResult(kept, labels, zones, groups, dividers)
