"""Settings, outputs and counters of the group tracker (``GroupTracker`` in ``group_tracker``)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from zone_group_ros.settings.spec import ParamSpec, ParamTable, validate
from zone_group_ros.tracking.visual import TRACKER_BACKENDS
from zone_group_ros.types import Group


class GroupSource(IntEnum):
    """Where a group's box in a frame comes from (same values as zone_group_msgs/Group SOURCE_*)."""

    DETECTED = 0
    TRACKED = 1
    COASTED = 2  # the tracker skipped this frame under overload: the last known box


#: The tracker's parameters (the tracker node's names; the single source of TrackingConfig's defaults).
TRACKING_PARAMETERS = ParamTable((
    ParamSpec('tracker', 'flow', 'visual tracker: flow (default: median-flow LK on all groups of a frame in one '
              'pass, ~0.2-0.5 ms a group at 1080p), flow-box (the same per group, ~1.5 ms a group), csrt (the '
              'paper\'s, 50-100x slower), kcf; new trackers use it', choices=TRACKER_BACKENDS),
    ParamSpec('scale', 0.5, 'track on the image resized by this factor, in (0, 1]; new trackers use it; JPEG images '
              'are decoded at 1/2, 1/4 or 1/8 when the scale allows (see decode_reduced); 1.0 is the paper\'s '
              'full-resolution tracking', minimum=0.0, exclusive_minimum=True, maximum=1.0),
    ParamSpec('threads', 1, 'threads updating the trackers of one frame in parallel (OpenCV releases the GIL), '
              '>= 1; flow tracks all groups in one pass and does not use them; for csrt, kcf and flow-box 2 '
              'threads on 2 cores cost more CPU than 1 and are not faster (docs/tracker.md)', minimum=1),
    ParamSpec('max_misses', 3, 'retire a group id after this many keyframes in a row without a match, >= 1',
              minimum=1),
    ParamSpec('min_match_score', 0.3, 'least member_weight * Jaccard + (1 - member_weight) * IoU that keeps a '
              'group id, in [0, 1]', minimum=0.0, maximum=1.0),
    ParamSpec('member_weight', 0.5, 'weight of member-id overlap vs box IoU in the id matching, in [0, 1]',
              minimum=0.0, maximum=1.0),
    ParamSpec('velocity_smoothing', 0.5, 'exponential smoothing factor of the image-plane velocity, in (0, 1] '
              '(1: no smoothing)', minimum=0.0, exclusive_minimum=True, maximum=1.0),
    ParamSpec('buffer_size', 90, 'frames buffered (at the tracking scale) for late keyframe groups to start on and '
              'catch up through: make it cover the detector + grouping latency in frames (90: 3 s at 30 fps); '
              'also the most frames held back waiting for keyframe groups, >= 1', minimum=1),
    ParamSpec('catchup_frames', 4, 'when a keyframe\'s groups come after frames following it were published, '
              're-track on at most this many of them, evenly spaced up to the newest (0: all); bounds the cost '
              'of a late keyframe, >= 0', minimum=0),
    ParamSpec('track_individuals', False, 'one tracker per pedestrian instead of per group (the paper\'s Table 5 '
              'comparison); needs the pedestrians topic'),
    ParamSpec('max_groups_per_frame', 40, 'most groups whose trackers are updated on one frame (0: no cap); '
              'above it the groups updated longest ago go first and the others keep their last box, published as '
              'coasted (source COASTED) and counted in capped_groups: a crowd costs at most this many updates a '
              'frame (the flow tracker: ~0.2-0.5 ms a group at 1080p, so 40 fill about half a 30 fps frame), >= 0',
              minimum=0),
    ParamSpec('keyframe_interval', 10, 'the first image and every Nth after it are keyframes (frame counter % N '
              '== 0, as the detector node counts); 0: do not hold frames back, >= 0', minimum=0),
))
#: TrackingConfig field -> parameter name (the node calls the backend ``tracker``).
_FIELD_PARAMETER = {'backend': 'tracker'}
_DEFAULTS = TRACKING_PARAMETERS.defaults()


@dataclass(frozen=True, slots=True)
class TrackingConfig:
    """Settings of a ``GroupTracker``: the tracker node's parameters of the same names (``backend`` is its
    ``tracker``), with their defaults and checks (:data:`TRACKING_PARAMETERS`).

    Attributes
    ----------
    backend : str
        Visual tracker: ``flow`` (default), ``csrt`` (the paper's) or ``kcf``.
    scale : float
        Track on the frame resized by this factor (0 < scale <= 1); boxes are scaled back.
    threads : int
        Update the trackers of one frame in this many threads (OpenCV releases the GIL); 1 = serial.
    keyframe_interval : int
        A frame is a keyframe when its counter (from 0) % keyframe_interval == 0; 0 = never hold frames back.
    buffer_size : int
        Frames kept for catching up, and the most frames held back while waiting for keyframe groups.
    max_misses : int
        A tracked group that no keyframe matched this many keyframes in a row is retired (its id forgotten).
    min_match_score : float
        Least assignment score (member_weight * Jaccard + (1 - member_weight) * IoU) that keeps an id.
    member_weight : float
        Weight of the member-id Jaccard index against the box IoU, in [0, 1].
    velocity_smoothing : float
        Exponential smoothing factor of the velocity, in (0, 1]: 1 = no smoothing.
    track_individuals : bool
        One tracker per pedestrian instead of per group; the group box is the union of its members' boxes.
    catchup_frames : int
        When a keyframe's groups arrive after frames following it were already published (late results),
        the restarted trackers are updated on at most this many of those frames, evenly spaced and ending on
        the newest (the others are skipped: their outputs are out, re-tracking them only costs time); 0 = all.
    max_groups_per_frame : int
        Most groups updated on one frame (0 = no cap); the others, those updated most recently, keep their
        last box and are output as COASTED (``TrackingStats.capped_groups``).
    """

    backend: str = _DEFAULTS['tracker']
    scale: float = _DEFAULTS['scale']
    threads: int = _DEFAULTS['threads']
    keyframe_interval: int = _DEFAULTS['keyframe_interval']
    buffer_size: int = _DEFAULTS['buffer_size']
    max_misses: int = _DEFAULTS['max_misses']
    min_match_score: float = _DEFAULTS['min_match_score']
    member_weight: float = _DEFAULTS['member_weight']
    velocity_smoothing: float = _DEFAULTS['velocity_smoothing']
    track_individuals: bool = _DEFAULTS['track_individuals']
    catchup_frames: int = _DEFAULTS['catchup_frames']
    max_groups_per_frame: int = _DEFAULTS['max_groups_per_frame']

    def to_params(self) -> dict[str, Any]:
        """Parameter name -> value (the tracker node's names)."""
        return {_FIELD_PARAMETER.get(f, f): getattr(self, f) for f in self.__dataclass_fields__}

    @classmethod
    def from_params(cls, values: Mapping[str, Any]) -> TrackingConfig:
        """A validated config from parameter values (names as in :data:`TRACKING_PARAMETERS`; others ignored).

        Raises
        ------
        ConfigError
            Naming the first invalid value.
        """
        checked = validate(TRACKING_PARAMETERS, {n: values[n] for n in TRACKING_PARAMETERS if n in values})
        config = cls(**{f: checked[_FIELD_PARAMETER.get(f, f)] for f in cls.__dataclass_fields__
                        if _FIELD_PARAMETER.get(f, f) in checked})
        return config

    def validate(self) -> None:
        """Raise ``ConfigError`` naming the first invalid setting (by its parameter name)."""
        validate(TRACKING_PARAMETERS, self.to_params())


@dataclass(frozen=True, slots=True)
class TrackedGroup:
    """A group in one output frame, with its stable id (``group.id``), source, age and velocity (px/s)."""

    group: Group
    source: GroupSource
    age_frames: int
    age_sec: float
    velocity: tuple[float, float]


@dataclass(frozen=True, slots=True)
class TrackedFrame:
    """The output for one input frame.

    ``keyframe`` is True when the groups were freshly detected on this frame; ``lost_ids`` are the groups
    whose tracker failed on this frame (left out of ``groups`` until the next keyframe); ``tag`` is whatever
    the caller passed with the frame (the tracker node passes the image header).
    """

    stamp: float
    index: int
    keyframe: bool
    method: str
    groups: tuple[TrackedGroup, ...]
    lost_ids: tuple[int, ...]
    image_width: int
    image_height: int
    tag: Any = None


@dataclass
class TrackingStats:
    """Counters of a ``GroupTracker``."""

    frames_in: int = 0
    frames_out: int = 0
    keyframes_applied: int = 0
    keyframes_given_up: int = 0
    stale_results: int = 0
    tracker_failures: int = 0
    kept_live: int = 0  # late keyframe groups whose re-tracking failed, kept on their live box
    tracker_updates: int = 0
    coasted_frames: int = 0
    groups_skipped: int = 0
    time_resets: int = 0
    capped_groups: int = 0  # group-frames not updated because of max_groups_per_frame (coasted)
