"""One time step of several cameras' groups, on the vehicle's ground, fused into one set of groups with stable
ids (ROS-free; the node that feeds it is ``zone_group_ros.ros.fusion_node``).

Merging: the cameras are taken in a fixed order; each camera's groups are assigned to the fused groups built so
far that no group of this camera is in yet (one camera never sees the same group twice), with scipy's
``linear_sum_assignment`` on the cost ``ground distance + size_weight * relative member-count difference``,
a pair further apart than ``merge_distance + merge_sigmas * sqrt(sigma_a^2 + sigma_b^2)`` never merging (the
ground points of far groups are less certain: their one-sigma errors grow about with range squared); what is left opens a new fused group. The member
ids of different pipelines are different id spaces (each pipeline numbers its own tracks), so membership
enters as the number of members, not their ids. The fused position is the mean of its sources' positions
weighted by ``weight / sigma^2`` (the node lowers the weight of a group whose box touches the image border: its
foot line is cut off).

Stable ids: a fused group keeps the id of the previous step's fused group it shares the most sources
``(camera, group id)`` with (the pipelines keep their group ids); the rest are matched to the previous groups
left over by ground distance (``linear_sum_assignment``, at most ``id_distance``); a fused group not seen for more
than ``max_missed_steps`` steps is forgotten.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from zone_group_ros.errors import ConfigError

#: Cost of a pair that must not be assigned (linear_sum_assignment needs finite costs).
_FORBIDDEN = 1e9


@dataclass(frozen=True)
class CameraGroup:
    """One camera's group on one step, its ground point already in the vehicle frame.

    ``index`` is the group's position in its camera's message (for the node to copy fields back), ``velocity``
    its ground velocity in the vehicle frame (None: unknown), ``sigma`` the one-sigma uncertainty of the position
    (metres, > 0), ``weight`` in (0, 1] how far the position is to be trusted beyond sigma.
    """

    camera: str
    group_id: int
    position: NDArray[np.float64]
    members: int = 1
    extent_radius: float = 0.0
    sigma: float = 0.5
    weight: float = 1.0
    velocity: NDArray[np.float64] | None = None
    index: int = 0

    @property
    def key(self) -> tuple[str, int]:
        """(camera, group id): the same group of the same camera over steps."""
        return (self.camera, self.group_id)


@dataclass
class FusedGroup:
    """A group on the vehicle's ground made of one camera's group or several cameras' views of it."""

    id: int
    position: NDArray[np.float64]
    sources: list[CameraGroup]
    age_steps: int = 0
    first_stamp: float = 0.0

    @property
    def cameras(self) -> list[str]:
        """The source cameras, in the fusion's camera order."""
        return [s.camera for s in self.sources]

    @property
    def velocity(self) -> NDArray[np.float64] | None:
        """Mean of the sources' known velocities (None when none is known)."""
        known = [s.velocity for s in self.sources if s.velocity is not None]
        return np.mean(np.stack(known), axis=0) if known else None

    @property
    def extent_radius(self) -> float:
        """The largest source extent plus how far the sources lie from the fused position."""
        return max(s.extent_radius + float(np.linalg.norm(s.position[:2] - self.position[:2])) for s in self.sources)

    @property
    def sigma(self) -> float:
        """One-sigma uncertainty of the fused position (inverse-variance combination), metres."""
        return float(1.0 / math.sqrt(sum(1.0 / s.sigma ** 2 for s in self.sources)))


@dataclass(frozen=True)
class FusionParams:
    """How groups are merged and their ids kept (metres, steps)."""

    merge_distance: float = 1.5
    size_weight: float = 0.5
    id_distance: float = 2.0
    max_missed_steps: int = 5
    merge_sigmas: float = 1.0

    def __post_init__(self) -> None:
        """Raise ConfigError naming the bad value."""
        for name in ('merge_distance', 'id_distance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f'{name} must be a finite number of metres > 0, got {value}')
        for name in ('size_weight', 'merge_sigmas'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f'{name} must be finite and >= 0, got {value}')
        if self.max_missed_steps < 0:
            raise ConfigError(f'max_missed_steps must be >= 0, got {self.max_missed_steps}')


def _weighted_position(sources: Sequence[CameraGroup]) -> NDArray[np.float64]:
    w = np.array([s.weight / s.sigma ** 2 for s in sources], dtype=np.float64)
    pts = np.stack([s.position for s in sources])
    return np.asarray((w[:, None] * pts).sum(axis=0) / w.sum(), dtype=np.float64)


def merge(groups: Sequence[CameraGroup], cameras: Sequence[str], params: FusionParams) -> list[list[CameraGroup]]:
    """The groups of one step merged across cameras: lists of sources, one per fused group, first camera first.

    Cameras not in ``cameras`` come after those that are, in name order.
    """
    order = {c: i for i, c in enumerate(cameras)}
    by_camera: dict[str, list[CameraGroup]] = {}
    for g in groups:
        by_camera.setdefault(g.camera, []).append(g)
    clusters: list[list[CameraGroup]] = []
    for camera in sorted(by_camera, key=lambda c: (order.get(c, len(order)), c)):
        mine = by_camera[camera]
        open_ = [i for i, c in enumerate(clusters) if all(s.camera != camera for s in c)]
        taken: set[int] = set()
        if open_:
            cost = np.full((len(mine), len(open_)), _FORBIDDEN)
            for j, ci in enumerate(open_):
                centre = _weighted_position(clusters[ci])
                size = np.mean([s.members for s in clusters[ci]])
                sigma = min(s.sigma for s in clusters[ci])
                for i, g in enumerate(mine):
                    d = float(np.linalg.norm(g.position[:2] - centre[:2]))
                    if d <= params.merge_distance + params.merge_sigmas * math.hypot(sigma, g.sigma):
                        cost[i, j] = d + params.size_weight * abs(g.members - size) / max(g.members, size, 1.0)
            for r, c in zip(*linear_sum_assignment(cost), strict=True):
                if cost[r, c] < _FORBIDDEN:
                    clusters[open_[int(c)]].append(mine[int(r)])
                    taken.add(int(r))
        clusters.extend([g] for i, g in enumerate(mine) if i not in taken)
    return clusters


@dataclass
class _Track:
    id: int
    position: NDArray[np.float64]
    keys: set[tuple[str, int]]
    first_stamp: float
    age_steps: int = 0
    missed: int = 0


@dataclass
class GroupFuser:
    """Fuses step after step, keeping fused ids; ``cameras`` fixes the merge order."""

    cameras: Sequence[str] = ()
    params: FusionParams = field(default_factory=FusionParams)
    _tracks: list[_Track] = field(default_factory=list)
    _next_id: int = 0

    def fuse(self, groups: Sequence[CameraGroup], stamp: float) -> list[FusedGroup]:
        """The fused groups of one step (stamp in seconds), ordered by id."""
        clusters = merge(groups, self.cameras, self.params)
        positions = [_weighted_position(c) for c in clusters]
        owner = self._by_sources(clusters)
        self._by_distance(positions, owner)
        fused: list[FusedGroup] = []
        seen: set[int] = set()
        for k, sources in enumerate(clusters):
            keys = {s.key for s in sources}
            t = owner.get(k)
            if t is None:
                track = _Track(self._next_id, positions[k], keys, stamp)
                self._next_id += 1
                self._tracks.append(track)
            else:
                track = self._tracks[t]
                track.position, track.keys, track.missed = positions[k], keys, 0
                track.age_steps += 1
            seen.add(track.id)
            fused.append(FusedGroup(track.id, positions[k], list(sources), track.age_steps, track.first_stamp))
        for track in self._tracks:
            if track.id not in seen:
                track.missed += 1
        self._tracks = [t for t in self._tracks if t.missed <= self.params.max_missed_steps]
        return sorted(fused, key=lambda f: f.id)

    def _by_sources(self, clusters: list[list[CameraGroup]]) -> dict[int, int]:
        """cluster index -> track index, for clusters sharing sources with a track (most shared first)."""
        pairs = []
        for k, sources in enumerate(clusters):
            keys = {s.key for s in sources}
            for t, track in enumerate(self._tracks):
                shared = len(keys & track.keys)
                if shared:
                    pairs.append((-shared, k, t))
        owner: dict[int, int] = {}
        used: set[int] = set()
        for _, k, t in sorted(pairs):
            if k not in owner and t not in used:
                owner[k] = t
                used.add(t)
        return owner

    def _by_distance(self, positions: list[NDArray[np.float64]], owner: dict[int, int]) -> None:
        """Clusters without a track get the nearest free track within id_distance (in place)."""
        free_c = [k for k in range(len(positions)) if k not in owner]
        used = set(owner.values())
        free_t = [t for t in range(len(self._tracks)) if t not in used]
        if not free_c or not free_t:
            return
        cost = np.full((len(free_c), len(free_t)), _FORBIDDEN)
        for i, k in enumerate(free_c):
            for j, t in enumerate(free_t):
                d = float(np.linalg.norm(positions[k][:2] - self._tracks[t].position[:2]))
                if d <= self.params.id_distance:
                    cost[i, j] = d
        for r, c in zip(*linear_sum_assignment(cost), strict=True):
            if cost[r, c] < _FORBIDDEN:
                owner[free_c[int(r)]] = free_t[int(c)]
