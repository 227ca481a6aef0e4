"""Today's dense grouping code (before the crowd work of issue 21), kept as a reference for the benchmark's
side-by-side figures and for the property tests that check the scalable code gives the same results.

Nothing in the package uses it. ``legacy_clustering()`` swaps the dense Z-DBSCAN / DBSCAN (an n x n distance
matrix and min-label propagation) into :mod:`zone_group_ros.grouping.clustering` for the duration of a ``with``
block, so that ``group_frame`` runs today's code; :class:`DenseTemporalGrouper` is today's temporal grouping
(n x n evidence matrices that only grow, dense association and dense group-id matching).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.cluster.hierarchy import linkage
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist, squareform

from zone_group_ros.grouping import clustering
from zone_group_ros.grouping.association import Associator
from zone_group_ros.grouping.groups import GroupingParams, build_groups, group_frame
from zone_group_ros.grouping.temporal import TemporalResult, _cut_tree
from zone_group_ros.types import Frame

_INFEASIBLE = 1e9


def dense_graph_components(adjacency: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Connected components of a dense adjacency matrix by min-label propagation (today's code)."""
    n = adjacency.shape[0]
    labels = np.arange(n)
    for _ in range(n):
        new = np.where(adjacency, labels[None, :], n).min(axis=1)
        new = new[new]
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def dense_dbscan_min_pts_1(points: ArrayLike, eps: float) -> NDArray[np.int64]:
    """Today's DBSCAN (MinPts 1): full distance matrix, then components."""
    pts = clustering._points(points)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    adjacency = cdist(pts, pts) <= eps * (1.0 + 1e-9)
    return clustering.relabel_first_appearance(dense_graph_components(adjacency))


def dense_zone_dbscan(points: ArrayLike, widths: ArrayLike, zones: ArrayLike, eps_ratio: float) -> NDArray[np.int64]:
    """Today's Z-DBSCAN: one n x n distance matrix for all zones."""
    pts = clustering._points(points)
    w = np.asarray(widths, dtype=np.float64).reshape(-1)
    z = np.asarray(zones, dtype=np.int64).reshape(-1)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    zone_ids, zone_of = np.unique(z, return_inverse=True)
    zone_of = zone_of.reshape(-1)
    zone_eps = np.array([w[zone_of == i].mean() for i in range(zone_ids.size)]) * eps_ratio
    same_zone = zone_of[:, None] == zone_of[None, :]
    adjacency = same_zone & (cdist(pts, pts) <= zone_eps[zone_of][:, None])
    return clustering.relabel_first_appearance(dense_graph_components(adjacency))


@contextlib.contextmanager
def legacy_clustering() -> Iterator[None]:
    """Run today's dense DBSCAN / Z-DBSCAN inside the block (``group_frame`` looks them up in ``clustering``)."""
    saved = clustering.dbscan_min_pts_1, clustering.zone_dbscan
    clustering.dbscan_min_pts_1, clustering.zone_dbscan = dense_dbscan_min_pts_1, dense_zone_dbscan
    try:
        yield
    finally:
        clustering.dbscan_min_pts_1, clustering.zone_dbscan = saved


class DenseAssociator(Associator):
    """Today's association: the full detections x tracks cost matrix and one ``linear_sum_assignment``."""

    def _assign(self, feet: NDArray[np.float64], heights: NDArray[np.float64],
                time_s: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        none = np.zeros(0, dtype=np.intp)
        if self._ids.size == 0 or len(feet) == 0:
            return none, none
        gaps = time_s - self._seen
        predicted = self.predicted_feet(time_s)
        track_h = self._height
        mean_h = (heights[:, None] + track_h[None, :]) / 2.0
        cost = np.linalg.norm(feet[:, None, :] - predicted[None, :, :], axis=2) / mean_h
        ratio = np.minimum(heights[:, None], track_h[None, :]) / np.maximum(heights[:, None], track_h[None, :])
        gate = self.params.gate + self.params.gate_speed * gaps[None, :]
        admissible = (cost <= gate) & (ratio >= self.params.min_height_ratio)
        if not admissible.any():
            return none, none
        rows, cols = linear_sum_assignment(np.where(admissible, cost, _INFEASIBLE))
        good = admissible[rows, cols]
        return rows[good].astype(np.intp), cols[good].astype(np.intp)


class DenseTemporalGrouper:
    """Today's temporal grouping: slot-indexed n x n evidence matrices (doubling, never shrinking)."""

    def __init__(self, params: GroupingParams | None = None, *, legacy_base: bool = True) -> None:
        self.params = params or GroupingParams()
        self.associator: Associator = DenseAssociator(self.params.association_params)
        self.legacy_base = legacy_base
        self._capacity = 0
        self._s = np.zeros((0, 0))
        self._w = np.zeros((0, 0))
        self._slot: dict[int, int] = {}
        self._free: list[int] = []
        self._groups: dict[int, tuple[float, int]] = {}
        self._track_group: dict[int, int] = {}
        self._next_group = 0
        self.last_time: float | None = None

    def _slots(self, track_ids: NDArray[np.int64]) -> NDArray[np.intp]:
        out = np.empty(len(track_ids), dtype=np.intp)
        for k, tid in enumerate(track_ids.tolist()):
            slot = self._slot.get(tid)
            if slot is None:
                if not self._free:
                    self._grow()
                slot = self._free.pop()
                self._slot[tid] = slot
            out[k] = slot
        return out

    def _grow(self) -> None:
        new = max(16, 2 * self._capacity)
        for name in ('_s', '_w'):
            grown = np.zeros((new, new))
            grown[:self._capacity, :self._capacity] = getattr(self, name)
            setattr(self, name, grown)
        self._free.extend(range(new - 1, self._capacity - 1, -1))
        self._capacity = new

    def _release(self, track_ids: tuple[int, ...]) -> None:
        for tid in track_ids:
            self._track_group.pop(tid, None)
            slot = self._slot.pop(tid, None)
            if slot is not None:
                self._s[slot, :] = self._s[:, slot] = 0.0
                self._w[slot, :] = self._w[:, slot] = 0.0
                self._free.append(slot)

    def update(self, frame: Frame, time_s: float, *, apply_filter: bool = True) -> TemporalResult:
        """Group one keyframe (today's algorithm, line for line)."""
        p = self.params
        if self.last_time is not None and time_s < self.last_time:
            raise ValueError(f'keyframe time went back from {self.last_time} to {time_s} s; reset first')
        with legacy_clustering() if self.legacy_base else contextlib.nullcontext():
            base = group_frame(frame, p, method=p.temporal_base_method, apply_filter=apply_filter, with_groups=False)
        kept = base.pedestrians
        assoc = self.associator.update(kept, time_s)
        self._release(assoc.dropped)
        dt = 0.0 if self.last_time is None else time_s - self.last_time
        self.last_time = time_s
        if dt > 0:
            decay = math.exp(-dt / p.temporal_tau)
            self._s *= decay
            self._w *= decay
        if not kept:
            self._forget_groups(time_s)
            return TemporalResult(base, assoc)
        slots = self._slots(assoc.track_ids)
        feet = np.array([q.box.foot for q in kept])
        heights = np.array([q.box.h for q in kept])
        mean_h = (heights[:, None] + heights[None, :]) / 2.0
        distance = np.linalg.norm(feet[:, None, :] - feet[None, :, :], axis=2) / mean_h
        ratio = np.minimum(heights[:, None], heights[None, :]) / np.maximum(heights[:, None], heights[None, :])
        speed = np.linalg.norm(assoc.velocities[:, None, :] - assoc.velocities[None, :, :], axis=2) / mean_h
        known = assoc.velocity_valid[:, None] & assoc.velocity_valid[None, :]
        moving_alike = ~known | (speed <= p.temporal_max_speed_diff)
        in_step = known & (speed <= 0.5 * p.temporal_max_speed_diff)
        close = ((distance <= p.temporal_max_distance) | (in_step & (distance <= p.temporal_companion_distance))) \
            & (ratio >= p.temporal_min_height_ratio)
        same = base.labels[:, None] == base.labels[None, :]
        observation = moving_alike * (p.temporal_base_weight * same + (1.0 - p.temporal_base_weight) * close)
        weight = min(dt, p.temporal_max_dt)
        if weight > 0:
            block = np.ix_(slots, slots)
            self._s[block] += weight * observation
            self._w[block] += weight
        labels = self._cluster(slots, distance, observation)
        ids = self._persistent_ids(labels, assoc.track_ids, time_s)
        return TemporalResult(replace(base, labels=ids, groups=build_groups(kept, ids, base.zones)), assoc)

    def evidence(self, track_a: int, track_b: int) -> float:
        """Current pair evidence of two live tracks (0 when either is unknown)."""
        a, b = self._slot.get(track_a), self._slot.get(track_b)
        if a is None or b is None or a == b:
            return 0.0
        return float(self._s[a, b] / (self._w[a, b] + self.params.temporal_prior))

    def _cluster(self, slots: NDArray[np.intp], distance: NDArray[np.float64],
                 observation: NDArray[np.float64]) -> NDArray[np.int64]:
        p = self.params
        n = len(slots)
        if n == 1:
            return np.zeros(1, dtype=np.int64)
        block = np.ix_(slots, slots)
        current = p.temporal_current_weight
        evidence = (self._s[block] + current * observation) / (self._w[block] + current + p.temporal_prior)
        gap = np.clip(1.0 - evidence, 0.0, 1.0)
        gap[distance > p.temporal_split_distance] = 1.0
        np.fill_diagonal(gap, 0.0)
        cut = 1.0 - p.temporal_link_threshold
        components = dense_graph_components(gap <= cut)
        labels = components.astype(np.int64)
        next_label = n
        for root in np.flatnonzero(np.bincount(components, minlength=n) >= 3):
            members = np.flatnonzero(components == root)
            sub = gap[np.ix_(members, members)]
            parts = _cut_tree(linkage(squareform(sub, checks=False), method='average'), cut)
            for k in np.unique(parts)[1:]:
                labels[members[parts == k]] = next_label
                next_label += 1
        return clustering.relabel_first_appearance(labels)

    def _persistent_ids(self, labels: NDArray[np.int64], track_ids: NDArray[np.int64],
                        time_s: float) -> NDArray[np.int64]:
        k_count = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=k_count)
        previous = np.array([self._track_group.get(t, -1) for t in track_ids.tolist()], dtype=np.int64)
        chosen: dict[int, int] = {}
        seen = previous >= 0
        if seen.any():
            gids, col = np.unique(previous[seen], return_inverse=True)
            shared = np.zeros((k_count, len(gids)))
            np.add.at(shared, (labels[seen], col), 1.0)
            known_sizes = np.array([self._groups[g][1] for g in gids.tolist()], dtype=np.float64)
            larger = np.maximum(sizes[:, None], known_sizes[None, :])
            admissible = 2.0 * shared >= larger
            if admissible.any():
                union = sizes[:, None] + known_sizes[None, :] - shared
                score = np.where(admissible, shared + shared / union, 0.0)
                rows, cols = linear_sum_assignment(score, maximize=True)
                chosen = {int(r): int(gids[c]) for r, c in zip(rows, cols, strict=True) if admissible[r, c]}
        ids = np.empty(k_count, dtype=np.int64)
        for k in range(k_count):
            gid = chosen.get(k)
            if gid is None:
                gid = self._next_group
                self._next_group += 1
            ids[k] = gid
            self._groups[gid] = (time_s, int(sizes[k]))
        out = ids[labels]
        self._track_group.update(zip(track_ids.tolist(), out.tolist(), strict=True))
        self._forget_groups(time_s)
        return out

    def _forget_groups(self, time_s: float) -> None:
        limit = self.params.assoc_max_age
        gone = {g for g, (seen, _) in self._groups.items() if time_s - seen > limit}
        for gid in gone:
            del self._groups[gid]
        if gone:
            self._track_group = {t: g for t, g in self._track_group.items() if g not in gone}
