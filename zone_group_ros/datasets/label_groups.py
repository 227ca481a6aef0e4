"""Propose walking-group labels from full ground-truth trajectories (an approximation of human annotation).

ROS-free. The paper evaluates group detection (Section V) against group labels made by its annotators for
MOT17 and KITTI, which were not released. This module proposes such labels from the ground-truth tracks, so
that the evaluation can run; the proposals are **not** human annotation, and a human may correct the written
``frame,id,group`` CSV by hand. On ETH/UCY, where human labels exist, the proposer's thresholds were calibrated
(see :data:`DEFAULT_PARAMS` and ``zone-group label-groups --truth``).

Rule: two people are *close* in a frame when, measured in their mean box height ``h`` (a scale that works
without camera calibration):

* their foot points are at most ``max_distance`` heights apart,
* their box heights are similar (``min(h_i, h_j) / max(h_i, h_j) >= min_height_ratio``: similar depth),
* their image-plane foot-point velocities differ by at most ``max_speed_diff`` heights per second.

A pair is *linked* in frame ``t`` when, over the frames both are visible within a window of ``window_s``
seconds centred on ``t`` (0: their whole co-visible time), there are at least ``min_overlap_s`` seconds of such
frames and they are close in at least ``min_close_fraction`` of them: a sustained proximity, not a crossing.
Each frame's groups are the connected components of the linked pairs, split by average linkage where a chain
of neighbours would otherwise merge a crowd (``min_link_fraction``); the group id is the smallest member id,
which keeps ids stable while the pair linkage lasts (and makes a singleton's group id its own id).

Calibration (:data:`DEFAULT_PARAMS`): a grid search on the three ETH/UCY scenes converted by
:mod:`zone_group_ros.datasets.ethucy` (synthetic boxes, human labels), scored by the mean per-frame adjusted Rand
index (``zone-group label-groups --truth``). Defaults: seq_eth 0.79, zara01 0.91, students03 0.94 (mean 0.88);
labelling everyone a singleton scores 0.30 / 0.08 / 0.00, the first guess (``max_distance`` 1.5, a 4 s sliding
window, no chain splitting) 0.73 / 0.89 / 0.54. Whole co-visible time (``window_s`` 0) beat 4 s and 8 s windows,
partly because the ETH/UCY labels are per person and constant over time. Plain connected components
(``min_link_fraction`` 0) score 0.84 / 0.94 / 0.91 but chain MOT17-02's standing crowd into groups of 17; 0.5
keeps its largest group at 9. ``min_height_ratio`` and ``min_overlap_s`` have no measurable effect there
(synthetic box heights follow the ground-plane scale), so their values are priors for MOT17/KITTI (1 s lets a
pair that crosses a 30 fps frame in 1.4 s count). These labels remain an approximation of human annotation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix

from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Frame


@dataclass(frozen=True)
class ProposerParams:
    """Thresholds of the group-label proposer (see the module docstring).

    Attributes
    ----------
    max_distance:
        Largest foot-point distance of a close pair, in mean box heights.
    min_height_ratio:
        Smallest ratio of the smaller to the larger box height (similar depth), in (0, 1].
    max_speed_diff:
        Largest difference of the foot-point velocities, in mean box heights per second.
    velocity_window_s:
        Velocities are central differences over this many seconds (at least one frame either side).
    window_s:
        Length of the sliding window for the sustained-proximity test, seconds; 0: the whole co-visible time.
    min_close_fraction:
        Fraction of the co-visible frames in the window that must be close, in (0, 1].
    min_overlap_s:
        Shortest co-visible time in the window, seconds (the minimum overlap; at least one frame).
    min_link_fraction:
        Groups of 3+ are split by average linkage: two parts stay together only when at least this fraction
        of the pairs between them are linked. 0: plain connected components (single linkage, chains merge).
    """

    max_distance: float = 1.0
    min_height_ratio: float = 0.7
    max_speed_diff: float = 0.5
    velocity_window_s: float = 1.0
    window_s: float = 0.0
    min_close_fraction: float = 0.6
    min_overlap_s: float = 1.0
    min_link_fraction: float = 0.5

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first out-of-range value."""
        if not self.max_distance > 0:
            raise ConfigError(f'max_distance must be positive, got {self.max_distance}')
        if not 0 < self.min_height_ratio <= 1:
            raise ConfigError(f'min_height_ratio must be in (0, 1], got {self.min_height_ratio}')
        if not self.max_speed_diff > 0:
            raise ConfigError(f'max_speed_diff must be positive, got {self.max_speed_diff}')
        if not self.velocity_window_s > 0:
            raise ConfigError(f'velocity_window_s must be positive, got {self.velocity_window_s}')
        if not self.window_s >= 0:
            raise ConfigError(f'window_s must be 0 (whole co-visible time) or positive, got {self.window_s}')
        if not 0 < self.min_close_fraction <= 1:
            raise ConfigError(f'min_close_fraction must be in (0, 1], got {self.min_close_fraction}')
        if not 0 <= self.min_link_fraction <= 1:
            raise ConfigError(f'min_link_fraction must be in [0, 1], got {self.min_link_fraction}')
        if not self.min_overlap_s >= 0:
            raise ConfigError(f'min_overlap_s must be 0 or positive, got {self.min_overlap_s}')


DEFAULT_PARAMS = ProposerParams()
PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ProposerParams))


@dataclass(frozen=True)
class _Track:
    frames: NDArray[np.int64]
    foot: NDArray[np.float64]      # (N, 2)
    height: NDArray[np.float64]    # (N,)
    velocity: NDArray[np.float64]  # (N, 2) pixels per second


def _tracks(frames: Mapping[int, Frame], frame_rate: float, velocity_window_s: float) -> dict[int, _Track]:
    rows: dict[int, list[tuple[int, float, float, float]]] = {}
    for n, frame in frames.items():
        for p in frame.pedestrians:
            fx, fy = p.box.foot
            rows.setdefault(p.id, []).append((int(n), fx, fy, p.box.h))
    half = max(1, int(round(velocity_window_s * frame_rate / 2.0)))
    out: dict[int, _Track] = {}
    for pid, r in rows.items():
        arr = np.array(sorted(r), dtype=np.float64)
        f = arr[:, 0].astype(np.int64)
        foot = arr[:, 1:3]
        idx = np.arange(len(f))
        # central difference over +-half frames, by position in the track (clamped at its ends)
        lo = np.searchsorted(f, f - half, side='left')
        hi = np.clip(np.searchsorted(f, f + half, side='right') - 1, 0, len(f) - 1)
        lo = np.minimum(lo, idx)
        dt = (f[hi] - f[lo]).astype(np.float64)
        vel = np.zeros_like(foot)
        ok = dt > 0
        vel[ok] = (foot[hi[ok]] - foot[lo[ok]]) / dt[ok, None] * frame_rate
        out[pid] = _Track(f, foot, arr[:, 3], vel)
    return out


@dataclass(frozen=True)
class PairMeasures:
    """Every pair of ids (i < j) in every frame where both are present, as flat arrays sorted by pair, frame.

    Attributes
    ----------
    frame, id_a, id_b:
        Frame number and the two ids (``id_a < id_b``) of each row.
    distance:
        Foot-point distance / mean box height.
    height_ratio:
        Smaller / larger box height.
    speed_diff:
        Norm of the foot-point velocity difference / mean box height, per second.
    """

    frame: NDArray[np.int64]
    id_a: NDArray[np.int64]
    id_b: NDArray[np.int64]
    distance: NDArray[np.float64]
    height_ratio: NDArray[np.float64]
    speed_diff: NDArray[np.float64]

    def close(self, params: ProposerParams) -> NDArray[np.bool_]:
        """Whether each row's pair is close under ``params``."""
        return ((self.distance <= params.max_distance) & (self.height_ratio >= params.min_height_ratio)
                & (self.speed_diff <= params.max_speed_diff))


def pair_measures(frames: Mapping[int, Frame], frame_rate: float,
                  velocity_window_s: float = DEFAULT_PARAMS.velocity_window_s) -> PairMeasures:
    """Measure every pair of ids in every frame where both are present.

    Computed once, the measures serve any thresholds (that is how the thresholds were calibrated).

    Raises
    ------
    ConfigError
        If ``frame_rate`` or ``velocity_window_s`` is not positive, or an id appears twice in one frame.
    """
    if not frame_rate > 0:
        raise ConfigError(f'frame_rate must be positive, got {frame_rate}')
    if not velocity_window_s > 0:
        raise ConfigError(f'velocity_window_s must be positive, got {velocity_window_s}')
    tracks = _tracks(frames, frame_rate, velocity_window_s)
    index = {pid: {int(f): k for k, f in enumerate(t.frames)} for pid, t in tracks.items()}
    parts: list[NDArray[np.float64]] = []
    for n in sorted(frames):
        ids_list = [p.id for p in frames[n].pedestrians]
        if len(set(ids_list)) != len(ids_list):
            raise ConfigError(f'frame {n}: an id appears twice; group labels need unique track ids per frame')
        ids = np.array(sorted(ids_list), dtype=np.int64)
        if len(ids) < 2:
            continue
        k = [index[int(i)][int(n)] for i in ids]
        foot = np.array([tracks[int(i)].foot[j] for i, j in zip(ids, k)])
        h = np.array([tracks[int(i)].height[j] for i, j in zip(ids, k)])
        v = np.array([tracks[int(i)].velocity[j] for i, j in zip(ids, k)])
        a, b = np.triu_indices(len(ids), k=1)
        mean_h = (h[a] + h[b]) / 2.0
        parts.append(np.c_[np.full(len(a), n), ids[a], ids[b],
                           np.linalg.norm(foot[a] - foot[b], axis=1) / mean_h,
                           np.minimum(h[a], h[b]) / np.maximum(h[a], h[b]),
                           np.linalg.norm(v[a] - v[b], axis=1) / mean_h])
    arr = np.vstack(parts) if parts else np.zeros((0, 6))
    order = np.lexsort((arr[:, 0], arr[:, 2], arr[:, 1]))
    arr = arr[order]
    as_int = np.rint(arr[:, :3]).astype(np.int64)
    return PairMeasures(as_int[:, 0], as_int[:, 1], as_int[:, 2], arr[:, 3], arr[:, 4], arr[:, 5])


def _linked(m: PairMeasures, close: NDArray[np.bool_], half_window: float | None, min_frames: int,
            params: ProposerParams) -> NDArray[np.bool_]:
    """Sustained-proximity test for every row, vectorised over all pairs (rows sorted by pair, frame)."""
    if len(close) == 0:
        return close
    new_pair = np.r_[True, (m.id_a[1:] != m.id_a[:-1]) | (m.id_b[1:] != m.id_b[:-1])]
    pair_no = np.cumsum(new_pair) - 1
    csum = np.r_[0, np.cumsum(close)]
    if half_window is None:
        starts = np.flatnonzero(new_pair)
        ends = np.r_[starts[1:], len(close)]
        count = (ends - starts)[pair_no]
        n_close = (csum[ends] - csum[starts])[pair_no]
    else:
        # one sorted key per row: pairs far apart on the key axis, so a window never spans two pairs
        span = float(m.frame.max() - m.frame.min()) + 2.0 * half_window + 1.0
        key = pair_no * span + (m.frame - m.frame.min())
        lo = np.searchsorted(key, key - half_window, side='left')
        hi = np.searchsorted(key, key + half_window, side='right')
        count = hi - lo
        n_close = csum[hi] - csum[lo]
    return (count >= min_frames) & (n_close >= params.min_close_fraction * count)


def _split_chains(graph: csr_matrix, comp: NDArray[np.integer[Any]], min_link_fraction: float
                  ) -> NDArray[np.int64]:
    """Split connected components of 3+ people by average linkage on the pair links (scikit-learn).

    Two sub-groups merge only when at least ``min_link_fraction`` of the pairs between them are linked, so a
    chain A-B-C-D of neighbours in a crowd does not become one group.
    """
    from sklearn.cluster import AgglomerativeClustering

    out = comp.astype(np.int64)
    next_label = int(out.max()) + 1 if out.size else 0
    sizes = np.bincount(comp)
    for c in np.flatnonzero(sizes > 2):
        members = np.flatnonzero(comp == c)
        linked = graph[members][:, members].toarray() > 0
        dist = 1.0 - linked.astype(np.float64)
        np.fill_diagonal(dist, 0.0)
        sub = AgglomerativeClustering(n_clusters=None, metric='precomputed', linkage='average',
                                      distance_threshold=1.0 - min_link_fraction + 1e-9).fit_predict(dist)
        for k in range(1, int(sub.max()) + 1):
            out[members[sub == k]] = next_label
            next_label += 1
    return out


def propose_group_labels(frames: Mapping[int, Frame], frame_rate: float, params: ProposerParams = DEFAULT_PARAMS,
                         measures: PairMeasures | None = None) -> dict[int, dict[int, int]]:
    """Propose ``{frame: {id: group}}`` for every pedestrian of ``frames`` (filter them beforehand).

    Parameters
    ----------
    frames:
        Full ground-truth trajectories: frame number -> Frame (ids are track ids).
    frame_rate:
        Frames per second of the numbering (MOT17 from seqinfo.ini, KITTI 10, ETH/UCY conversions 2.5).
    params:
        The thresholds.
    measures:
        :func:`pair_measures` of ``frames`` computed beforehand with ``params.velocity_window_s`` (to try many
        thresholds fast); computed here when None.

    Raises
    ------
    ConfigError
        If ``frame_rate`` or a parameter is out of range.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    params.validate()
    if measures is None:
        measures = pair_measures(frames, frame_rate, params.velocity_window_s)
    half = None if params.window_s == 0 else params.window_s * frame_rate / 2.0
    min_frames = max(1, int(np.ceil(params.min_overlap_s * frame_rate - 1e-9)))
    linked = _linked(measures, measures.close(params), half, min_frames, params)
    # one graph over all (frame, id) nodes: its components are each frame's groups
    nodes: dict[tuple[int, int], int] = {}
    node_frame: list[int] = []
    node_id: list[int] = []
    for n in sorted(frames):
        for pid in sorted({p.id for p in frames[n].pedestrians}):
            nodes[(int(n), int(pid))] = len(node_frame)
            node_frame.append(int(n))
            node_id.append(int(pid))
    fr, ia, ib = measures.frame[linked], measures.id_a[linked], measures.id_b[linked]
    rows = np.array([nodes[(f, i)] for f, i in zip(fr.tolist(), ia.tolist())], dtype=np.int64)
    cols = np.array([nodes[(f, j)] for f, j in zip(fr.tolist(), ib.tolist())], dtype=np.int64)
    size = len(node_frame)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(size, size)).tocsr()
    graph = graph + graph.T
    comp: NDArray[np.integer[Any]]  # connected_components' labels (int32), or _split_chains' (int64)
    _, comp = connected_components(graph, directed=False)
    if params.min_link_fraction > 0:
        comp = _split_chains(graph, comp, params.min_link_fraction)
    ids = np.array(node_id, dtype=np.int64)
    smallest = np.full(int(comp.max()) + 1 if size else 0, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(smallest, comp, ids)
    labels: dict[int, dict[int, int]] = {}
    for f, pid, g in zip(node_frame, node_id, smallest[comp].tolist()):
        labels.setdefault(f, {})[pid] = int(g)
    return labels


def mean_ari(proposed: Mapping[int, Mapping[int, int]], truth: Mapping[int, Mapping[int, int]],
             min_people: int = 2) -> tuple[float, int]:
    """Mean per-frame adjusted Rand index (scikit-learn) of proposed against true labels.

    Only people present in both are compared; frames with fewer than ``min_people`` of them are skipped.
    Returns ``(mean ARI, frames scored)``; ``(nan, 0)`` when no frame qualifies.
    """
    from sklearn.metrics import adjusted_rand_score

    scores: list[float] = []
    for n, true_frame in truth.items():
        prop_frame = proposed.get(n, {})
        common = sorted(set(true_frame) & set(prop_frame))
        if len(common) < min_people:
            continue
        scores.append(float(adjusted_rand_score([true_frame[i] for i in common], [prop_frame[i] for i in common])))
    return (float(np.mean(scores)) if scores else float('nan'), len(scores))


def group_size_counts(labels: Mapping[int, Mapping[int, int]]) -> dict[int, int]:
    """Group-instance counts by size over all frames (a group seen in 10 frames counts 10), ascending size."""
    counts: dict[int, int] = {}
    for frame_labels in labels.values():
        sizes: dict[int, int] = {}
        for g in frame_labels.values():
            sizes[g] = sizes.get(g, 0) + 1
        for s in sizes.values():
            counts[s] = counts.get(s, 0) + 1
    return dict(sorted(counts.items()))
