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
   to ``temporal_companion_distance`` heights. These are the criteria of the offline label proposer
   (:mod:`zone_group_ros.datasets.label_groups`), applied causally.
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

Tracks through misses (issue 20): a track the association has followed (matched at least once, so its velocity
is known) that the detector misses takes part in the keyframe as a prediction for up to ``assoc_keep_missed``
keyframes in a row (:meth:`~zone_group_ros.grouping.association.Associator.missed`): its box of the last
sighting moved by its velocity. It is observed with the others (step 2; in no base cluster), so its pairs keep
their evidence, it is clustered (step 4), so it can hold a group together, and it counts for its group's id
(step 5). A prediction that ends up in a group with at least one detection is reported as a member of that group
(:attr:`TemporalResult.missed`, :attr:`TemporalResult.predicted_members`); its id is the one of its last
detection (``-1 - track id`` when a detection of this keyframe has that id). ``grouping.pedestrians`` and the
labels stay the detections'. ``assoc_keep_missed`` 0 (the default) is the grouping without it, exactly.
Measured (mean ARI / F1@2/3, ground-truth boxes, 0 -> 1 -> 2 keyframes): seq_eth 0.7684 / 0.8145 -> 0.7679 /
0.8146 -> 0.7665 / 0.8142; students03 0.7963 / 0.7687 -> 0.7963 / 0.7683 -> 0.7964 / 0.7680; zara01 0.8800 ->
0.8802 (1 and 2); MOT17-02 0.7550 -> 0.7557 -> 0.7559; KITTI-0013 and the synthetic scene unchanged; MOT17-02
public detections 0.6345 -> 0.6340 -> 0.6345 (5 keyframes: 0.6375). The scores count detections only, so the
members kept do not show in them; what does lift the detector-box score is the motion test (on those
detections ``temporal_max_speed_diff`` 1.0 gave 0.6946, ``assoc_gate`` 0.5 gave 0.7132, against Z-DBSCAN's
0.6934), which the defaults keep for the ground-truth scenes they were tuned on.

Why ``assoc_gate`` stays 1.0 (2026-12-25): a tighter gate helps grouping every frame (``evaluate-sequence``) and
hurts the pipeline, whose keyframes come once a second. With 0.4, ARI on true boxes went seq_eth 0.768 -> 0.776,
students03 0.796 -> 0.838, MOT17-02 0.755 -> 0.777, zara01 0.880 -> 0.880, KITTI-0013 0.849 -> 0.849 (its F1@2/3
0.844 -> 0.836), and on detector boxes MOT17-02 public 0.634 -> 0.715 and the demo scene with zone_hog 0.752 ->
0.829 (Z-DBSCAN: 0.693, 0.802). But ``zone-group demo`` (1 Hz keyframes) went from keyframe ARI 0.758 to 0.674,
from end-to-end F1@2/3 0.388 to 0.321 and from 17 to 23 group-id switches (the same with 0.5). Keeping the 1 s
gate as today (0.4 with ``assoc_gate_speed`` 1.6) gave ARI 0.782 but F1@2/3 0.371 there.

Crowds (issue 21): nothing above needs an n x n array. Only *close* pairs and pairs of one base cluster can
observe more than 0; the close ones come from a neighbour index over foot points by height band
(:mod:`zone_group_ros.grouping.neighbours`), the base-cluster ones from the base labels, counted within
``temporal_split_distance`` heights (farther pairs cannot link at this keyframe; the pre-crowd code also
counted a base-cluster observation for pairs farther apart, which in a crowd's chained base clusters is most
of n^2 pairs: ``TemporalGrouper(pair_radius=math.inf)`` restores it exactly; on the scenes of docs/results.md
checked so far the results are the same either way, while the close radius alone changed the synthetic one). The evidence is a
sparse store (:mod:`zone_group_ros.grouping.pair_evidence`) with an entry only for pairs that can have
evidence, rebuilt each keyframe, so a crowd that leaves takes its memory with it; the association gates with a
``cKDTree`` and assigns per connected part; the group-id matching works on the admissible pairs only. The
property tests (``test/test_temporal_sparse.py``) check the results against the dense code kept in
:mod:`zone_group_ros.bench.dense_reference`.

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
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.cluster.hierarchy import linkage
from scipy.optimize import linear_sum_assignment

from zone_group_ros.grouping.association import Association, AssociationParams, Associator, Missed
from zone_group_ros.grouping.clustering import relabel_first_appearance
from zone_group_ros.grouping.groups import GroupingParams, GroupingResult, build_groups, group_frame
from zone_group_ros.grouping.neighbours import DENSE_BELOW, all_pairs, components, euclidean, pairs_within_heights
from zone_group_ros.grouping.pair_evidence import PairEvidence, decay_factor
from zone_group_ros.types import Frame


@dataclass(frozen=True)
class TemporalResult:
    """One keyframe of temporal grouping: the grouping (persistent group ids) and each kept pedestrian's track."""

    grouping: GroupingResult
    association: Association
    #: The missed tracks kept in a group with a detected member at this keyframe (tracks through misses): their
    #: predicted pedestrians are members of ``grouping.groups`` (not of ``grouping.pedestrians``, which holds
    #: the detections); empty when ``assoc_keep_missed`` is 0.
    missed: Missed = field(default_factory=Missed.none)
    #: Group id -> the ids of its predicted members (a subset of the group's ``member_ids``).
    predicted_members: Mapping[int, tuple[int, ...]] = field(default_factory=dict)


class TemporalGrouper:
    """State of the temporal grouping across keyframes; :meth:`update` once per keyframe, in time order."""

    def __init__(self, params: GroupingParams | None = None, *, pair_radius: float | None = None) -> None:
        self.params = params or GroupingParams()
        #: Base-cluster observations count for pairs at most this many heights apart (default
        #: ``temporal_split_distance``: farther pairs cannot link now); ``math.inf`` is the exact pre-crowd rule.
        self.pair_radius = self.params.temporal_split_distance if pair_radius is None else pair_radius
        self.associator = Associator(self.params.association_params)
        self._pairs = PairEvidence(self.params.temporal_tau)
        self._groups: dict[int, tuple[float, int]] = {}   # group id -> (last seen, size then)
        self._track_group: dict[int, int] = {}   # track id -> the group it was last in
        self._next_group = 0
        self.last_time: float | None = None

    def reset(self, params: GroupingParams | None = None) -> None:
        """Forget every track, all evidence and the groups (and take ``params`` when given); new group ids
        continue the old count, so ids from before the reset are never given to other groups (the tracker keeps
        the ids it is given)."""
        next_group, radius = self._next_group, self.pair_radius
        keep_radius = radius != self.params.temporal_split_distance
        self.__init__(params or self.params, pair_radius=radius if keep_radius else None)  # type: ignore[misc]
        self._next_group = next_group

    def _close_radius(self) -> float:
        return max(self.params.temporal_max_distance, self.params.temporal_companion_distance)

    def _release(self, track_ids: tuple[int, ...]) -> None:
        for tid in track_ids:
            self._track_group.pop(tid, None)
        self._pairs.release(track_ids)

    def state_bytes(self) -> int:
        """Bytes held by the pair evidence (what a crowd makes grow and its leaving gives back)."""
        return self._pairs.nbytes()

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
        n = len(kept)
        missed = _inside(self.associator.missed(time_s), frame) if n else Missed.none()
        both = _with_missed(assoc, missed)   # detections first, then the missed tracks' predictions
        dt = 0.0 if self.last_time is None else time_s - self.last_time
        self.last_time = time_s
        weight = min(dt, p.temporal_max_dt)
        slots = self._pairs.begin(time_s, decay_factor(dt, p.temporal_tau), weight, both.track_ids.tolist())
        if n == 0:
            self._forget_groups(time_s)
            return TemporalResult(base, assoc)   # no pedestrians: no groups
        everyone = (*kept, *missed.pedestrians)
        total = len(everyone)
        feet = np.array([q.box.foot for q in everyone], dtype=np.float64).reshape(total, 2)
        heights = np.array([q.box.h for q in everyone], dtype=np.float64)
        # a prediction is in no base cluster of its own keyframe (labels after the base clusters' own)
        base_labels = np.concatenate([base.labels, base.labels.size + np.arange(total - n)]) if total > n \
            else base.labels
        i, j, observation = self._observations(feet, heights, base_labels, both)
        lo, hi = np.minimum(slots[i], slots[j]), np.maximum(slots[i], slots[j])
        seen = np.zeros(self._pairs.slot_capacity, dtype=bool)
        seen[slots] = True
        position = self._pairs.observe(lo, hi, observation, weight, seen,
                                       p.temporal_current_weight + p.temporal_prior)
        labels = self._cluster(slots, feet, heights, position, observation)
        ids = self._persistent_ids(labels, both.track_ids, time_s)
        if total == n:
            grouping = replace(base, labels=ids, groups=build_groups(kept, ids, base.zones))
            return TemporalResult(grouping, assoc)
        return _result_with_missed(base, assoc, missed, ids)

    def _observations(self, feet: NDArray[np.float64], heights: NDArray[np.float64], base_labels: NDArray[np.int64],
                      assoc: Association) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
        """The pairs ``i < j`` of this keyframe with a positive observation, and the observations.

        Only two kinds of pair can observe more than 0: *close* ones (at most ``temporal_max_distance`` or
        ``temporal_companion_distance`` heights apart with similar heights: found with a neighbour index) and
        pairs of one base cluster (within ``pair_radius`` heights; every pair of the cluster when it is
        infinite). Every other pair observes 0, which the evidence store needs no entry for.
        """
        p = self.params
        n = len(heights)
        close_radius = max(p.temporal_max_distance, p.temporal_companion_distance)
        if n < DENSE_BELOW or not math.isfinite(self.pair_radius):
            ci, cj = all_pairs(n)
        else:
            # close pairs of different base clusters, and the pairs of one base cluster within pair_radius
            ci, cj = pairs_within_heights(feet, heights, close_radius, p.temporal_min_height_ratio)
            apart = base_labels[ci] != base_labels[cj]
            si, sj = _same_cluster_pairs_within(feet, heights, base_labels, max(self.pair_radius, close_radius))
            ci, cj = np.concatenate([ci[apart], si]), np.concatenate([cj[apart], sj])
        h_i, h_j = heights[ci], heights[cj]
        mean_h = (h_i + h_j) / 2.0
        distance = euclidean(feet, ci, cj) / mean_h
        ratio = np.minimum(h_i, h_j) / np.maximum(h_i, h_j)
        speed = euclidean(assoc.velocities, ci, cj) / mean_h
        known = assoc.velocity_valid[ci] & assoc.velocity_valid[cj]
        moving_alike = ~known | (speed <= p.temporal_max_speed_diff)
        in_step = known & (speed <= 0.5 * p.temporal_max_speed_diff)
        close = ((distance <= p.temporal_max_distance) | (in_step & (distance <= p.temporal_companion_distance))) \
            & (ratio >= p.temporal_min_height_ratio)
        same = (base_labels[ci] == base_labels[cj]) & (distance <= self.pair_radius)
        observation = moving_alike * (p.temporal_base_weight * same + (1.0 - p.temporal_base_weight) * close)
        keep = observation > 0
        return ci[keep], cj[keep], observation[keep]

    def evidence(self, track_a: int, track_b: int) -> float:
        """Current pair evidence of two live tracks (0 when either is unknown)."""
        a, b = self._pairs.slot_of.get(track_a), self._pairs.slot_of.get(track_b)
        if a is None or b is None or a == b:
            return 0.0
        s, w = self._pairs.lookup(a, b)
        return float(s / (w + self.params.temporal_prior))

    def _cluster(self, slots: NDArray[np.intp], feet: NDArray[np.float64], heights: NDArray[np.float64],
                 position: NDArray[np.intp], observation: NDArray[np.float64]) -> NDArray[np.int64]:
        """Average-linkage groups of this keyframe's tracks from the evidence of every entry of two seen tracks
        (any other pair has evidence 0: distance 1, which never links)."""
        p = self.params
        n = len(slots)
        if n == 1:
            return np.zeros(1, dtype=np.int64)
        local = np.full(self._pairs.slot_capacity, -1, dtype=np.intp)
        local[slots] = np.arange(n)
        lo, hi = self._pairs.pairs()
        li, lj = local[lo], local[hi]
        both = (li >= 0) & (lj >= 0)
        current_obs = np.zeros(lo.size)
        current_obs[position] = observation
        li, lj, current_obs = li[both], lj[both], current_obs[both]
        current = p.temporal_current_weight
        evidence = (self._pairs.s[both] + current * current_obs) / (self._pairs.w[both] + current + p.temporal_prior)
        gap = np.clip(1.0 - evidence, 0.0, 1.0)
        gap[euclidean(feet, li, lj) / ((heights[li] + heights[lj]) / 2.0) > p.temporal_split_distance] = 1.0
        cut = 1.0 - p.temporal_link_threshold
        # Average linkage only joins parts with some pair within the cut, so its clusters lie inside the connected
        # components of {gap <= cut}: cluster each component of 3+ on its own (most are 1 or 2 people).
        linked = gap <= cut
        parts = components(n, li[linked], lj[linked])
        return _split_components(parts, li, lj, gap, cut)

    def _persistent_ids(self, labels: NDArray[np.int64], track_ids: NDArray[np.int64],
                        time_s: float) -> NDArray[np.int64]:
        """Group ids for this keyframe's clusters: matched to known groups by the members they share.

        A track counts for the group it was last in; cluster k matches known group m when they share at least
        half of the larger one (``2 * shared >= max(size_k, size_m)``), one to one, most shared members first
        and, among equals, the higher Jaccard index: ``linear_sum_assignment`` on each connected part of the
        admissible (cluster, group) pairs (a cluster shares half its members with at most two groups, so the
        parts are tiny; a 1-1 part is taken as is).
        """
        k_count = int(labels.max()) + 1
        sizes = np.bincount(labels, minlength=k_count)
        previous = np.array([self._track_group.get(t, -1) for t in track_ids.tolist()], dtype=np.int64)
        chosen = _match_groups(labels, previous, sizes, self._groups)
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


def _cut_tree(tree: NDArray[np.float64], cut: float) -> NDArray[np.int64]:
    """Flat clusters of a linkage matrix joined at heights <= ``cut`` (``fcluster(..., criterion='distance')``).

    Average-linkage heights never decrease, so the merges at or below the cut are a prefix of the rows. Written
    out because ``fcluster`` validates the tree on every call (about 0.9 ms, half the temporal budget); each
    point's root is found by pointer jumping (``parent = parent[parent]``), which takes log(depth) array steps
    where walking up one level at a time took one per level (a crowd's 1000-point tree is hundreds deep).
    """
    n = tree.shape[0] + 1
    above = np.flatnonzero(tree[:, 2] > cut)
    merged = int(above[0]) if above.size else n - 1
    parent = np.arange(2 * n - 1)
    joined = tree[:merged, :2].astype(np.intp)
    parent[joined[:, 0]] = parent[joined[:, 1]] = n + np.arange(merged)
    while True:
        up = parent[parent]
        if np.array_equal(up, parent):
            return relabel_first_appearance(parent[:n])
        parent = up


def _same_cluster_pairs_within(feet: NDArray[np.float64], heights: NDArray[np.float64], labels: NDArray[np.int64],
                               radius: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Pairs ``i < j`` of one label at most ``radius`` mean heights apart: a neighbour index per large cluster,
    all pairs of the small ones at once."""
    sizes = np.bincount(labels)
    large = sizes[labels] >= DENSE_BELOW
    i, j = _same_cluster_pairs(np.where(large, -1 - np.arange(labels.size), labels))
    keep = euclidean(feet, i, j) / ((heights[i] + heights[j]) / 2.0) <= radius
    out_i, out_j = [i[keep]], [j[keep]]
    for label in np.flatnonzero(sizes >= DENSE_BELOW).tolist():
        members = np.flatnonzero(labels == label)
        a, b = pairs_within_heights(feet[members], heights[members], radius)
        out_i.append(members[a])
        out_j.append(members[b])
    return np.concatenate(out_i).astype(np.intp), np.concatenate(out_j).astype(np.intp)


def _same_cluster_pairs(labels: NDArray[np.int64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Every pair ``i < j`` with the same label, without a loop over the clusters."""
    order = np.argsort(labels, kind='stable')
    sorted_labels = labels[order]
    ends = np.searchsorted(sorted_labels, sorted_labels, side='right')
    position = np.arange(labels.size)
    counts = ends - position - 1   # partners after each point in its cluster
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    first = np.repeat(position, counts)
    offset = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    a, b = order[first], order[first + 1 + offset]
    return np.minimum(a, b).astype(np.intp), np.maximum(a, b).astype(np.intp)


def _split_components(components: NDArray[np.intp], li: NDArray[np.intp], lj: NDArray[np.intp],
                      gap: NDArray[np.float64], cut: float) -> NDArray[np.int64]:
    """Average-linkage parts of every component of 3+ (the pairs ``(li, lj)`` carry their gap; any other pair of
    a component has gap 1); labels in order of first appearance."""
    n = components.size
    labels = components.astype(np.int64)
    sizes = np.bincount(components, minlength=n)
    big = np.flatnonzero(sizes >= 3)
    if big.size == 0:
        return relabel_first_appearance(labels)
    order = np.argsort(components, kind='stable')          # members of each component in ascending order
    start = np.concatenate([[0], np.cumsum(sizes)])
    rank = np.empty(n, dtype=np.intp)
    rank[order] = np.arange(n) - start[components[order]]
    inside = (components[li] == components[lj]) & (sizes[components[li]] >= 3)
    pi, pj, pg = li[inside], lj[inside], gap[inside]
    by_comp = np.argsort(components[pi], kind='stable')
    pi, pj, pg = pi[by_comp], pj[by_comp], pg[by_comp]
    bounds = np.searchsorted(components[pi], np.concatenate([big, big + 1]))
    next_label = n
    for c, b0, b1 in zip(big.tolist(), bounds[:big.size].tolist(), bounds[big.size:].tolist(), strict=True):
        members = order[start[c]:start[c + 1]]
        size = members.size
        # the condensed distance vector written directly (what squareform of the square matrix gives, without
        # the size x size matrix): entry of (a, b), a < b, at size * a - a * (a + 1) / 2 + b - a - 1
        ri, rj = rank[pi[b0:b1]], rank[pj[b0:b1]]
        a, b = np.minimum(ri, rj), np.maximum(ri, rj)
        condensed = np.ones(size * (size - 1) // 2)
        condensed[size * a - a * (a + 1) // 2 + b - a - 1] = pg[b0:b1]
        parts = _cut_tree(linkage(condensed, method='average'), cut)
        for k in np.unique(parts)[1:]:
            labels[members[parts == k]] = next_label
            next_label += 1
    return relabel_first_appearance(labels)


def _match_groups(labels: NDArray[np.int64], previous: NDArray[np.int64], sizes: NDArray[np.int64],
                  groups: dict[int, tuple[float, int]]) -> dict[int, int]:
    """Cluster -> known group id of :meth:`TemporalGrouper._persistent_ids`, on the admissible pairs only."""
    seen = previous >= 0
    if not seen.any():
        return {}
    gids, col = np.unique(previous[seen], return_inverse=True)
    g_count = gids.size
    key, shared_count = np.unique(labels[seen].astype(np.int64) * g_count + col.reshape(-1), return_counts=True)
    rows, cols = key // g_count, key % g_count
    shared = shared_count.astype(np.float64)
    known_sizes = np.array([groups[g][1] for g in gids.tolist()], dtype=np.float64)
    larger = np.maximum(sizes[rows], known_sizes[cols])
    admissible = 2.0 * shared >= larger
    rows, cols, shared = rows[admissible], cols[admissible], shared[admissible]
    if rows.size == 0:
        return {}
    score = shared + shared / (sizes[rows] + known_sizes[cols] - shared)
    k_count = sizes.size
    if k_count * g_count <= 4096:   # small: the full matrix, as before the crowd work (and its tie-breaking)
        full = np.zeros((k_count, g_count))
        full[rows, cols] = score
        good = np.zeros(full.shape, dtype=bool)
        good[rows, cols] = True
        return {int(r): int(gids[c]) for r, c in zip(*linear_sum_assignment(full, maximize=True), strict=True)
                if good[r, c]}
    part = components(k_count + g_count, rows.astype(np.intp), (k_count + cols).astype(np.intp))
    part_of_pair = part[rows]
    pair_count = np.bincount(part_of_pair, minlength=k_count + g_count)
    chosen = {int(r): int(gids[c]) for r, c in zip(rows[pair_count[part_of_pair] == 1].tolist(),
                                                   cols[pair_count[part_of_pair] == 1].tolist(), strict=True)}
    for q in np.unique(part_of_pair[pair_count[part_of_pair] > 1]).tolist():
        mine = part_of_pair == q
        r_ids, r_at = np.unique(rows[mine], return_inverse=True)
        c_ids, c_at = np.unique(cols[mine], return_inverse=True)
        block = np.zeros((r_ids.size, c_ids.size))
        block[r_at, c_at] = score[mine]
        good = np.zeros_like(block, dtype=bool)
        good[r_at, c_at] = True
        for r, c in zip(*linear_sum_assignment(block, maximize=True), strict=True):
            if good[r, c]:
                chosen[int(r_ids[r])] = int(gids[c_ids[c]])
    return chosen


def _inside(missed: Missed, frame: Frame) -> Missed:
    """The predictions whose foot point is inside the image (one that walked out is not kept; size unknown:
    all)."""
    width, height = frame.image_width, frame.image_height
    if missed.track_ids.size == 0 or width <= 0 or height <= 0:
        return missed
    keep = [0 <= q.box.foot[0] < width and 0 <= q.box.foot[1] <= height for q in missed.pedestrians]
    if all(keep):
        return missed
    rows = np.flatnonzero(keep)
    return Missed(missed.track_ids[rows], tuple(missed.pedestrians[r] for r in rows.tolist()),
                  missed.velocities[rows], missed.missed_keyframes[rows])


def _with_missed(assoc: Association, missed: Missed) -> Association:
    """The association of the detections followed by the missed tracks (their velocities are known)."""
    if missed.track_ids.size == 0:
        return assoc
    m = missed.track_ids.size
    return Association(np.concatenate([assoc.track_ids, missed.track_ids]),
                       np.concatenate([assoc.velocities, missed.velocities]),
                       np.concatenate([assoc.velocity_valid, np.ones(m, dtype=bool)]), assoc.dropped)


def _result_with_missed(base: GroupingResult, assoc: Association, missed: Missed,
                        ids: NDArray[np.int64]) -> TemporalResult:
    """The keyframe's result when missed tracks took part: a prediction stays (as a member of its group) only
    in a group with at least one detection; a group of predictions alone is not reported."""
    n = len(base.pedestrians)
    detected_ids = ids[:n]
    with_detection = np.isin(ids[n:], detected_ids)
    rows = np.flatnonzero(with_detection)
    # a prediction's id is the one of its last detection, unless a detection of this keyframe has that id
    taken = {q.id for q in base.pedestrians}
    predicted = []
    for r in rows.tolist():
        q = missed.pedestrians[r]
        predicted.append(q if q.id not in taken else replace(q, id=-1 - int(missed.track_ids[r])))
        taken.add(predicted[-1].id)
    kept_missed = Missed(missed.track_ids[rows], tuple(predicted), missed.velocities[rows],
                         missed.missed_keyframes[rows])
    members = (*base.pedestrians, *predicted)
    labels = np.concatenate([detected_ids, ids[n:][rows]])
    zones = np.concatenate([base.zones, np.full(rows.size, -1, dtype=np.int64)])
    groups = build_groups(members, labels, zones)
    by_group: dict[int, list[int]] = {}
    for q, gid in zip(predicted, ids[n:][rows].tolist(), strict=True):
        by_group.setdefault(int(gid), []).append(q.id)
    grouping = replace(base, labels=detected_ids, groups=groups)
    return TemporalResult(grouping, assoc, kept_missed, {g: tuple(v) for g, v in by_group.items()})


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
