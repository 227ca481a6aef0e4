"""Online temporal grouping (method ``temporal``): pairwise evidence accumulated over keyframes, ROS-free.

Beyond the paper, which groups each keyframe on its own. Per keyframe, strictly causally:

1. Pedestrians are filtered and clustered by the per-keyframe base method (``temporal_base_method``,
   Z-DBSCAN by default) and associated to tracks (:mod:`zone_group_ros.grouping.association`), which gives
   each a track id and a foot-point velocity.
2. Every pair of tracks present gets an observation in [0, 1]:
   ``base_weight * [same base cluster] + (1 - base_weight) * [close]``, where *close* means, in mean box
   heights ``h`` (no calibration needed): foot points at most ``temporal_max_distance`` apart, box heights
   similar (ratio >= ``temporal_min_height_ratio``: similar depth) and velocities differing by at most
   ``temporal_max_speed_diff`` heights per second (a pedestrian whose velocity is not known yet passes this
   test). A pair whose known velocities agree within half that tolerance (walking in step) counts as close up
   to ``temporal_companion_distance`` heights. These are the criteria of the offline label proposer (:mod:`zone_group_ros.datasets.label_groups`),
   applied causally.
3. Evidence with forgetting: each pair keeps a decayed sum of observations ``S`` and of observed time ``W``
   (both multiplied by ``exp(-dt / temporal_tau)`` per keyframe; each observation weighs its keyframe's time
   step, at most ``temporal_max_dt`` seconds). The pair's evidence is
   ``(S + c * o) / (W + c + temporal_prior)`` with ``o`` the current observation and ``c`` =
   ``temporal_current_weight`` seconds: the recent fraction of time the pair was together, with the current
   keyframe weighing ``c`` extra seconds (so people who appear together are grouped at once) and shrunk
   towards 0 while little has been seen. A pair seen apart before that meets for one keyframe is not a group,
   nor is a pair whose velocities differ (crossing), whatever the base clustering says.
4. Groups: average-linkage clustering (``scipy.cluster.hierarchy``) of the distance ``1 - evidence``, cut at
   ``1 - temporal_link_threshold``: two parts join only when their pairs' mean evidence reaches the threshold,
   so a chain of neighbours in a crowd does not merge. Pairs now farther apart than
   ``temporal_split_distance`` heights get distance 1 (cannot link), so a group that splits is split at once
   when the parts are clearly apart, and by forgetting otherwise.
5. Group ids persist: each keyframe's groups (as sets of track ids) are matched to the groups of earlier
   keyframes (kept ``assoc_max_age`` seconds after last seen; a track counts for the group it was last in) by
   optimal assignment on shared members, a match needing at least half of the larger group; unmatched groups
   get new ids.

The result's labels are these persistent group ids (not 0..K-1 as for the single-frame methods).

Defaults (:class:`~zone_group_ros.grouping.groups.GroupingParams`): a grid search with ``python
tools/tune_temporal.py --grid NAME=V1,V2 ...`` over six scenes at once (ETH/UCY seq_eth, zara01, students03
with human labels; the synthetic scene with exact labels; MOT17-02 and KITTI-0013 with proposed labels), all in
``associate`` mode from ground-truth boxes, scored by the mean per-frame ARI; the combination kept is the one
with the best *worst* margin over the issue's targets on all six (ETH/UCY >= 0.75 and >= Z-DBSCAN + 0.15,
synthetic >= 0.90, MOT17/KITTI >= Z-DBSCAN), not the best on any one scene. The proximity test's distance,
height ratio and speed tolerance are the label proposer's calibrated values (1.0, 0.7, 0.5) and were kept.
Findings (ARI seq_eth / zara01 / students03 / synthetic / MOT17-02 / KITTI-0013; Z-DBSCAN: 0.493 / 0.138 /
0.407 / 0.848 / 0.747 / 0.827):

* no current-keyframe weight, prior 1 s, base weight 0.3: 0.655 / 0.700 / 0.752 / 0.886 / 0.774 / 0.640 (new
  pairs wait a second for evidence: KITTI's short co-visible pairs are lost);
* ``temporal_current_weight`` 0.5 s, prior 0.5 s, base weight 0: 0.750 / 0.849 / 0.812 / 0.968 / 0.803 / 0.860;
  base weight 0.3 there: 0.718 / 0.793 / 0.784 / 0.937 / 0.819 / 0.834 (Z-DBSCAN misleads on the overhead
  views, helps on MOT17);
* ``temporal_tau`` 5 / 10 / 20 / 30 s: little change up to 20 s (seq_eth 0.753 / 0.750 / 0.753 / 0.733);
* true pairs missed on seq_eth were a median 1.3 box heights apart (found pairs: 0.65), so pairs walking in step
  count as close up to ``temporal_companion_distance``: 1.5 gave 0.785 / 0.899 / 0.773 / 0.934 / 0.737 / 0.860;
* the defaults (companion 1.35, base weight 0.1, tau 10 s, link threshold 0.5):
  0.768 / 0.880 / 0.796 / 0.921 / 0.755 / 0.849, every target met, the worst by 0.008 (MOT17-02).

These are six scenes of three kinds; the margins are small, so other cameras may want other values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.cluster.hierarchy import linkage
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import squareform

from zone_group_ros.grouping.association import Association, AssociationParams, Associator
from zone_group_ros.grouping.clustering import graph_components, relabel_first_appearance
from zone_group_ros.grouping.groups import GroupingParams, GroupingResult, build_groups, group_frame
from zone_group_ros.types import Frame


@dataclass(frozen=True)
class TemporalResult:
    """One keyframe of temporal grouping: the grouping (persistent group ids) and each kept pedestrian's track."""

    grouping: GroupingResult
    association: Association


class TemporalGrouper:
    """State of the temporal grouping across keyframes; :meth:`update` once per keyframe, in time order."""

    def __init__(self, params: GroupingParams | None = None) -> None:
        self.params = params or GroupingParams()
        self.associator = Associator(self.params.association_params)
        self._capacity = 0
        self._s = np.zeros((0, 0))
        self._w = np.zeros((0, 0))
        self._slot: dict[int, int] = {}
        self._free: list[int] = []
        self._groups: dict[int, tuple[float, int]] = {}   # group id -> (last seen, size then)
        self._track_group: dict[int, int] = {}   # track id -> the group it was last in
        self._next_group = 0
        self.last_time: float | None = None

    def reset(self, params: GroupingParams | None = None) -> None:
        """Forget every track, all evidence and the groups (and take ``params`` when given); new group ids
        continue the old count, so ids from before the reset are never given to other groups (the tracker keeps
        the ids it is given)."""
        next_group = self._next_group
        self.__init__(params or self.params)  # type: ignore[misc]
        self._next_group = next_group

    # ------------------------------------------------------------------ evidence storage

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

    # ------------------------------------------------------------------ one keyframe

    def update(self, frame: Frame, time_s: float, *, apply_filter: bool = True) -> TemporalResult:
        """Group one keyframe taken at ``time_s`` seconds (not earlier than the previous one).

        Raises
        ------
        ValueError
            When ``time_s`` is not finite or goes back in time (call :meth:`reset` first).
        InvalidBoxError, MissingImageSizeError, ConfigError
            As :func:`~zone_group_ros.grouping.groups.group_frame` with the base method.
        """
        p = self.params
        if not math.isfinite(time_s):
            raise ValueError(f'keyframe time must be finite, got {time_s}')
        if self.last_time is not None and time_s < self.last_time:
            raise ValueError(f'keyframe time went back from {self.last_time} to {time_s} s; reset first')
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
        n = len(kept)
        if n == 0:
            self._forget_groups(time_s)
            return TemporalResult(base, assoc)   # no pedestrians: no groups
        slots = self._slots(assoc.track_ids)
        feet = np.array([q.box.foot for q in kept])
        heights = np.array([q.box.h for q in kept])
        mean_h = (heights[:, None] + heights[None, :]) / 2.0
        distance = np.linalg.norm(feet[:, None, :] - feet[None, :, :], axis=2) / mean_h
        ratio = np.minimum(heights[:, None], heights[None, :]) / np.maximum(heights[:, None], heights[None, :])
        speed = np.linalg.norm(assoc.velocities[:, None, :] - assoc.velocities[None, :, :], axis=2) / mean_h
        known = assoc.velocity_valid[:, None] & assoc.velocity_valid[None, :]
        moving_alike = ~known | (speed <= p.temporal_max_speed_diff)
        # companions: farther apart, but walking in step (velocities known and within half the speed tolerance)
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
        grouping = replace(base, labels=ids, groups=build_groups(kept, ids, base.zones))
        return TemporalResult(grouping, assoc)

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
        # Average linkage only joins parts with some pair within the cut, so its clusters lie inside the connected
        # components of {gap <= cut}: cluster each component of 3+ on its own (most are 1 or 2 people).
        components = graph_components(gap <= cut)
        labels = components.astype(np.int64)
        next_label = n
        for root in np.flatnonzero(np.bincount(components, minlength=n) >= 3):
            members = np.flatnonzero(components == root)
            sub = gap[np.ix_(members, members)]
            parts = _cut_tree(linkage(squareform(sub, checks=False), method='average'), cut)
            for k in np.unique(parts)[1:]:
                labels[members[parts == k]] = next_label
                next_label += 1
        return relabel_first_appearance(labels)

    def _persistent_ids(self, labels: NDArray[np.int64], track_ids: NDArray[np.int64],
                        time_s: float) -> NDArray[np.int64]:
        """Group ids for this keyframe's clusters: matched to known groups by the members they share.

        A track counts for the group it was last in; cluster k matches known group m when they share at least
        half of the larger one (``2 * shared >= max(size_k, size_m)``), one to one, most shared members first
        and, among equals, the higher Jaccard index (``linear_sum_assignment``).
        """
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
                chosen = {int(r): int(gids[c]) for r, c in zip(rows, cols) if admissible[r, c]}
        ids = np.empty(k_count, dtype=np.int64)
        for k in range(k_count):
            gid = chosen.get(k)
            if gid is None:
                gid = self._next_group
                self._next_group += 1
            ids[k] = gid
            self._groups[gid] = (time_s, int(sizes[k]))
        out = ids[labels]
        self._track_group.update(zip(track_ids.tolist(), out.tolist()))
        self._forget_groups(time_s)
        return out

    def _forget_groups(self, time_s: float) -> None:
        limit = self.params.assoc_max_age
        gone = {g for g, (seen, _) in self._groups.items() if time_s - seen > limit}
        for gid in gone:
            del self._groups[gid]
        if gone:
            self._track_group = {t: g for t, g in self._track_group.items() if g not in gone}


def _cut_tree(tree: NDArray[np.float64], cut: float) -> NDArray[np.int64]:
    """Flat clusters of a linkage matrix joined at heights <= ``cut`` (``fcluster(..., criterion='distance')``).

    Average-linkage heights never decrease, so the merges at or below the cut are a prefix of the rows. Written
    out because ``fcluster`` validates the tree on every call (about 0.9 ms, half the temporal budget).
    """
    n = tree.shape[0] + 1
    parent = np.arange(2 * n - 1)
    for i in range(n - 1):
        if tree[i, 2] > cut:
            break
        parent[int(tree[i, 0])] = parent[int(tree[i, 1])] = n + i
    roots = np.arange(n)
    while True:
        up = parent[roots]
        if np.array_equal(up, roots):
            return relabel_first_appearance(roots)
        roots = up


def group_sequence(frames: dict[int, Frame], params: GroupingParams, frame_rate: float, *,
                   apply_filter: bool = True) -> dict[int, TemporalResult]:
    """Temporal grouping of a whole sequence, frames in order, keyframe time = frame number / frame rate.

    Causal: the result at frame t depends only on the frames up to t.

    Raises
    ------
    ValueError
        When ``frame_rate`` is not a positive finite number.
    """
    if not (math.isfinite(frame_rate) and frame_rate > 0):
        raise ValueError(f'frame rate must be positive and finite, got {frame_rate}')
    grouper = TemporalGrouper(params)
    return {n: grouper.update(frames[n], n / frame_rate, apply_filter=apply_filter) for n in sorted(frames)}


__all__ = ['AssociationParams', 'TemporalGrouper', 'TemporalResult', 'group_sequence']
