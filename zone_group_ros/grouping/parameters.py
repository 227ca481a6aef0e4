"""The grouping parameters (the grouping node's, and :class:`~zone_group_ros.grouping.groups.GroupingParams`'
fields): one spec, the single source of their defaults, descriptions, ranges and checks
(:mod:`zone_group_ros.settings.spec`), and the method names the ``method`` parameter chooses from.

The defaults' reasons are in :class:`~zone_group_ros.grouping.groups.GroupingParams`' docstring.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from zone_group_ros.grouping.association import TRACK_ID_MODES
from zone_group_ros.grouping.filtering import DEFAULT_PEDESTRIAN_CLASSES
from zone_group_ros.grouping.zones import DEFAULT_FIXED_DIVIDERS, DEFAULT_GAP_RATIO, DEFAULT_MIN_DIVIDERS
from zone_group_ros.settings.spec import Check, ParamSpec, ParamTable, at_most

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

_OPEN = {'minimum': 0.0, 'exclusive_minimum': True}  # > 0
_UNIT = {'minimum': 0.0, 'maximum': 1.0}  # [0, 1]
_OPEN_UNIT = {'minimum': 0.0, 'exclusive_minimum': True, 'maximum': 1.0}  # (0, 1]


def _dividers_given(v: Mapping[str, Any]) -> str | None:
    if v['min_zone_dividers'] > 0 and not v['fixed_zone_dividers']:
        return 'fixed_zone_dividers must not be empty while min_zone_dividers > 0'
    return None


def _spec(name: str, default: Any, description: str, **bounds: Any) -> ParamSpec:
    return ParamSpec(name, default, description, **bounds)


_FILTER = (
    _spec('method', 'z-dbscan', f"clustering method: {', '.join(ALL_METHODS)} (temporal: online, keeps state "
          'across messages; ground-dbscan needs the camera)', choices=ALL_METHODS),
    _spec('pedestrian_classes', DEFAULT_PEDESTRIAN_CLASSES, "class names kept (exact match): COCO 'person', KITTI "
          "'Pedestrian', MOT '1' ('-1': class absent, as in MOT det.txt); [] keeps every class",
          kind='string_array'),
    _spec('require_consider', True, 'drop pedestrians whose score is exactly 0 (MOT ground truth consider flag)'),
    _spec('min_visibility', 0.0, 'drop pedestrians whose known visibility is below this, in [0, 1]', **_UNIT),
    _spec('horizon_ratio', 0.5, 'far-away filter: drop foot lines above horizon_ratio x image height, in [0, 1); '
          '0: off', minimum=0.0, maximum=1.0, exclusive_maximum=True),
)
_IMAGE_PLANE = (
    _spec('eps_ratio', 1.5, 'z-dbscan: epsilon = mean box width in the zone x eps_ratio, in (0, 1e6]',
          maximum=MAX_RATIO, **_OPEN),
    _spec('kmeans_k_min', 4, 'kmeans: smallest k of the elbow window, >= 1', minimum=1),
    _spec('kmeans_k_max', 8, 'kmeans: largest k of the elbow window, >= kmeans_k_min', minimum=1),
    _spec('zone_kmeans_k_min', 1, 'z-kmeans: smallest k per zone, >= 1', minimum=1),
    _spec('zone_kmeans_k_max', 4, 'z-kmeans: largest k per zone, >= zone_kmeans_k_min', minimum=1),
    _spec('grid_columns', 4, 'grid: cells across the image, >= 1', minimum=1),
    _spec('grid_rows', 7, 'grid: cells down the image, >= 1', minimum=1),
    _spec('zone_gap_ratio', DEFAULT_GAP_RATIO, 'zones: divider where the foot-line gap exceeds this x the mean box '
          'width, in [0, 1e6]', minimum=0.0, maximum=MAX_RATIO),
    _spec('min_zone_dividers', DEFAULT_MIN_DIVIDERS, 'zones: fewer detected dividers than this selects '
          'fixed_zone_dividers, >= 0', minimum=0),
    _spec('fixed_zone_dividers', DEFAULT_FIXED_DIVIDERS, 'zones: fallback dividers as fractions of the image '
          'height, each in (0, 1)', kind='double_array', minimum=0.0, maximum=1.0, exclusive_minimum=True,
          exclusive_maximum=True),
    _spec('image_width', 0, 'image width used when the input carries none (0: unknown), pixels, in '
          '[0, 2**32 - 1]', minimum=0, maximum=MAX_IMAGE_SIZE),
    _spec('image_height', 0, 'image height used when the input carries none (0: unknown), pixels, in '
          '[0, 2**32 - 1]', minimum=0, maximum=MAX_IMAGE_SIZE),
    _spec('ground_eps', 1.5, 'ground-dbscan: DBSCAN epsilon on the ground positions, metres, > 0 (needs the '
          'camera: camera_info_topic and the mounting parameters)', **_OPEN),
)
_TEMPORAL = (
    _spec('temporal_base_method', 'z-dbscan', 'temporal: single-frame method clustered on each keyframe, one of '
          f"{', '.join(METHODS)}", choices=METHODS),
    _spec('track_ids', 'associate', f"temporal: {' or '.join(TRACK_ID_MODES)} (associate: track ids from the "
          'association, input ids ignored; given: the input ids are track ids)', choices=TRACK_ID_MODES),
    _spec('assoc_gate', 1.0, 'temporal: largest predicted-to-detected foot distance of a match, box heights, > 0',
          **_OPEN),
    _spec('assoc_gate_speed', 1.0, 'temporal: gate growth per second a track was unseen, box heights per second, '
          '>= 0', minimum=0.0),
    _spec('assoc_min_height_ratio', 0.5, 'temporal: smallest box-height ratio of a match, in (0, 1]', **_OPEN_UNIT),
    _spec('assoc_max_age', 2.0, 'temporal: seconds a track (and a lost group id) is kept unseen, >= 0',
          minimum=0.0),
    _spec('assoc_velocity_tau', 0.5, 'temporal: time constant of the velocity smoothing, seconds, > 0', **_OPEN),
    _spec('assoc_keep_missed', 0, 'temporal: keyframes a followed pedestrian the detector misses stays in its group, '
          'predicted from its velocity (tracks through misses), in [0, 1000]; 0: off (the default: 1 moved two '
          'docs/results.md scores in the 4th decimal)', minimum=0, maximum=1000),
    _spec('temporal_tau', 10.0, 'temporal: forgetting time constant of the pair evidence, seconds, > 0', **_OPEN),
    _spec('temporal_prior', 0.5, 'temporal: seconds of "not together" each pair starts with, >= 0', minimum=0.0),
    _spec('temporal_current_weight', 0.5, 'temporal: extra seconds of weight of the current keyframe observation, '
          '>= 0', minimum=0.0),
    _spec('temporal_max_dt', 1.0, 'temporal: largest weight of one keyframe observation, seconds, > 0', **_OPEN),
    _spec('temporal_base_weight', 0.1, 'temporal: weight of the base clustering co-membership in a pair '
          'observation, in [0, 1]', **_UNIT),
    _spec('temporal_max_distance', 1.0, 'temporal: proximity test, largest foot distance, box heights, > 0',
          **_OPEN),
    _spec('temporal_companion_distance', 1.35, 'temporal: pairs walking in step count as close up to this foot '
          'distance, box heights, > 0 (<= temporal_max_distance: off)', **_OPEN),
    _spec('temporal_min_height_ratio', 0.7, 'temporal: proximity test, smallest box-height ratio (similar depth), '
          'in (0, 1]', **_OPEN_UNIT),
    _spec('temporal_max_speed_diff', 0.5, 'temporal: proximity test, largest velocity difference, box heights per '
          'second, > 0', **_OPEN),
    _spec('temporal_link_threshold', 0.5, 'temporal: smallest mean pair evidence that joins two parts into a group, '
          'in (0, 1]', **_OPEN_UNIT),
    _spec('temporal_split_distance', 3.0, 'temporal: pairs farther apart than this (box heights) cannot link, > 0',
          **_OPEN),
)

#: Every grouping parameter, in GroupingParams' field order.
GROUPING_PARAMETERS = ParamTable(_FILTER + _IMAGE_PLANE + _TEMPORAL, (
    at_most('kmeans_k_min', 'kmeans_k_max'),
    at_most('zone_kmeans_k_min', 'zone_kmeans_k_max'),
    Check('fixed dividers given', ('min_zone_dividers', 'fixed_zone_dividers'), _dividers_given),
))
