"""Neighbour search for crowds: the pairs of points that can be related, without an n x n array.

Every stage that compares pedestrians (Z-DBSCAN, DBSCAN, the temporal grouping's pair evidence, the association's
gate) only ever links points a bounded distance apart. :func:`pairs_within` finds the pairs within a fixed
distance with ``scipy.spatial.cKDTree``; :func:`pairs_within_heights` the pairs within a distance given in mean
box heights (the scale the temporal grouping and the association use), with one tree per height band, so a
crowd's small far-away people are not compared with the radius of the tall near ones. :func:`components` is
``scipy.sparse.csgraph.connected_components`` on an edge list.

Small inputs keep the dense form where it is faster (the trees' set-up costs about 20-50 us): below
:data:`DENSE_BELOW` points the callers use a distance matrix.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

#: Below this many points a full distance matrix is cheaper than a tree (measured on the street model: the two
#: cross near 60-100 points).
DENSE_BELOW = 64

Pairs = tuple[NDArray[np.intp], NDArray[np.intp]]


def euclidean(points: NDArray[np.float64], i: NDArray[np.intp], j: NDArray[np.intp]) -> NDArray[np.float64]:
    """Distance of the pairs ``(i, j)``: ``sqrt(dx * dx + dy * dy)``, bit for bit what ``cdist`` and
    ``np.linalg.norm(..., axis=-1)`` give for 2-D points (so thresholds decide exactly as the dense code did)."""
    # per column: a 1-D gather is several times cheaper than gathering (N, 2) rows (same values, same bits)
    x, y = points[:, 0], points[:, 1]
    dx, dy = x[i] - x[j], y[i] - y[j]
    return np.sqrt(dx * dx + dy * dy)


def all_pairs(n: int) -> Pairs:
    """Every pair ``i < j`` of ``n`` points."""
    i, j = np.triu_indices(n, k=1)
    return i.astype(np.intp), j.astype(np.intp)


def pairs_within(points: NDArray[np.float64], radius: float) -> Pairs:
    """Pairs ``i < j`` at most ``radius`` apart (exactly: candidates from a tree with a little slack, then
    :func:`euclidean` decides)."""
    n = points.shape[0]
    if n < 2 or not radius >= 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if not math.isfinite(radius):
        return all_pairs(n)
    found = cKDTree(points).query_pairs(radius * (1.0 + 1e-9) + 1e-12, output_type='ndarray')
    i, j = found[:, 0].astype(np.intp), found[:, 1].astype(np.intp)
    keep = euclidean(points, i, j) <= radius
    return i[keep], j[keep]


def pairs_within_heights(points: NDArray[np.float64], heights: NDArray[np.float64], radius: float,
                         min_ratio: float = 0.0) -> Pairs:
    """Pairs ``i < j`` whose distance is at most ``radius`` mean box heights (``(h_i + h_j) / 2``) and whose
    height ratio (smaller / larger) is at least ``min_ratio``.

    A superset is found per height band (heights within a factor 2 of each other): the pairs within ``radius``
    times the band's tallest height among the band's points (``cKDTree.query_pairs``) and between them and the
    points of the bands below that ``min_ratio`` allows (the next one only for ``min_ratio >= 0.5``;
    ``cKDTree.sparse_distance_matrix``) cover every pair whose taller member is in the band, each once; the exact
    tests then keep the pairs within their own mean height and height ratio.
    """
    n = points.shape[0]
    if n < 2:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if not math.isfinite(radius):
        i, j = all_pairs(n)
    else:
        band = np.floor(np.log2(heights / heights.min())).astype(np.int64)
        reach = int(band.max()) + 1 if min_ratio <= 0 else math.ceil(math.log2(1.0 / min_ratio))
        found_i: list[NDArray[np.intp]] = []
        found_j: list[NDArray[np.intp]] = []
        for b in np.unique(band).tolist():
            # the pairs whose taller member is in band b: within the band, and from the band to the shorter
            # bands it can reach (two trees: searching one tree of both found the shorter bands' own pairs
            # again, with this band's larger radius, only to drop them)
            tall = np.flatnonzero(band == b)
            short = np.flatnonzero((band < b) & (band >= b - reach))
            reach_px = radius * float(heights[tall].max()) * (1.0 + 1e-9)
            tall_tree = cKDTree(points[tall])
            if tall.size >= 2:
                hits = tall_tree.query_pairs(reach_px, output_type='ndarray')
                a, c = tall[hits[:, 0]], tall[hits[:, 1]]
                found_i.append(np.minimum(a, c))
                found_j.append(np.maximum(a, c))
            if short.size:
                cross = tall_tree.sparse_distance_matrix(cKDTree(points[short]), reach_px, output_type='ndarray')
                a, c = tall[cross['i']], short[cross['j']]
                found_i.append(np.minimum(a, c))
                found_j.append(np.maximum(a, c))
        if not found_i:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        i, j = np.concatenate(found_i).astype(np.intp), np.concatenate(found_j).astype(np.intp)
    h_i, h_j = heights[i], heights[j]
    keep = euclidean(points, i, j) / ((h_i + h_j) / 2.0) <= radius
    if min_ratio > 0:
        keep &= np.minimum(h_i, h_j) / np.maximum(h_i, h_j) >= min_ratio
    return i[keep], j[keep]


def components(n: int, i: NDArray[np.intp], j: NDArray[np.intp]) -> NDArray[np.intp]:
    """Connected components of the graph on ``n`` nodes with edges ``(i, j)``: one label per node, components
    numbered in order of their smallest node (``scipy.sparse.csgraph.connected_components``; below
    :data:`DENSE_BELOW` nodes min-label propagation on a boolean matrix, as sparse-matrix set-up alone costs
    about 0.3 ms)."""
    if n < DENSE_BELOW:
        adjacency = np.eye(n, dtype=bool)
        adjacency[i, j] = adjacency[j, i] = True
        labels = np.arange(n)
        for _ in range(n):
            new = np.where(adjacency, labels[None, :], n).min(axis=1)
            new = new[new]
            if np.array_equal(new, labels):
                break
            labels = new
        return np.unique(labels, return_inverse=True)[1].reshape(-1).astype(np.intp)
    graph = coo_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n, n)).tocsr()
    _, components = connected_components(graph, directed=False)
    return np.asarray(components, dtype=np.intp)
