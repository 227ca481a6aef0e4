"""Honest live output: what the tracker's frames say about themselves (ROS-free; the tracker node's last step).

:class:`LiveOutput` takes the group tracker's output frames in order and adds what a live consumer must know:

* ``state``: no keyframe groups yet (an empty frame means "nothing known", not "nobody there"), keyframe groups
  late (the caller's watchdog says they stopped coming), or ok; and ``keyframe_age`` (seconds from the stamp of
  the keyframe whose groups these are);
* the keyframe flag on the frame where a keyframe's groups are applied: when the groups came after their
  keyframe was published, the tracker re-tracks the frames after it silently, so the next frame published is
  the first to carry them: it is flagged ``keyframe`` and its groups ``DETECTED``;
* coasting: a group whose visual tracker fails between keyframes is not dropped on that frame; it goes on, with
  its box moved by its last image velocity, as ``COASTED`` (``coasted_frames`` counting up) for at most
  ``max_coast_frames`` frames or until a keyframe says which groups there are.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from zone_group_ros.tracking.config import GroupSource, TrackedFrame, TrackedGroup
from zone_group_ros.types import Box, Group

STATE_OK, STATE_NO_KEYFRAME_YET, STATE_KEYFRAME_LATE = 0, 1, 2  # zone_group_msgs/GroupArray STATE_*


@dataclass(frozen=True, slots=True)
class LiveFrame:
    """A tracker output frame as published: the frame (keyframe flag and groups as published), its state, the
    keyframe age (seconds), per group id the consecutive frames it has been coasted, and whether its boxes were
    re-anchored on this frame (a keyframe's groups applied: ground velocities must not see that jump)."""

    frame: TrackedFrame
    state: int
    keyframe_age: float
    coasted_frames: dict[int, int] = field(default_factory=dict)
    reanchored: bool = False


@dataclass
class _Coast:
    group: TrackedGroup
    stamp: float  # of the last measured box
    frames: int = 0


class LiveOutput:
    """See the module docstring. ``max_coast_frames`` 0 turns coasting off."""

    def __init__(self, max_coast_frames: int = 15) -> None:
        if max_coast_frames < 0:
            raise ValueError(f'max_coast_frames must be >= 0, got {max_coast_frames}')
        self.max_coast_frames = max_coast_frames
        self._keyframe_stamp: float | None = None
        self._late_applied: float | None = None  # stamp of groups applied after their frame went out
        self._last: dict[int, _Coast] = {}
        self.coasted_groups = 0  # group-frames coasted after a tracker loss
        self.late_keyframes_flagged = 0

    @property
    def has_keyframe(self) -> bool:
        """Whether any keyframe's groups have been applied."""
        return self._keyframe_stamp is not None

    def applied(self, stamp: float, frames: list[TrackedFrame]) -> None:
        """The tracker applied the groups of the keyframe ``stamp``; ``frames`` is what it returned for them. When
        the keyframe is not among them (it was published before), the next frame after it carries the flag."""
        if not any(f.keyframe and abs(f.stamp - stamp) < 1e-6 for f in frames):
            self._late_applied = stamp

    def reset(self) -> None:
        """Forget everything (a jump back in time)."""
        self._keyframe_stamp, self._late_applied = None, None
        self._last.clear()

    def process(self, frame: TrackedFrame, late: bool = False) -> LiveFrame:
        """The published form of ``frame``; ``late``: the caller's watchdog says keyframe groups stopped coming."""
        reanchored = frame.keyframe
        if frame.keyframe:
            self._keyframe_stamp = frame.stamp
            if self._late_applied is not None and self._late_applied <= frame.stamp:
                self._late_applied = None
        elif self._late_applied is not None and frame.stamp > self._late_applied and frame.groups:
            self._keyframe_stamp, self._late_applied = self._late_applied, None
            self.late_keyframes_flagged += 1
            reanchored = True
            frame = dataclasses.replace(frame, keyframe=True, groups=tuple(
                dataclasses.replace(g, source=GroupSource.DETECTED) for g in frame.groups))
        frame, coasted = self._coast(frame)
        if self._keyframe_stamp is None:
            return LiveFrame(frame, STATE_NO_KEYFRAME_YET, 0.0, coasted, reanchored)
        age = max(0.0, frame.stamp - self._keyframe_stamp)
        return LiveFrame(frame, STATE_KEYFRAME_LATE if late else STATE_OK, age, coasted, reanchored)

    def _coast(self, frame: TrackedFrame) -> tuple[TrackedFrame, dict[int, int]]:
        """Add the groups lost since the previous frame (coasted), count the coasted frames of every group."""
        present = {g.group.id for g in frame.groups}
        extra: list[TrackedGroup] = []
        coasted: dict[int, int] = {}
        lost = list(frame.lost_ids)
        if not frame.keyframe and self.max_coast_frames > 0:
            for gid, c in list(self._last.items()):
                if gid in present or c.frames >= self.max_coast_frames:
                    continue
                g = _predicted(c, frame)
                if g is None:
                    continue
                c.frames += 1
                extra.append(g)
                coasted[gid] = c.frames
                self.coasted_groups += 1
                if gid in lost:
                    lost.remove(gid)  # not left out: coasted
        measured = {}
        for g in frame.groups:
            prev = self._last.get(g.group.id)
            if g.source is GroupSource.COASTED:  # the overload policy's coasting: the box was not measured
                frames = (prev.frames if prev is not None else 0) + 1
                coasted[g.group.id] = frames
                measured[g.group.id] = _Coast(g, prev.stamp if prev is not None else frame.stamp, frames)
            else:
                measured[g.group.id] = _Coast(g, frame.stamp)
        self._last = measured | {g.group.id: self._last[g.group.id] for g in extra}
        if not extra and lost == list(frame.lost_ids):
            return frame, coasted
        groups = tuple(sorted((*frame.groups, *extra), key=lambda g: g.group.id))
        return dataclasses.replace(frame, groups=groups, lost_ids=tuple(lost)), coasted


def _predicted(c: _Coast, frame: TrackedFrame) -> TrackedGroup | None:
    """The coasted group on ``frame``: its last box moved by its velocity; None once it left the image."""
    dt = frame.stamp - c.stamp
    vx, vy = c.group.velocity
    b = c.group.group.box
    if not (math.isfinite(dt) and dt >= 0 and math.isfinite(vx) and math.isfinite(vy)):
        return None
    box = Box(b.x + vx * dt, b.y + vy * dt, b.w, b.h)
    if frame.image_width > 0 and (box.x2 <= 0 or box.x >= frame.image_width or box.y2 <= 0
                                  or box.y >= frame.image_height):
        return None
    g = c.group
    return TrackedGroup(group=Group(g.group.id, box, g.group.member_ids, g.group.zone), source=GroupSource.COASTED,
                        age_frames=g.age_frames + c.frames + 1, age_sec=g.age_sec + dt, velocity=g.velocity)
