"""Persistent pedestrian identities across keyframes: online association, ROS-free.

Each keyframe's pedestrians are associated with the tracks of the previous keyframes:

* **Prediction**: every track's foot point (bottom centre of its box) moves at its constant image-plane velocity
  over the time since it was last seen. A Kalman filter was considered; with keyframes 0.3-1 s apart and
  the gate below, the smoothed constant-velocity model does as well on the shipped scenes and has fewer knobs.
* **Cost and gate**: the distance between predicted and detected foot point in mean box heights (a scale that
  needs no camera calibration). A pair is admissible when that distance is at most
  ``gate + gate_speed * gap`` (``gap`` = seconds since the track was last seen, so the gate opens during an
  occlusion) and the box heights are similar (ratio at least ``min_height_ratio``).
* **Assignment**: optimal one-to-one assignment on the gated cost (``scipy.optimize.linear_sum_assignment``),
  solved per connected part of the admissible pairs (:func:`gated_assignment`; in a crowd the pairs that can
  pass the gate come from a ``cKDTree`` of the predicted foot points, so no detections x tracks array is built).
  Unmatched detections start tracks; a track is dropped at the first keyframe that does not see it more than
  ``max_age`` seconds after its last sighting (a keyframe after a stretch without any keyframe can still
  continue it: the gate has grown by then).
* **Velocity**: on each match the displacement over the gap, blended into the track's velocity with weight
  ``1 - exp(-gap / velocity_tau)`` (first match: taken as is). Pixels per second of the foot point, from the
  stamps, so keyframe rates do not change the units.

Mode ``given`` keeps the input ids as track ids (ground-truth input) and only estimates velocities the same
way; mode ``associate`` (the default) ignores input ids, as for a detector's output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Box, Pedestrian

#: Track-id modes.
TRACK_ID_MODES: tuple[str, ...] = ('associate', 'given')
_INFEASIBLE = 1e9


@dataclass(frozen=True)
class AssociationParams:
    """Knobs of :class:`Associator` (the grouping node's ``assoc_*`` and ``track_ids`` parameters).

    Attributes
    ----------
    mode
        ``associate`` (ids from the association) or ``given`` (the input ids are track ids).
    gate
        Largest predicted-to-detected foot distance, in mean box heights, for a track seen at the last keyframe.
    gate_speed
        Gate growth per second since the track was last seen, box heights per second (occlusion gaps).
    min_height_ratio
        Smallest ratio of the smaller to the larger box height of an admissible pair, in (0, 1].
    max_age
        Seconds a track is kept unseen before it is dropped, >= 0.
    velocity_tau
        Time constant of the velocity smoothing, seconds, > 0.
    keep_missed
        Keyframes a followed track the detector misses is reported as predicted (:meth:`Associator.missed`),
        >= 0; 0: never.
    """

    mode: str = 'associate'
    gate: float = 1.0
    gate_speed: float = 1.0
    min_height_ratio: float = 0.5
    max_age: float = 2.0
    velocity_tau: float = 0.5
    keep_missed: int = 0

    def __post_init__(self) -> None:
        """Check every value; raises ConfigError naming the parameter."""
        problem = association_problem(self)
        if problem is not None:
            raise ConfigError(problem)


def association_problem(p: AssociationParams) -> str | None:
    """The first invalid value of ``p`` as a message, or None."""
    if p.mode not in TRACK_ID_MODES:
        return f"track_ids '{p.mode}' is not one of {', '.join(TRACK_ID_MODES)}"
    for name, value in (('assoc_gate', p.gate), ('assoc_gate_speed', p.gate_speed),
                        ('assoc_min_height_ratio', p.min_height_ratio), ('assoc_max_age', p.max_age),
                        ('assoc_velocity_tau', p.velocity_tau)):
        if not math.isfinite(value):
            return f'{name} must be finite, got {value}'
    if p.gate <= 0:
        return f'assoc_gate must be positive, got {p.gate}'
    if p.gate_speed < 0:
        return f'assoc_gate_speed must not be negative, got {p.gate_speed}'
    if not 0 < p.min_height_ratio <= 1:
        return f'assoc_min_height_ratio must be in (0, 1], got {p.min_height_ratio}'
    if p.max_age < 0:
        return f'assoc_max_age must not be negative, got {p.max_age}'
    if p.velocity_tau <= 0:
        return f'assoc_velocity_tau must be positive, got {p.velocity_tau}'
    if isinstance(p.keep_missed, bool) or not isinstance(p.keep_missed, int) or not 0 <= p.keep_missed <= 1000:
        return f'assoc_keep_missed must be an integer in [0, 1000], got {p.keep_missed!r}'
    return None


@dataclass
class Track:
    """One pedestrian's state: foot point, box size, velocity (px/s), last time seen."""

    id: int
    foot: NDArray[np.float64]
    height: float
    last_seen: float
    velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    velocity_valid: bool = False
    hits: int = 1


@dataclass(frozen=True)
class Association:
    """The association of one keyframe, in input order.

    Attributes
    ----------
    track_ids
        Track id of each pedestrian.
    velocities
        (N, 2) foot-point velocity in pixels per second (0 where unknown).
    velocity_valid
        Whether each velocity is known (false on a first sighting).
    dropped
        Track ids dropped at this keyframe (unseen for more than ``max_age``).
    """

    track_ids: NDArray[np.int64]
    velocities: NDArray[np.float64]
    velocity_valid: NDArray[np.bool_]
    dropped: tuple[int, ...]


@dataclass(frozen=True)
class Missed:
    """The followed tracks the detector missed at a keyframe (tracks through misses), kept as predictions.

    A track is *followed* once matched at least once (two sightings, so its velocity is known); it is reported
    here on each of the first ``keep_missed`` keyframes in a row that do not see it, while it is not dropped.

    Attributes
    ----------
    track_ids
        Track id of each.
    pedestrians
        Each as a pedestrian: the box of its last sighting moved by its velocity to this keyframe (foot point
        predicted, same size), score 0, the id and class of its last detection.
    velocities
        (M, 2) foot-point velocity, pixels per second.
    missed_keyframes
        Keyframes in a row that have missed it (1 on the first miss).
    """

    track_ids: NDArray[np.int64]
    pedestrians: tuple[Pedestrian, ...]
    velocities: NDArray[np.float64]
    missed_keyframes: NDArray[np.int64]

    @staticmethod
    def none() -> Missed:
        """No missed track."""
        return Missed(np.zeros(0, dtype=np.int64), (), np.zeros((0, 2)), np.zeros(0, dtype=np.int64))


class Associator:
    """Online association of keyframe pedestrians to tracks (see the module docstring).

    The tracks are kept as arrays, one row per live track in the order the tracks were started (a crowd's
    bookkeeping is then a few array operations, not a Python loop over the tracks); :attr:`tracks` gives them
    as :class:`Track` objects.
    """

    def __init__(self, params: AssociationParams | None = None) -> None:
        self.params = params or AssociationParams()
        self._next_id = 0
        self.last_time: float | None = None
        self._clear()

    def _clear(self) -> None:
        self._ids = np.zeros(0, dtype=np.int64)
        self._foot = np.zeros((0, 2))
        self._height = np.zeros(0)
        self._width = np.zeros(0)
        self._seen = np.zeros(0)
        self._vel = np.zeros((0, 2))
        self._valid = np.zeros(0, dtype=bool)
        self._hits = np.zeros(0, dtype=np.int64)
        self._missed = np.zeros(0, dtype=np.int64)
        self._last: list[Pedestrian] = []   # per row: the track's last detection (id, class for predictions)

    @property
    def tracks(self) -> dict[int, Track]:
        """The live tracks by id (a snapshot, built on each access)."""
        return {int(t): Track(int(t), self._foot[r].copy(), float(self._height[r]), float(self._seen[r]),
                              self._vel[r].copy(), bool(self._valid[r]), int(self._hits[r]))
                for r, t in enumerate(self._ids.tolist())}

    def reset(self) -> None:
        """Forget every track (ids restart at 0)."""
        self._clear()
        self._next_id = 0
        self.last_time = None

    def predicted_feet(self, time_s: float) -> NDArray[np.float64]:
        """(M, 2) foot point of every live track moved at its velocity to ``time_s`` (not moved where unknown)."""
        gaps = time_s - self._seen
        return self._foot + np.where(self._valid, 1.0, 0.0)[:, None] * self._vel * gaps[:, None]

    def update(self, pedestrians: tuple[Pedestrian, ...] | list[Pedestrian], time_s: float) -> Association:
        """Associate one keyframe's pedestrians taken at ``time_s`` seconds.

        Raises
        ------
        ValueError
            When ``time_s`` is not finite or earlier than the previous keyframe's (the caller resets first), or,
            in ``given`` mode, when an id appears twice.
        """
        if not math.isfinite(time_s):
            raise ValueError(f'keyframe time must be finite, got {time_s}')
        if self.last_time is not None and time_s < self.last_time:
            raise ValueError(f'keyframe time went back from {self.last_time} to {time_s} s; reset first')
        n = len(pedestrians)
        boxes = np.array([(p.box.foot[0], p.box.foot[1], p.box.w, p.box.h) for p in pedestrians],
                         dtype=np.float64).reshape(n, 4)
        feet, widths, heights = np.ascontiguousarray(boxes[:, :2]), boxes[:, 2].copy(), boxes[:, 3].copy()
        row = np.full(n, -1, dtype=np.intp)   # matched track row per pedestrian
        if self.params.mode == 'given':
            ids = np.array([int(p.id) for p in pedestrians], dtype=np.int64)
            if np.unique(ids).size != n:
                raise ValueError('track_ids given: an id appears twice in one frame')
            row_of = {t: r for r, t in enumerate(self._ids.tolist())}
            row = np.array([row_of.get(t, -1) for t in ids.tolist()], dtype=np.intp).reshape(n)
        else:
            det, trk = self._assign(feet, heights, time_s)
            row[det] = trk
            ids = np.empty(n, dtype=np.int64)
        old = self._ids.size
        matched = row >= 0
        self._observe(row[matched], feet[matched], heights[matched], widths[matched], time_s)
        unmatched = np.flatnonzero(~matched)
        if self.params.mode == 'associate':
            ids[unmatched] = self._next_id + np.arange(unmatched.size)
            self._next_id += unmatched.size
        self._start(ids[unmatched], feet[unmatched], heights[unmatched], widths[unmatched], time_s)
        self._last.extend(pedestrians[i] for i in unmatched.tolist())
        row[unmatched] = old + np.arange(unmatched.size)
        for i in np.flatnonzero(matched).tolist():
            self._last[row[i]] = pedestrians[i]
        track_ids = self._ids[row]
        velocities = self._vel[row].reshape(n, 2)
        valid = self._valid[row]
        seen = np.zeros(self._ids.size, dtype=bool)
        seen[row] = True
        self._missed[~seen] += 1
        # a track is dropped at the first keyframe more than max_age after its last sighting that does not see
        # it (after the matching: a keyframe after a stretch with no keyframe at all can still continue it)
        gone = time_s - self._seen > self.params.max_age
        dropped = tuple(self._ids[gone].tolist())
        if dropped:
            self._keep(~gone)
        self.last_time = time_s
        return Association(track_ids, velocities, valid, dropped)

    def missed(self, time_s: float) -> Missed:
        """The followed tracks missed at the keyframe just associated (``time_s``), up to ``keep_missed``
        keyframes in a row (see :class:`Missed`); call after :meth:`update`."""
        keep = self.params.keep_missed
        if keep == 0 or self._ids.size == 0:
            return Missed.none()
        rows = np.flatnonzero((self._missed >= 1) & (self._missed <= keep) & self._valid & (self._hits >= 2))
        if rows.size == 0:
            return Missed.none()
        foot = self.predicted_feet(time_s)[rows]
        peds = []
        for r, (fx, fy) in zip(rows.tolist(), foot.tolist(), strict=True):
            last = self._last[r]
            w, h = float(self._width[r]), float(self._height[r])
            peds.append(Pedestrian(last.id, Box(fx - w / 2.0, fy - h, w, h), 0.0, last.class_name, last.visibility))
        return Missed(self._ids[rows].copy(), tuple(peds), self._vel[rows].copy(), self._missed[rows].copy())

    def _start(self, ids: NDArray[np.int64], feet: NDArray[np.float64], heights: NDArray[np.float64],
               widths: NDArray[np.float64], time_s: float) -> None:
        k = ids.size
        self._ids = np.concatenate([self._ids, ids])
        self._foot = np.concatenate([self._foot, feet])
        self._height = np.concatenate([self._height, heights])
        self._width = np.concatenate([self._width, widths])
        self._seen = np.concatenate([self._seen, np.full(k, time_s)])
        self._vel = np.concatenate([self._vel, np.zeros((k, 2))])
        self._valid = np.concatenate([self._valid, np.zeros(k, dtype=bool)])
        self._hits = np.concatenate([self._hits, np.ones(k, dtype=np.int64)])
        self._missed = np.concatenate([self._missed, np.zeros(k, dtype=np.int64)])

    def _keep(self, keep: NDArray[np.bool_]) -> None:
        self._last = [p for p, k in zip(self._last, keep.tolist(), strict=True) if k]
        for name in ('_ids', '_foot', '_height', '_width', '_seen', '_vel', '_valid', '_hits', '_missed'):
            setattr(self, name, getattr(self, name)[keep])

    def _observe(self, rows: NDArray[np.intp], feet: NDArray[np.float64], heights: NDArray[np.float64],
                 widths: NDArray[np.float64], time_s: float) -> None:
        """Update the matched tracks ``rows`` with their detections (velocity blend, see the module docstring)."""
        gap = time_s - self._seen[rows]
        moved = gap > 0
        r, g = rows[moved], gap[moved]
        raw = (feet[moved] - self._foot[r]) / g[:, None]
        # the blend weight with math.exp per track, as the per-track code computed it (same bits)
        tau = self.params.velocity_tau
        weight = np.array([1.0 - math.exp(-x / tau) for x in g.tolist()]).reshape(-1, 1)
        blended = (1.0 - weight) * self._vel[r] + weight * raw
        self._vel[r] = np.where(self._valid[r][:, None], blended, raw)
        self._valid[r] = True
        self._foot[rows] = feet
        self._height[rows] = heights
        self._width[rows] = widths
        self._seen[rows] = time_s
        self._hits[rows] += 1
        self._missed[rows] = 0

    def _assign(self, feet: NDArray[np.float64], heights: NDArray[np.float64],
                time_s: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(detection, track row) of the matched pairs."""
        m = self._ids.size
        none = np.zeros(0, dtype=np.intp)
        if m == 0 or len(feet) == 0:
            return none, none
        gaps = time_s - self._seen
        predicted = self.predicted_feet(time_s)
        track_h = self._height
        det, trk = self._gated_candidates(feet, heights, predicted, track_h, gaps)
        mean_h = (heights[det] + track_h[trk]) / 2.0
        cost = euclidean_between(feet, predicted, det, trk) / mean_h
        ratio = np.minimum(heights[det], track_h[trk]) / np.maximum(heights[det], track_h[trk])
        gate = self.params.gate + self.params.gate_speed * gaps[trk]
        admissible = (cost <= gate) & (ratio >= self.params.min_height_ratio)
        det, trk, cost = det[admissible], trk[admissible], cost[admissible]
        if det.size == 0:
            return none, none
        pairs = np.array(gated_assignment(len(feet), m, det, trk, cost), dtype=np.intp).reshape(-1, 2)
        return pairs[:, 0], pairs[:, 1]

    def _gated_candidates(self, feet: NDArray[np.float64], heights: NDArray[np.float64],
                          predicted: NDArray[np.float64], track_h: NDArray[np.float64],
                          gaps: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(detection, track) pairs that may pass the gate: all of them for a small problem, else those within
        the largest gate of a band of tracks of similar height (a track's admissible detections are at most
        ``height / min_height_ratio`` tall, which bounds the mean height): one
        ``cKDTree.sparse_distance_matrix`` per band, whose pairs come back as arrays (per-track ball queries
        return Python lists, which cost three times as much in a crowd)."""
        n, m = len(feet), len(predicted)
        if n * m <= _DENSE_PAIRS:
            det, trk = np.divmod(np.arange(n * m), m)
            return det.astype(np.intp), trk.astype(np.intp)
        # per track: gate (heights) x the largest mean height an admissible detection can have
        gate = self.params.gate + self.params.gate_speed * gaps
        radii = gate * track_h * (1.0 + 1.0 / self.params.min_height_ratio) / 2.0 * (1.0 + 1e-9)
        band = np.floor(_BANDS_PER_OCTAVE * np.log2(radii / radii.min())).astype(np.int64)
        detections = cKDTree(feet)
        found_det, found_trk = [], []
        for b in np.unique(band).tolist():
            members = np.flatnonzero(band == b)
            hits = detections.sparse_distance_matrix(cKDTree(predicted[members]), float(radii[members].max()),
                                                     output_type='ndarray')
            found_det.append(hits['i'].astype(np.intp))
            found_trk.append(members[hits['j']])
        return np.concatenate(found_det), np.concatenate(found_trk).astype(np.intp)


#: Bands of similar gate radius per factor 2 (more bands: tighter radii, more trees; 4 measured best in a crowd).
_BANDS_PER_OCTAVE = 4
#: Up to this many detection x track pairs the gate is tested on all of them (cheaper than building a tree).
_DENSE_PAIRS = 4096


def euclidean_between(a: NDArray[np.float64], b: NDArray[np.float64], i: NDArray[np.intp],
                      j: NDArray[np.intp]) -> NDArray[np.float64]:
    """``|a[i] - b[j]|`` per pair, computed as ``np.linalg.norm(..., axis=-1)`` does (same bits)."""
    dx, dy = a[:, 0][i] - b[:, 0][j], a[:, 1][i] - b[:, 1][j]   # 1-D gathers: cheaper than (N, 2) rows
    return np.sqrt(dx * dx + dy * dy)


def gated_assignment(n_rows: int, n_cols: int, rows: NDArray[np.intp], cols: NDArray[np.intp],
                     cost: NDArray[np.float64]) -> list[tuple[int, int]]:
    """Optimal one-to-one assignment on the admissible pairs ``(rows, cols, cost)`` only: the most pairs, then
    the least total cost, as ``linear_sum_assignment`` on the full matrix with a huge cost elsewhere gives.

    The admissible graph falls apart into small connected parts in a crowd (a gate spans about one person);
    each part is solved on its own (``scipy.sparse.csgraph.connected_components``, then ``linear_sum_assignment``
    on the part's block), and a part of one row and one column is taken as is.
    """
    if n_rows * n_cols <= _DENSE_PAIRS:   # small: one block, as before the crowd work
        block = np.full((n_rows, n_cols), _INFEASIBLE)
        block[rows, cols] = cost
        good = np.zeros(block.shape, dtype=bool)
        good[rows, cols] = True
        return [(int(r), int(c)) for r, c in zip(*linear_sum_assignment(block), strict=True) if good[r, c]]
    graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, n_rows + cols)),
                       shape=(n_rows + n_cols, n_rows + n_cols)).tocsr()
    _, part = connected_components(graph, directed=False)
    part_of_pair = part[rows]
    pairs_in_part = np.bincount(part_of_pair, minlength=n_rows + n_cols)
    single = pairs_in_part[part_of_pair] == 1
    out = list(zip(rows[single].tolist(), cols[single].tolist(), strict=True))
    multi = ~single
    if not multi.any():
        return out
    m_part = part_of_pair[multi]
    # pairs grouped by part: a stable sort of the part labels (as 16-bit keys where they fit: NumPy's radix sort,
    # several times faster than its merge sort over a crowd's 100 000 pairs; same order)
    keys = m_part.astype(np.uint16) if n_rows + n_cols <= np.iinfo(np.uint16).max else m_part
    order = np.argsort(keys, kind='stable')
    m_rows, m_cols, m_cost, m_part = rows[multi][order], cols[multi][order], cost[multi][order], m_part[order]
    # each row's and column's index within its part, in ascending order (what np.unique's inverse gives per
    # part), from the nodes (a few thousand) instead of sorting every part's pairs
    by_part = np.argsort(part, kind='stable')
    sorted_part = part[by_part]
    local = np.empty(part.size, dtype=np.intp)
    local[by_part] = np.arange(part.size) - np.searchsorted(sorted_part, sorted_part)
    rows_in_part = np.bincount(part[:n_rows], minlength=part.size)
    row_local, col_local = local[:n_rows], local[n_rows:] - rows_in_part[part[n_rows:]]
    bounds = np.flatnonzero(np.diff(m_part)) + 1
    split = zip(np.split(m_rows, bounds), np.split(m_cols, bounds), np.split(m_cost, bounds), strict=True)
    for r_part, c_part, k_part in split:
        r_at, c_at = row_local[r_part], col_local[c_part]
        r_ids = np.empty(int(r_at.max()) + 1, dtype=np.intp)
        c_ids = np.empty(int(c_at.max()) + 1, dtype=np.intp)
        r_ids[r_at], c_ids[c_at] = r_part, c_part
        # Deliberately not scipy.sparse.csgraph.min_weight_full_bipartite_matching (with an "unmatched" node per
        # row and column): on the street model's 1000-person part (120 000 admissible pairs) it took 134-148 ms
        # against 49 ms for linear_sum_assignment on the part's dense block, with the same matching.
        block = np.full((r_ids.size, c_ids.size), _INFEASIBLE)
        block[r_at, c_at] = k_part
        good = np.zeros(block.shape, dtype=bool)
        good[r_at, c_at] = True
        found = zip(*linear_sum_assignment(block), strict=True)
        out.extend((int(r_ids[r]), int(c_ids[c])) for r, c in found if good[r, c])
    return out
