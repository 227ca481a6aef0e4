"""The scalable temporal grouping and association (issue 21) against today's dense code: same groups, same ids,
same evidence, on small random scenes with gaps, crossings and tracks that come and go; storage that shrinks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from zone_group_ros.bench.dense_reference import DenseAssociator, DenseTemporalGrouper
from zone_group_ros.bench.grouping import street_sequence
from zone_group_ros.grouping.association import AssociationParams, Associator, gated_assignment
from zone_group_ros.grouping.groups import GroupingParams
from zone_group_ros.grouping.temporal import TemporalGrouper, _match_groups, _same_cluster_pairs
from zone_group_ros.types import Box, Frame, Pedestrian

PARAMS = GroupingParams(method='temporal', horizon_ratio=0.0, pedestrian_classes=())


def random_scene(seed: int, people: int, keyframes: int, miss: float) -> list[Frame]:
    """People in loose groups walking on a 1920x1080 image; each is missed with probability ``miss`` per
    keyframe and some enter late or leave early (ids are the person's, for the ``given`` mode)."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform([100, 500], [1800, 1000], size=(people, 2))
    leader = rng.integers(0, max(1, people // 2), size=people)
    offset = rng.normal(0, 60, size=(people, 2))
    pos = centre[leader] + offset
    vel = rng.normal(0, 40, size=(people, 2))[leader] + rng.normal(0, 8, size=(people, 2))
    height = rng.uniform(80, 200, size=people)
    enter = rng.integers(0, keyframes // 2, size=people)
    leave = rng.integers(keyframes // 2, keyframes + 1, size=people)
    frames = []
    for k in range(keyframes):
        peds = []
        for i in range(people):
            if not enter[i] <= k < leave[i] or rng.random() < miss:
                continue
            x, y = pos[i] + vel[i] * 0.4 * k + rng.normal(0, 3, size=2)
            h = height[i]
            peds.append(Pedestrian(i, Box(float(x - 0.2 * h), float(y - h), float(0.4 * h), float(h))))
        rng.shuffle(peds)  # type: ignore[arg-type]
        frames.append(Frame(k, peds, 1920, 1080))
    return frames


def run_both(frames: list[Frame], params: GroupingParams, pair_radius: float) -> list[tuple[list[int], list[int]]]:
    # the dense reference is the code before tracks through misses (issue 20): assoc_keep_missed 0 is that exactly
    params = replace(params, assoc_keep_missed=0)
    sparse, dense = TemporalGrouper(params, pair_radius=pair_radius), DenseTemporalGrouper(params)
    out = []
    for k, f in enumerate(frames):
        t = 0.4 * k + (0.1 if k % 5 == 3 else 0.0)   # uneven steps
        a, b = sparse.update(f, t), dense.update(f, t)
        assert a.association.track_ids.tolist() == b.association.track_ids.tolist(), f'track ids differ at {k}'
        assert np.allclose(a.association.velocities, b.association.velocities)
        out.append((a.grouping.labels.tolist(), b.grouping.labels.tolist()))
        ids = a.association.track_ids.tolist()
        for x in ids[:6]:
            for y in ids[:6]:
                assert sparse.evidence(x, y) == pytest.approx(dense.evidence(x, y), abs=1e-9)
    return out


@pytest.mark.parametrize('mode', ['associate', 'given'])
@pytest.mark.parametrize('seed', range(6))
def test_exact_rule_equals_the_dense_grouping(seed: int, mode: str) -> None:
    """With every base-cluster pair counted (pair_radius inf: today's rule) the groups are today's (and the
    track ids and evidence, checked in run_both); group ids too, except where the dense matching had a tie
    (two clusters with the same claim on one old group, as when a pair splits: both codes pick one arbitrarily,
    see test_group_matching_equals_the_dense_matching), after which ids may differ by a relabelling."""
    params = GroupingParams(method='temporal', horizon_ratio=0.0, pedestrian_classes=(), track_ids=mode)
    frames = random_scene(seed, people=int(8 + 6 * seed), keyframes=40, miss=0.15)
    for k, (mine, theirs) in enumerate(run_both(frames, params, math.inf)):
        assert _partition(mine) == _partition(theirs), f'keyframe {k}'


def test_exact_rule_equals_the_dense_grouping_above_the_dense_size() -> None:
    """80 people: the neighbour-index paths (trees, sparse association) run, still today's results."""
    frames = random_scene(11, people=80, keyframes=25, miss=0.1)
    for k, (mine, theirs) in enumerate(run_both(frames, PARAMS, math.inf)):
        assert _partition(mine) == _partition(theirs), f'keyframe {k}'


def test_group_matching_equals_the_dense_matching() -> None:
    """Cluster -> old group matching on the admissible pairs only = today's full-matrix assignment, on random
    instances without ties (with a tie both are arbitrary and may pick differently)."""
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(400):
        n = int(rng.integers(2, 30))
        labels = relabel(rng.integers(0, max(1, n // 2), size=n))
        previous = np.where(rng.random(n) < 0.8, rng.integers(0, max(1, n // 2), size=n), -1)
        sizes = np.bincount(labels)
        groups = {int(g): (0.0, int((previous == g).sum()) + int(rng.integers(0, 2))) for g in np.unique(previous)}
        seen = previous >= 0
        if not seen.any():
            continue
        gids, col = np.unique(previous[seen], return_inverse=True)
        shared = np.zeros((sizes.size, gids.size))
        np.add.at(shared, (labels[seen], col), 1.0)
        known = np.array([groups[int(g)][1] for g in gids], dtype=np.float64)
        admissible = 2.0 * shared >= np.maximum(sizes[:, None], known[None, :])
        score = np.where(admissible, shared + shared / (sizes[:, None] + known[None, :] - shared), 0.0)
        tied = any(len(set(np.round(v[v > 0], 12))) < int((v > 0).sum()) for v in (*score, *score.T))
        if tied:
            continue
        rows, cols = linear_sum_assignment(score, maximize=True)
        want = {int(r): int(gids[c]) for r, c in zip(rows, cols, strict=True) if admissible[r, c]}
        assert _match_groups(labels, previous, sizes, groups) == want
        checked += 1
    assert checked > 100


def relabel(values: np.ndarray) -> np.ndarray:
    return np.unique(values, return_inverse=True)[1].reshape(-1).astype(np.int64)


def test_default_pair_radius_keeps_the_groups_on_the_street_model() -> None:
    """The default (base-cluster pairs within the split distance) on 150 walking people: today's partitions."""
    rng = np.random.default_rng(3)
    frames = street_sequence(150, rng, 30)
    for k, (mine, theirs) in enumerate(run_both(frames, GroupingParams(), PARAMS.temporal_split_distance)):
        assert _partition(mine) == _partition(theirs), f'keyframe {k}'


def _partition(labels: list[int]) -> set[frozenset[int]]:
    groups: dict[int, set[int]] = {}
    for i, g in enumerate(labels):
        groups.setdefault(g, set()).add(i)
    return {frozenset(v) for v in groups.values()}


def test_storage_shrinks_after_a_crowd_leaves() -> None:
    """A 600-person burst in a 10-person scene: the evidence store is back to its size before within
    assoc_max_age after they leave (no capacity that only grows)."""
    rng = np.random.default_rng(0)
    small, crowd = street_sequence(10, rng, 60), street_sequence(600, rng, 3)
    grouper = TemporalGrouper(GroupingParams())
    sizes = []
    for k in range(60):
        frame = small[k]
        if 20 <= k < 23:
            extra = [Pedestrian(1000 + p.id, p.box) for p in crowd[k - 20].pedestrians]
            frame = Frame(k, list(frame.pedestrians) + extra, 1920, 1080)
        grouper.update(frame, k / 3.0)
        sizes.append(grouper.state_bytes())
    assert max(sizes[20:23]) > 20 * sizes[19]
    assert sizes[-1] <= 2 * sizes[19] + 4096


def test_gated_assignment_equals_the_full_assignment() -> None:
    """Per-part assignment = the full one."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        n, m = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        cost = rng.uniform(0, 1, size=(n, m))
        admissible = rng.random((n, m)) < 0.3
        if not admissible.any():
            continue
        rows, cols = linear_sum_assignment(np.where(admissible, cost, 1e9))
        want = sorted((int(r), int(c)) for r, c in zip(rows, cols, strict=True) if admissible[r, c])
        r, c = np.nonzero(admissible)
        got = sorted(gated_assignment(n, m, r.astype(np.intp), c.astype(np.intp), cost[r, c]))
        assert got == want


def test_gated_assignment_by_parts_equals_the_full_assignment() -> None:
    """Above the dense size (the per-part path): many parts of all sizes, each solved on its own block."""
    rng = np.random.default_rng(4)
    for density in (0.002, 0.01, 0.03, 0.1):
        for _ in range(10):
            n, m = int(rng.integers(70, 160)), int(rng.integers(70, 160))
            cost = rng.uniform(0, 1, size=(n, m))
            admissible = rng.random((n, m)) < density
            if not admissible.any():
                continue
            rows, cols = linear_sum_assignment(np.where(admissible, cost, 1e9))
            want = sorted((int(r), int(c)) for r, c in zip(rows, cols, strict=True) if admissible[r, c])
            r, c = np.nonzero(admissible)
            shuffle = rng.permutation(r.size)
            r, c = r[shuffle], c[shuffle]
            got = sorted(gated_assignment(n, m, r.astype(np.intp), c.astype(np.intp), cost[r, c]))
            assert got == want


def test_sparse_association_equals_the_dense_one_in_a_crowd() -> None:
    rng = np.random.default_rng(2)
    frames = street_sequence(400, rng, 8)
    mine, theirs = Associator(AssociationParams()), DenseAssociator(AssociationParams())
    for k, f in enumerate(frames):
        peds = list(f.pedestrians)
        rng.shuffle(peds)  # type: ignore[arg-type]
        peds = peds[:380]
        a, b = mine.update(peds, k / 3.0), theirs.update(peds, k / 3.0)
        assert a.track_ids.tolist() == b.track_ids.tolist()


def test_same_cluster_pairs() -> None:
    labels = np.array([2, 0, 2, 1, 0, 2])
    i, j = _same_cluster_pairs(labels)
    assert sorted(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 2), (0, 5), (1, 4), (2, 5)]
    assert _same_cluster_pairs(np.array([0, 1, 2]))[0].size == 0
