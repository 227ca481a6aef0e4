"""Settings, outputs and counters of the group tracker (``GroupTracker`` in ``group_tracker``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from zone_group_ros.errors import ConfigError
from zone_group_ros.tracking.visual import TRACKER_BACKENDS
from zone_group_ros.types import Group

class GroupSource(IntEnum):
    """Where a group's box in a frame comes from (same values as zone_group_msgs/Group SOURCE_*)."""

    DETECTED = 0
    TRACKED = 1
    COASTED = 2  # the tracker skipped this frame under overload: the last known box


@dataclass(frozen=True, slots=True)
class TrackingConfig:
    """Settings of a ``GroupTracker`` (the tracker node's parameters of the same names).

    Attributes
    ----------
    backend : str
        Visual tracker, ``csrt`` (the paper's) or ``kcf``.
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
    """

    backend: str = 'csrt'
    scale: float = 1.0
    threads: int = 1
    keyframe_interval: int = 10
    buffer_size: int = 30
    max_misses: int = 3
    min_match_score: float = 0.3
    member_weight: float = 0.5
    velocity_smoothing: float = 0.5
    track_individuals: bool = False
    catchup_frames: int = 4

    def validate(self) -> None:
        """Raise ``ConfigError`` naming the first invalid setting."""
        if self.backend not in TRACKER_BACKENDS:
            raise ConfigError(f'backend must be one of {", ".join(TRACKER_BACKENDS)}, got {self.backend!r}')
        if not (math.isfinite(self.scale) and 0.0 < self.scale <= 1.0):
            raise ConfigError(f'scale must be in (0, 1], got {self.scale}')
        if self.threads < 1:
            raise ConfigError(f'threads must be at least 1, got {self.threads}')
        if self.keyframe_interval < 0:
            raise ConfigError(f'keyframe_interval must be 0 (no holding back) or more, got {self.keyframe_interval}')
        if self.buffer_size < 1:
            raise ConfigError(f'buffer_size must be at least 1, got {self.buffer_size}')
        if self.max_misses < 1:
            raise ConfigError(f'max_misses must be at least 1, got {self.max_misses}')
        if self.catchup_frames < 0:
            raise ConfigError(f'catchup_frames must be 0 (all) or more, got {self.catchup_frames}')
        if not 0.0 <= self.min_match_score <= 1.0:
            raise ConfigError(f'min_match_score must be in [0, 1], got {self.min_match_score}')
        if not 0.0 <= self.member_weight <= 1.0:
            raise ConfigError(f'member_weight must be in [0, 1], got {self.member_weight}')
        if not 0.0 < self.velocity_smoothing <= 1.0:
            raise ConfigError(f'velocity_smoothing must be in (0, 1], got {self.velocity_smoothing}')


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
    tracker_updates: int = 0
    coasted_frames: int = 0
    groups_skipped: int = 0
    time_resets: int = 0
