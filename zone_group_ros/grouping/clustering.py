"""The five clustering methods of the paper (Sections III.C and IV, Algorithm 4) on foot points.

Every function takes an (N, 2) array of points (the foot points, bottom centre of each box) and returns one
integer label per point, numbered 0..K-1 in order of first appearance.

Elbow rule (used for the K-Means k and the DBSCAN epsilon, which the paper picks "by the elbow"): both axes of
the curve are scaled to [0, 1] and the elbow is the point farthest from the straight chord joining the curve's
first and last points (the "max distance to chord" form of the Kneedle method; ``kneed`` is not a dependency, so
the rule is written out in :func:`elbow_index`). Ties, and curves with fewer than three points or no point off
the chord, give the first point.

Choices where the paper is not specific:

* K-Means tries k over a window ``[k_min, k_max]`` (paper: 4..8 on MOT17-02), clipped to the number of distinct
  points; when that leaves one candidate, it is taken. ``n_init`` and ``random_state`` are fixed, so results are
  deterministic.
* DBSCAN's epsilon is the elbow value of the ascending nearest-neighbour distances (MinPts 1, so every point is a
  core point and no point is noise).
* Grid: ``columns`` cells across the image width and ``rows`` down its height ("4 x 7" on MOT17-02 and "6 x 4"
  on KITTI are read as columns x rows); a foot point on the right or bottom image edge (or outside the image) is
  clipped into the last cell.
* Z-DBSCAN: per zone, epsilon = mean box width in the zone x ``eps_ratio`` (the paper gives no ratio; our
  default 1.5 is in :mod:`zone_group_ros.grouping.groups`). Z-K-Means runs the elbow K-Means per zone with its own
  k window. Zone labels are offset by the previous zones' label count, so zones never share a label.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.distance import cdist
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning
from sklearn.neighbors import NearestNeighbors
from threadpoolctl import ThreadpoolController

from zone_group_ros.errors import ConfigError, MissingImageSizeError
from zone_group_ros.grouping.neighbours import DENSE_BELOW, components, pairs_within

Labels = NDArray[np.int64]

#: KMeans restarts (k-means++ seeding) and seed: fixed for determinism. Three restarts keep the elbow search over
#: a five-k window within its 20 ms budget on two cores; ten (scikit-learn's classic default) take about 5x longer.
KMEANS_N_INIT = 3
KMEANS_RANDOM_STATE = 0


@cache
def _threadpools() -> ThreadpoolController:
    """Controller of the OpenMP/BLAS pools scikit-learn uses (found once; finding them costs about 2 ms)."""
    return ThreadpoolController()


def _points(points: ArrayLike) -> NDArray[np.float64]:
    array = np.asarray(points, dtype=np.float64)
    if array.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f'points must be an (N, 2) array, got shape {array.shape}')
    return array


def relabel_first_appearance(labels: ArrayLike) -> Labels:
    """Renumber labels 0..K-1 in order of first appearance (``[5, 5, 2, 7, 2] -> [0, 0, 1, 2, 1]``)."""
    array = np.asarray(labels).reshape(-1)
    if array.size == 0:
        return np.zeros(0, dtype=np.int64)
    _, first, inverse = np.unique(array, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind='stable')] = np.arange(first.size)
    return rank[inverse.reshape(-1)]


def elbow_index(values: ArrayLike) -> int:
    """Index of the elbow of a curve sampled at equally spaced x: the point farthest from the chord.

    Parameters
    ----------
    values
        The curve's y values (e.g. SSE per k, or sorted nearest-neighbour distances).

    Returns
    -------
    int
        Position of the elbow; 0 for fewer than three values, a straight or flat curve, or on ties.
    """
    y = np.asarray(values, dtype=np.float64).reshape(-1)
    if y.size < 3:
        return 0
    x = np.linspace(0.0, 1.0, y.size)
    span = y[-1] - y[0]
    if span == 0:
        return 0
    yn = (y - y[0]) / span
    # The chord runs from (0, 0) to (1, 1) after scaling; distance to it is |x - y| / sqrt(2).
    distance = np.abs(x - yn)
    best = int(np.argmax(distance))
    return best if distance[best] > 1e-12 else 0


def _distinct_count(points: NDArray[np.float64]) -> int:
    return int(np.unique(points, axis=0).shape[0]) if points.size else 0


def kmeans_sse_curve(points: ArrayLike, k_min: int, k_max: int) -> tuple[list[int], list[float], list[Labels]]:
    """Fit K-Means for every k of the window and return the ks, their SSE (inertia) and labels.

    The window is clipped to ``[1, number of distinct points]``.
    """
    pts = _points(points)
    if k_min < 1 or k_max < k_min:
        raise ConfigError(f'k window must satisfy 1 <= k_min <= k_max, got {k_min}..{k_max}')
    distinct = _distinct_count(pts)
    k_hi = min(k_max, distinct)
    k_lo = min(k_min, k_hi)
    ks = list(range(k_lo, k_hi + 1))
    sse: list[float] = []
    labels: list[Labels] = []
    # Tiny problems: one thread. OpenMP start-up and contention on a shared CPU cost far more than they save
    # (measured: 84 ms vs 11 ms for the 4..8 search on 50 points on two busy cores).
    with _threadpools().limit(limits=1), warnings.catch_warnings():
        warnings.simplefilter('ignore', ConvergenceWarning)
        for k in ks:
            if k == 1:
                sse.append(float(((pts - pts.mean(axis=0)) ** 2).sum()))
                labels.append(np.zeros(pts.shape[0], dtype=np.int64))
                continue
            model = KMeans(n_clusters=k, n_init=KMEANS_N_INIT, random_state=KMEANS_RANDOM_STATE).fit(pts)
            sse.append(float(model.inertia_))
            labels.append(np.asarray(model.labels_, dtype=np.int64))
    return ks, sse, labels


def kmeans_elbow(points: ArrayLike, k_min: int = 4, k_max: int = 8) -> Labels:
    """K-Means with k chosen by the elbow of SSE over the window ``[k_min, k_max]`` (Section III.C.1).

    Parameters
    ----------
    points
        (N, 2) foot points.
    k_min, k_max
        The k window (clipped to the number of distinct points).

    Returns
    -------
    numpy.ndarray
        Labels 0..K-1 in order of first appearance.
    """
    pts = _points(points)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    _ks, sse, labels = kmeans_sse_curve(pts, k_min, k_max)
    return relabel_first_appearance(labels[elbow_index(sse)])


def dbscan_min_pts_1(points: ArrayLike, eps: float) -> Labels:
    """DBSCAN with MinPts 1: the connected components of the graph linking points at most ``eps`` apart.

    With MinPts 1 every point is a core point, so DBSCAN reduces exactly to these components (the test suite
    checks the equality against ``sklearn.cluster.DBSCAN(min_samples=1)``). We do not call scikit-learn because
    the per-call overhead of ``DBSCAN.fit`` (1-8 ms measured on two busy cores) would alone exceed the 1 ms
    budget of Z-DBSCAN on a 50-pedestrian frame, where it runs once per zone. Below
    :data:`~zone_group_ros.grouping.neighbours.DENSE_BELOW` points the graph is a distance matrix; above, the
    pairs within ``eps`` come from a ``cKDTree`` and the components from ``scipy.sparse.csgraph`` (a crowd's
    graph is sparse: the matrix grew as n^2).
    """
    pts = _points(points)
    n = pts.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # The relative slack keeps a neighbour at exactly eps inside it: the elbow epsilon is one point's own
    # nearest-neighbour distance, which NearestNeighbors and cdist may round differently in the last bit.
    radius = eps * (1.0 + 1e-9)
    if n < DENSE_BELOW:
        return relabel_first_appearance(graph_components(cdist(pts, pts) <= radius))
    i, j = pairs_within(pts, radius)
    return relabel_first_appearance(components(n, i, j))


def graph_components(adjacency: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Connected components of a small symmetric boolean adjacency matrix (diagonal set): smallest member index.

    Min-label propagation with pointer jumping, in NumPy. ``scipy.sparse.csgraph.connected_components`` gives the
    same partition (the test suite checks it), but its input validation and sparse conversion cost about 0.3 ms
    per call, most of the Z-DBSCAN budget, while a frame's graph has at most a few hundred nodes.
    """
    n = adjacency.shape[0]
    labels = np.arange(n)
    for _ in range(n):
        new = np.where(adjacency, labels[None, :], n).min(axis=1)
        new = new[new]  # pointer jumping: follow each label to its own label
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def nearest_neighbour_distances(points: ArrayLike) -> NDArray[np.float64]:
    """Distance from each point to its nearest other point (empty for fewer than two points)."""
    pts = _points(points)
    if pts.shape[0] < 2:
        return np.zeros(0, dtype=np.float64)
    with _threadpools().limit(limits=1):  # see kmeans_sse_curve
        distances, _ = NearestNeighbors(n_neighbors=2).fit(pts).kneighbors(pts)
    return np.asarray(distances[:, 1], dtype=np.float64)


def dbscan_elbow_eps(points: ArrayLike) -> float:
    """Epsilon for DBSCAN: the elbow value of the ascending nearest-neighbour distances (Section III.C.2).

    Returns 0 for fewer than two points.
    """
    distances = np.sort(nearest_neighbour_distances(points))
    if distances.size == 0:
        return 0.0
    return float(distances[elbow_index(distances)])


def dbscan_elbow(points: ArrayLike) -> Labels:
    """DBSCAN (MinPts 1) with epsilon from :func:`dbscan_elbow_eps`."""
    return dbscan_min_pts_1(points, dbscan_elbow_eps(points))


def grid_cells(points: ArrayLike, image_width: float, image_height: float, columns: int, rows: int) -> Labels:
    """Grid clustering (Section III.C.3): one group per occupied cell of a ``columns`` x ``rows`` image grid.

    Raises
    ------
    MissingImageSizeError
        When the image size is unknown (not positive) and there are points.
    ConfigError
        When ``columns`` or ``rows`` is below 1.
    """
    pts = _points(points)
    if columns < 1 or rows < 1:
        raise ConfigError(f'grid needs at least 1 column and 1 row, got {columns} x {rows}')
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if image_width <= 0 or image_height <= 0:
        raise MissingImageSizeError(f'the grid method needs the image size, got {image_width} x {image_height}')
    col = np.clip(np.floor(pts[:, 0] / (image_width / columns)), 0, columns - 1).astype(np.int64)
    row = np.clip(np.floor(pts[:, 1] / (image_height / rows)), 0, rows - 1).astype(np.int64)
    return relabel_first_appearance(row * columns + col)


def _per_zone(zones: NDArray[np.int64], run: Callable[[NDArray[np.intp]], Labels]) -> Labels:
    """Run ``run(index_array) -> labels`` per zone (nearest zone first), offsetting labels across zones."""
    labels = np.zeros(zones.size, dtype=np.int64)
    offset = 0
    for zone in np.unique(zones):
        members = np.flatnonzero(zones == zone)
        zone_labels = run(members)
        labels[members] = np.asarray(zone_labels, dtype=np.int64) + offset
        offset += int(np.max(zone_labels)) + 1
    return relabel_first_appearance(labels)


def zone_dbscan(points: ArrayLike, widths: ArrayLike, zones: ArrayLike, eps_ratio: float) -> Labels:
    """Z-DBSCAN (Algorithm 4): per zone, DBSCAN with MinPts 1 and eps = mean box width in the zone x eps_ratio.

    Parameters
    ----------
    points
        (N, 2) foot points.
    widths
        Box width per point.
    zones
        Zone label per point (from :func:`zone_group_ros.grouping.zones.assign_zones`).
    eps_ratio
        The epsilon ratio.
    """
    pts = _points(points)
    w = np.asarray(widths, dtype=np.float64).reshape(-1)
    z = np.asarray(zones, dtype=np.int64).reshape(-1)
    if not pts.shape[0] == w.size == z.size:
        raise ValueError(f'points, widths and zones differ in length: {pts.shape[0]}, {w.size}, {z.size}')
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    # One graph for all zones: an edge needs both ends in the same zone and a distance within that zone's
    # epsilon. Its components are exactly the per-zone DBSCAN clusters, labelled apart across zones, at the cost
    # of one distance matrix and one components call instead of one per zone (small frames), or of one tree
    # per zone and one sparse components call (crowds).
    zone_ids, zone_of = np.unique(z, return_inverse=True)
    zone_of = zone_of.reshape(-1)
    zone_eps = np.array([w[zone_of == i].mean() for i in range(zone_ids.size)]) * eps_ratio
    n = pts.shape[0]
    if n < DENSE_BELOW:
        same_zone = zone_of[:, None] == zone_of[None, :]
        adjacency = same_zone & (cdist(pts, pts) <= zone_eps[zone_of][:, None])
        return relabel_first_appearance(graph_components(adjacency))
    found_i: list[NDArray[np.intp]] = []
    found_j: list[NDArray[np.intp]] = []
    for zone in range(zone_ids.size):
        members = np.flatnonzero(zone_of == zone)
        i, j = pairs_within(pts[members], float(zone_eps[zone]))
        found_i.append(members[i])
        found_j.append(members[j])
    return relabel_first_appearance(components(n, np.concatenate(found_i), np.concatenate(found_j)))


def zone_kmeans(points: ArrayLike, zones: ArrayLike, k_min: int, k_max: int) -> Labels:
    """Z-K-Means (Section IV.B): the elbow K-Means of :func:`kmeans_elbow` run per zone."""
    pts = _points(points)
    z = np.asarray(zones, dtype=np.int64).reshape(-1)
    if pts.shape[0] != z.size:
        raise ValueError(f'points and zones differ in length: {pts.shape[0]}, {z.size}')
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    return _per_zone(z, lambda m: kmeans_elbow(pts[m], k_min, k_max))
