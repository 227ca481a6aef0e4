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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping import clustering
from zone_group_ros.grouping.filtering import FilterRules, keep_mask, validate_frame
from zone_group_ros.grouping.parameters import ALL_METHODS as ALL_METHODS
from zone_group_ros.grouping.parameters import BOX_METHODS as BOX_METHODS
from zone_group_ros.grouping.parameters import GROUND_METHODS, GROUPING_PARAMETERS, METHODS, TEMPORAL, ZONE_METHODS
from zone_group_ros.grouping.parameters import MAX_IMAGE_SIZE as MAX_IMAGE_SIZE
from zone_group_ros.grouping.parameters import MAX_RATIO as MAX_RATIO
from zone_group_ros.grouping.zones import assign_zones, zone_dividers
from zone_group_ros.settings.spec import validate
from zone_group_ros.types import Box, Frame, Group, Pedestrian

#: Default node name whose section :meth:`GroupingParams.from_yaml` reads.
NODE_NAME = 'grouping_node'
_DEFAULTS = GROUPING_PARAMETERS.defaults()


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

    method: str = _DEFAULTS['method']
    pedestrian_classes: tuple[str, ...] = _DEFAULTS['pedestrian_classes']
    require_consider: bool = _DEFAULTS['require_consider']
    min_visibility: float = _DEFAULTS['min_visibility']
    horizon_ratio: float = _DEFAULTS['horizon_ratio']
    eps_ratio: float = _DEFAULTS['eps_ratio']
    kmeans_k_min: int = _DEFAULTS['kmeans_k_min']
    kmeans_k_max: int = _DEFAULTS['kmeans_k_max']
    zone_kmeans_k_min: int = _DEFAULTS['zone_kmeans_k_min']
    zone_kmeans_k_max: int = _DEFAULTS['zone_kmeans_k_max']
    grid_columns: int = _DEFAULTS['grid_columns']
    grid_rows: int = _DEFAULTS['grid_rows']
    zone_gap_ratio: float = _DEFAULTS['zone_gap_ratio']
    min_zone_dividers: int = _DEFAULTS['min_zone_dividers']
    fixed_zone_dividers: tuple[float, ...] = _DEFAULTS['fixed_zone_dividers']
    image_width: int = _DEFAULTS['image_width']
    image_height: int = _DEFAULTS['image_height']
    ground_eps: float = _DEFAULTS['ground_eps']
    temporal_base_method: str = _DEFAULTS['temporal_base_method']
    track_ids: str = _DEFAULTS['track_ids']
    assoc_gate: float = _DEFAULTS['assoc_gate']
    assoc_gate_speed: float = _DEFAULTS['assoc_gate_speed']
    assoc_min_height_ratio: float = _DEFAULTS['assoc_min_height_ratio']
    assoc_max_age: float = _DEFAULTS['assoc_max_age']
    assoc_velocity_tau: float = _DEFAULTS['assoc_velocity_tau']
    temporal_tau: float = _DEFAULTS['temporal_tau']
    temporal_prior: float = _DEFAULTS['temporal_prior']
    temporal_current_weight: float = _DEFAULTS['temporal_current_weight']
    temporal_max_dt: float = _DEFAULTS['temporal_max_dt']
    temporal_base_weight: float = _DEFAULTS['temporal_base_weight']
    temporal_max_distance: float = _DEFAULTS['temporal_max_distance']
    temporal_companion_distance: float = _DEFAULTS['temporal_companion_distance']
    temporal_min_height_ratio: float = _DEFAULTS['temporal_min_height_ratio']
    temporal_max_speed_diff: float = _DEFAULTS['temporal_max_speed_diff']
    temporal_link_threshold: float = _DEFAULTS['temporal_link_threshold']
    temporal_split_distance: float = _DEFAULTS['temporal_split_distance']

    def __post_init__(self) -> None:
        """Check every value (:data:`~zone_group_ros.grouping.parameters.GROUPING_PARAMETERS`); raises ConfigError
        naming the parameter and the reason. Sequences given as lists (YAML, ROS arrays) become tuples."""
        checked = validate(GROUPING_PARAMETERS, {f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        for name, value in checked.items():
            object.__setattr__(self, name, tuple(value) if isinstance(value, list) else value)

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
        unknown = sorted(set(values) - set(GROUPING_PARAMETERS))
        if unknown:
            raise ConfigError(f"unknown grouping parameter(s): {', '.join(unknown)}")
        changes = validate(GROUPING_PARAMETERS, dict(values))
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
        from zone_group_ros.settings.files import node_section_key

        key = node_section_key(data, node_name)
        section = None if key is None else data[key]
        if section is None:
            return cls()
        values = section.get('ros__parameters', None) if isinstance(section, dict) else None
        if isinstance(section, dict) and section.get('ros__parameters', {}) is None:
            values = {}  # an empty 'ros__parameters:' section
        if not isinstance(values, dict):
            raise ConfigError(f'parameter file {path}: /{node_name} has no ros__parameters mapping')
        from zone_group_ros.geometry.parameters import GROUND_PARAMETERS

        values = {k: v for k, v in values.items() if k not in GROUND_PARAMETERS}  # the node's camera parameters
        try:
            return cls.from_mapping(values)
        except ConfigError as exc:
            raise ConfigError(f'parameter file {path}: {exc}') from exc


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


@dataclass(frozen=True)
class _ClusterInputs:
    """What a clustering method of :func:`group_frame` works on (the kept pedestrians')."""

    points: NDArray[np.float64]  # foot points (N, 2), pixels
    widths: NDArray[np.float64]  # box widths (N,), pixels
    zones: NDArray[np.int64]  # zone of each (N,), -1 without zones
    width: int  # image size, pixels (0: unknown)
    height: int
    ground: NDArray[np.float64] | None  # ground positions (N, 2), metres: ground methods only


def _ground_dbscan(c: _ClusterInputs, p: GroupingParams) -> NDArray[np.int64]:
    if c.ground is None:  # group_frame refuses a ground method without positions before clustering
        raise ConfigError('ground-dbscan needs ground positions')
    return ground_dbscan(c.ground, p.ground_eps)


#: method -> its clustering of the kept pedestrians (labels 0..K-1).
_CLUSTER: dict[str, Callable[[_ClusterInputs, GroupingParams], NDArray[np.int64]]] = {
    'kmeans': lambda c, p: clustering.kmeans_elbow(c.points, p.kmeans_k_min, p.kmeans_k_max),
    'dbscan': lambda c, p: clustering.dbscan_elbow(c.points),
    'grid': lambda c, p: clustering.grid_cells(c.points, c.width, c.height, p.grid_columns, p.grid_rows),
    'z-kmeans': lambda c, p: clustering.zone_kmeans(c.points, c.zones, p.zone_kmeans_k_min, p.zone_kmeans_k_max),
    'z-dbscan': lambda c, p: clustering.zone_dbscan(c.points, c.widths, c.zones, p.eps_ratio),
    'ground-dbscan': _ground_dbscan,
}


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
    if kept:
        inputs = _ClusterInputs(points, widths, zones, width, height, kept_ground)
        labels = _CLUSTER[chosen](inputs, params)
    else:
        labels = np.zeros(0, dtype=np.int64)
    groups = build_groups(kept, labels, zones) if with_groups else ()
    return GroupingResult(kept, labels, zones, groups, dividers)
