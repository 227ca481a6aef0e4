"""The five clustering methods and the elbow rule, on hand-worked point sets."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components
from sklearn.cluster import DBSCAN

from zone_group_ros.errors import ConfigError, MissingImageSizeError
from zone_group_ros.grouping.clustering import (
    dbscan_elbow,
    dbscan_elbow_eps,
    dbscan_min_pts_1,
    elbow_index,
    graph_components,
    grid_cells,
    kmeans_elbow,
    kmeans_sse_curve,
    nearest_neighbour_distances,
    relabel_first_appearance,
    zone_dbscan,
    zone_kmeans,
)

# The paper's Fig. 7 situation as foot points: a near pair A, B (box width 100) at y 1000; C (width 40) at y 900,
# between A and B in x; a mid pair D, E at y 900; a far pair F, G (width 20) at y 700.
FIG7 = np.array([[400, 1000], [520, 1000], [460, 900], [1400, 900], [1440, 900], [1000, 700], [1020, 700]], float)
FIG7_WIDTHS = np.array([100, 100, 40, 40, 40, 20, 20], float)
FIG7_ZONES = np.array([0, 0, 1, 1, 1, 2, 2])


def test_relabel_first_appearance() -> None:
    assert relabel_first_appearance([5, 5, 2, 7, 2]).tolist() == [0, 0, 1, 2, 1]
    assert relabel_first_appearance([]).tolist() == []


@pytest.mark.parametrize('values,expected', [
    ([100, 20, 10, 5, 4], 1),          # SSE: sharp bend at the second k
    ([100, 90, 80, 10, 5, 4], 3),      # bend later
    ([20, 20, 40, 40, 116.6, 116.6, 116.6], 4),
    ([1, 2, 3, 4], 0),                 # straight: no elbow -> first
    ([3, 3, 3], 0),                    # flat
    ([7, 1], 0),                       # fewer than three points
    ([5], 0),
])
def test_elbow_index(values: list[float], expected: int) -> None:
    assert elbow_index(values) == expected


def test_elbow_index_hand_computed_distances() -> None:
    # [100, 20, 10, 5, 4] scaled: y = [0, .833, .9375, .990, 1] at x = [0, .25, .5, .75, 1];
    # |x - y| = [0, .583, .4375, .240, 0] -> index 1.
    y = np.array([100, 20, 10, 5, 4], float)
    yn = (y - 100) / (4 - 100)
    assert np.argmax(np.abs(np.linspace(0, 1, 5) - yn)) == 1 == elbow_index(y)


def test_nearest_neighbour_distances_fig7() -> None:
    d = nearest_neighbour_distances(FIG7)
    np.testing.assert_allclose(d, [116.619038, 116.619038, 116.619038, 40, 40, 20, 20], rtol=1e-6)


def test_dbscan_elbow_merges_the_fig7_depth_pair() -> None:
    # Sorted NN distances [20, 20, 40, 40, 116.6, 116.6, 116.6]: elbow at index 4 -> eps = 116.6 = |AC| = |BC|,
    # so C (a farther pedestrian) joins A and B although |AB| = 120 > eps.
    assert dbscan_elbow_eps(FIG7) == pytest.approx(np.hypot(60, 100))
    assert dbscan_elbow(FIG7).tolist() == [0, 0, 0, 1, 1, 2, 2]


def test_zone_dbscan_separates_the_fig7_depth_pair() -> None:
    # eps per zone with ratio 1.5: zone 0: 150 (|AB| = 120 joins), zone 1: 60 (|DE| = 40 joins, C alone),
    # zone 2: 30 (|FG| = 20 joins).
    assert zone_dbscan(FIG7, FIG7_WIDTHS, FIG7_ZONES, 1.5).tolist() == [0, 0, 1, 2, 2, 3, 3]
    # Ratio 1.0: zone 0 eps 100 < 120 splits A and B.
    assert zone_dbscan(FIG7, FIG7_WIDTHS, FIG7_ZONES, 1.0).tolist() == [0, 1, 2, 3, 3, 4, 4]


def test_zone_labels_never_shared_across_zones() -> None:
    # Identical points in two zones stay apart.
    pts = np.array([[10, 10], [10, 10], [10, 10]], float)
    assert zone_dbscan(pts, [5, 5, 5], [0, 1, 0], 100.0).tolist() == [0, 1, 0]
    assert zone_kmeans(pts, [0, 1, 0], 1, 4).tolist() == [0, 1, 0]


def test_dbscan_min_pts_1_equals_sklearn_dbscan() -> None:
    rng = np.random.default_rng(3)
    for trial in range(20):
        pts = rng.uniform(0, 500, (int(rng.integers(1, 60)), 2))
        eps = float(rng.uniform(5, 80))
        ours = dbscan_min_pts_1(pts, eps)
        theirs = relabel_first_appearance(DBSCAN(eps=eps, min_samples=1).fit(pts).labels_)
        assert ours.tolist() == theirs.tolist(), trial


def test_graph_components_equal_scipy() -> None:
    rng = np.random.default_rng(5)
    for trial in range(30):
        n = int(rng.integers(1, 80))
        upper = rng.random((n, n)) < rng.uniform(0.0, 0.1)
        adjacency = upper | upper.T | np.eye(n, dtype=bool)
        ours = relabel_first_appearance(graph_components(adjacency))
        theirs = relabel_first_appearance(connected_components(adjacency, directed=False)[1])
        assert ours.tolist() == theirs.tolist(), trial


def test_graph_components_long_chain_in_shuffled_order() -> None:
    # A path through 200 nodes visited in random order: the worst case for label propagation.
    order = np.random.default_rng(1).permutation(200)
    adjacency = np.eye(200, dtype=bool)
    adjacency[order[:-1], order[1:]] = adjacency[order[1:], order[:-1]] = True
    assert graph_components(adjacency).tolist() == [0] * 200
    assert graph_components(np.eye(3, dtype=bool)).tolist() == [0, 1, 2]


def test_dbscan_edge_cases() -> None:
    assert dbscan_elbow(np.zeros((0, 2))).tolist() == []
    assert dbscan_elbow([[3.0, 4.0]]).tolist() == [0]
    assert dbscan_elbow_eps([[3.0, 4.0]]) == 0.0
    # Two points: eps is their distance, so they join.
    assert dbscan_elbow([[0.0, 0.0], [300.0, 400.0]]).tolist() == [0, 0]
    # Duplicates: eps 0 still joins them.
    assert dbscan_elbow([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]).tolist() == [0, 0, 0]


def test_kmeans_elbow_picks_the_number_of_clear_clusters() -> None:
    # Five tight clusters of three points, far apart: SSE over k = 2..8 falls steeply until k = 5.
    centres = np.array([[0, 0], [1000, 0], [0, 1000], [1000, 1000], [500, 2000]], float)
    offsets = np.array([[0, 0], [3, 0], [0, 3]], float)
    pts = (centres[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
    ks, sse, _ = kmeans_sse_curve(pts, 2, 8)
    assert ks == [2, 3, 4, 5, 6, 7, 8]
    assert elbow_index(sse) == 3
    assert kmeans_elbow(pts, 2, 8).tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4]


def test_kmeans_is_deterministic() -> None:
    pts = np.random.default_rng(0).uniform(0, 1000, (40, 2))
    assert kmeans_elbow(pts, 4, 8).tolist() == kmeans_elbow(pts, 4, 8).tolist()


def test_kmeans_window_clipped_to_distinct_points() -> None:
    # Three distinct points with window 4..8: k = 3, each alone.
    assert kmeans_sse_curve([[0, 0], [10, 0], [0, 10]], 4, 8)[0] == [3]
    assert kmeans_elbow([[0, 0], [10, 0], [0, 10]], 4, 8).tolist() == [0, 1, 2]
    # Duplicates count once: two distinct points -> at most k = 2.
    assert kmeans_sse_curve([[0, 0], [0, 0], [5, 5]], 1, 8)[0] == [1, 2]
    assert kmeans_elbow([[0, 0], [0, 0], [0, 0]], 4, 8).tolist() == [0, 0, 0]
    assert kmeans_elbow(np.zeros((0, 2)), 4, 8).tolist() == []


def test_kmeans_bad_window() -> None:
    with pytest.raises(ConfigError, match=r'k window must satisfy 1 <= k_min <= k_max, got 5..3'):
        kmeans_sse_curve([[0, 0], [1, 1]], 5, 3)


def test_zone_kmeans_fig7() -> None:
    # Per zone with window 1..4: zone 0 {A, B} (2 points: candidates k = 1, 2, fewer than 3 -> first, k = 1),
    # zone 1 {C, D, E}: SSE k=1..3 = [615200, 800, 0] -> elbow at k = 2: {C}, {D, E}; zone 2 {F, G} -> k = 1.
    assert zone_kmeans(FIG7, FIG7_ZONES, 1, 4).tolist() == [0, 0, 1, 2, 2, 3, 3]


def test_grid_cells() -> None:
    # 1920 x 1080 in 4 columns x 7 rows: cells 480 x 154.29 px.
    # (400, 1000) -> col 0, row 6; (520, 1000) -> col 1, row 6; (470, 990) -> col 0, row 6 (joins the first);
    # (1920, 1080) on the corner -> clipped into col 3, row 6; (-5, 10) -> clipped into col 0, row 0.
    pts = [[400, 1000], [520, 1000], [470, 990], [1920, 1080], [-5, 10]]
    assert grid_cells(pts, 1920, 1080, 4, 7).tolist() == [0, 1, 0, 2, 3]
    # One cell holds everybody.
    assert grid_cells(pts, 1920, 1080, 1, 1).tolist() == [0, 0, 0, 0, 0]


def test_grid_needs_image_size_and_cells() -> None:
    with pytest.raises(MissingImageSizeError, match=r'the grid method needs the image size, got 0 x 1080'):
        grid_cells([[1, 1]], 0, 1080, 4, 7)
    with pytest.raises(ConfigError, match=r'grid needs at least 1 column and 1 row, got 0 x 7'):
        grid_cells([[1, 1]], 100, 100, 0, 7)
    assert grid_cells(np.zeros((0, 2)), 0, 0, 4, 7).tolist() == []


def test_bad_point_shape() -> None:
    with pytest.raises(ValueError, match=r'points must be an \(N, 2\) array, got shape \(3,\)'):
        dbscan_elbow([1.0, 2.0, 3.0])
