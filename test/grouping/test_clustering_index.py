"""DBSCAN / Z-DBSCAN / ground-dbscan with a neighbour index (issue 21): the labels of today's dense code, and
the neighbour search against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist
from sklearn.cluster import DBSCAN

from zone_group_ros.bench.dense_reference import dense_dbscan_min_pts_1, dense_zone_dbscan, legacy_clustering
from zone_group_ros.bench.grouping import street_frame
from zone_group_ros.grouping.clustering import dbscan_elbow_eps, dbscan_min_pts_1, relabel_first_appearance, zone_dbscan
from zone_group_ros.grouping.groups import GroupingParams, foot_points, group_frame
from zone_group_ros.grouping.neighbours import pairs_within, pairs_within_heights


@pytest.mark.parametrize('n', [63, 64, 200, 1000])
def test_dbscan_with_a_tree_equals_the_dense_form_and_sklearn(n: int) -> None:
    rng = np.random.default_rng(n)
    pts = rng.uniform(0, 1000, size=(n, 2))
    pts[: n // 4] = np.round(pts[: n // 4] / 20) * 20   # duplicates and exact ties
    for eps in (0.0, 5.0, 20.0, dbscan_elbow_eps(pts)):
        got = dbscan_min_pts_1(pts, eps)
        assert got.tolist() == dense_dbscan_min_pts_1(pts, eps).tolist()
        want = DBSCAN(eps=eps * (1 + 1e-9) if eps > 0 else 1e-12, min_samples=1).fit(pts).labels_
        assert got.tolist() == relabel_first_appearance(want).tolist()


@pytest.mark.parametrize('n', [50, 200, 1000])
def test_zone_dbscan_and_ground_dbscan_with_a_tree_equal_the_dense_form(n: int) -> None:
    rng = np.random.default_rng(n + 1)
    params = GroupingParams()
    for index in range(3):
        frame = street_frame(n, rng, index)
        for method in ('z-dbscan', 'dbscan'):
            with legacy_clustering():
                want = group_frame(frame, params, method=method).labels.tolist()
            assert group_frame(frame, params, method=method).labels.tolist() == want
        ground = rng.uniform(-10, 10, size=(n, 2))
        ground[rng.random(n) < 0.1] = np.nan
        with legacy_clustering():
            want = group_frame(frame, params, method='ground-dbscan', ground=ground).labels.tolist()
        assert group_frame(frame, params, method='ground-dbscan', ground=ground).labels.tolist() == want


def test_zone_dbscan_direct_call_many_zones() -> None:
    rng = np.random.default_rng(5)
    frame = street_frame(500, rng)
    pts = foot_points(frame.pedestrians)
    widths = np.array([p.box.w for p in frame.pedestrians])
    zones = np.digitize(pts[:, 1], [600, 650, 700, 800])
    for ratio in (0.5, 1.5, 4.0):
        assert zone_dbscan(pts, widths, zones, ratio).tolist() == dense_zone_dbscan(pts, widths, zones, ratio).tolist()


def test_pairs_within_equal_brute_force() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 500, size=(300, 2))
    i, j = pairs_within(pts, 25.0)
    d = cdist(pts, pts)
    want = {(a, b) for a, b in zip(*np.nonzero(d <= 25.0), strict=True) if a < b}
    assert set(zip(i.tolist(), j.tolist(), strict=True)) == want


@pytest.mark.parametrize('min_ratio', [0.0, 0.7])
def test_pairs_within_heights_equal_brute_force(min_ratio: float) -> None:
    rng = np.random.default_rng(4)
    pts = rng.uniform(0, 1500, size=(400, 2))
    h = rng.uniform(30, 500, size=400)
    i, j = pairs_within_heights(pts, h, 1.35, min_ratio)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2) / ((h[:, None] + h[None]) / 2)
    ratio = np.minimum(h[:, None], h[None]) / np.maximum(h[:, None], h[None])
    ok = (d <= 1.35) & (ratio >= min_ratio)
    want = {(a, b) for a, b in zip(*np.nonzero(ok), strict=True) if a < b}
    assert set(zip(i.tolist(), j.tolist(), strict=True)) == want
    assert i.size == len(want)   # each pair once
