"""Ground velocities of tracked groups that can be trusted (ROS-free; the tracker node's GroundPoint velocities).

A group's ground point moves for two reasons: the group walks, and the tracker re-anchors its box on a keyframe
(the tracked box drifted; the detected one replaces it) or the foot line jitters by a pixel, which far from the
camera is a metre. Differencing successive positions (``geometry.ground.GroundVelocity``) turns both into
velocity: up to 100 m/s were seen on the demo. :class:`PlausibleVelocity` instead

* fits a straight line (least squares) through the positions of the last ``window`` seconds
  of stamps (at least the last ``min_points`` of a slow stream), so a pixel of jitter is averaged over the
  window, not divided by one frame's 33 ms;
* removes a re-anchoring jump: on a frame whose boxes were re-anchored (a keyframe applied, a coasted group
  measured again) the positions kept are shifted by the jump, so that the fit goes on across keyframes with the
  same slope (the velocity is smoothed across keyframes, and no jump turns into speed);
* marks a velocity valid only when the fit spans at least ``min_span`` seconds and ``min_points`` positions
  and its speed is at most ``max_speed`` (m/s; a walking group is under 2, a running one under 4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_KEPT = 256  # positions kept per id at most


@dataclass(frozen=True, slots=True)
class VelocityConfig:
    """Settings of :class:`PlausibleVelocity` (seconds, metres per second)."""

    max_speed: float = 4.0
    window: float = 1.0
    min_span: float = 0.3
    min_points: int = 3
    forget_after: float = 5.0

    def __post_init__(self) -> None:
        for name in ('max_speed', 'window', 'min_span', 'forget_after'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'velocity {name} must be finite and > 0, got {value!r}')
        if self.min_points < 2:
            raise ValueError(f'velocity min_points must be >= 2, got {self.min_points}')


class _Track:
    """One id's kept stamps and positions, oldest first, at most :data:`_KEPT`: a window into arrays twice as
    long, moved back to their start when it reaches their end (so a crowd's hundred tracks a frame neither
    convert deques of arrays nor shift arrays on every append)."""

    def __init__(self) -> None:
        self._t = np.empty(2 * _KEPT)
        self._p = np.empty((2 * _KEPT, 3))
        self._start = self._end = 0
        self.velocity: NDArray[np.float64] | None = None  # the last fit's

    def __len__(self) -> int:
        return self._end - self._start

    @property
    def stamps(self) -> NDArray[np.float64]:
        return self._t[self._start:self._end]

    @property
    def points(self) -> NDArray[np.float64]:
        return self._p[self._start:self._end]

    def append(self, stamp: float, point: NDArray[np.float64]) -> None:
        if self._end == self._t.size:  # move the window back to the start of the arrays
            n = len(self)
            self._t[:n], self._p[:n] = self._t[self._start:self._end], self._p[self._start:self._end]
            self._start, self._end = 0, n
        self._t[self._end], self._p[self._end] = stamp, point
        self._end += 1
        if len(self) > _KEPT:
            self._start += 1

    def shift(self, offset: NDArray[np.float64]) -> None:
        """Move every kept position by ``offset`` (a re-anchoring jump taken out)."""
        self._p[self._start:self._end] += offset

    def fit(self, cfg: VelocityConfig) -> NDArray[np.float64] | None:
        t = self.stamps
        keep = t >= t[-1] - cfg.window
        if keep.sum() < cfg.min_points:  # a slow stream: the last min_points positions, if recent enough
            keep = (np.arange(len(t)) >= len(t) - cfg.min_points) & (t >= t[-1] - cfg.forget_after)
        t = t[keep]
        if len(t) < cfg.min_points or t[-1] - t[0] < cfg.min_span:
            return None
        p = self.points[keep]
        # the least-squares slope in closed form (centred), as numpy.polyfit(t, p, 1)[0] gives to rounding:
        # polyfit's lstsq costs tens of microseconds a call, hundreds of groups a frame in a crowd
        tc = t - t.mean()
        return np.asarray(tc @ (p - p.mean(axis=0)) / (tc @ tc), dtype=np.float64)  # (3,) metres per second


class PlausibleVelocity:
    """Per-id ground velocity from the positions of the last ``window`` seconds (see the module docstring)."""

    def __init__(self, config: VelocityConfig | None = None) -> None:
        self.config = config if config is not None else VelocityConfig()
        self._tracks: dict[int, _Track] = {}
        self.refused_fast = 0  # velocities over max_speed not marked valid
        self.jumps_removed = 0  # re-anchoring jumps taken out of the fit

    def update(self, ids: Sequence[int], stamp: float, positions: ArrayLike, valid: ArrayLike,
               reanchored: Sequence[bool] | None = None,
               predicted: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Velocities (N, 3) and their validity (N,) of the ids at ``stamp``.

        ``positions`` (N, 3) and ``valid`` (N,) are this frame's ground points; ``reanchored[i]`` says that row
        i's box was re-anchored on this frame (a keyframe): the jump from where the track was (``predicted[i]``,
        else its last position moved on by its velocity) to the new position is taken out of the kept positions.
        """
        cfg = self.config
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        ok = np.asarray(valid, dtype=bool).reshape(-1)
        jumps = list(reanchored) if reanchored is not None else [False] * len(ids)
        pred = np.asarray(predicted, dtype=np.float64).reshape(-1, 3) if predicted is not None else None
        out = np.zeros((len(ids), 3))
        out_ok = np.zeros(len(ids), dtype=bool)
        for row, gid in enumerate(int(i) for i in ids):
            if not ok[row] or not np.all(np.isfinite(pos[row])):
                continue
            track = self._tracks.setdefault(gid, _Track())
            if len(track) and stamp <= track.stamps[-1]:
                if stamp < track.stamps[-1]:  # back in time: start again
                    track = self._tracks[gid] = _Track()
                else:
                    continue
            if len(track) and jumps[row]:
                self._remove_jump(track, stamp, pos[row], pred[row] if pred is not None else None)
            track.append(float(stamp), pos[row])
            vel = track.fit(cfg)
            if vel is None:
                continue
            track.velocity = vel
            if not float(np.linalg.norm(vel)) <= cfg.max_speed:  # NaN (positions near float64's end) too
                self.refused_fast += 1
                continue
            out[row], out_ok[row] = vel, True
        for gid in [g for g, tr in self._tracks.items() if len(tr) and stamp - tr.stamps[-1] > cfg.forget_after]:
            del self._tracks[gid]
        return out, out_ok

    def _remove_jump(self, track: _Track, stamp: float, new: NDArray[np.float64],
                     predicted: NDArray[np.float64] | None) -> None:
        """Shift the kept positions so that the track continues at ``new`` with its velocity."""
        if predicted is None or not np.all(np.isfinite(predicted)):
            v = track.velocity if track.velocity is not None else np.zeros(3)
            predicted = track.points[-1] + v * (stamp - track.stamps[-1])
        track.shift(new - predicted)
        self.jumps_removed += 1

    def last(self, gid: int) -> NDArray[np.float64] | None:
        """The last fitted velocity of ``gid`` when it is plausible (for a coasted group, whose position is not
        measured and so not fitted), else None."""
        track = self._tracks.get(int(gid))
        v = track.velocity if track is not None else None
        return v if v is not None and float(np.linalg.norm(v)) <= self.config.max_speed else None

    def forget(self, gid: int) -> None:
        """Drop what is known of ``gid``."""
        self._tracks.pop(int(gid), None)
