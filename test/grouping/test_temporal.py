"""Temporal grouping and pedestrian association (ROS-free): crossings, occlusion gaps, brief meetings, splits,
causality, persistent ids, parameter validation, and the tracker keeping persistent group ids."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping.association import AssociationParams, Associator
from zone_group_ros.grouping.groups import GroupingParams, group_frame
from zone_group_ros.grouping.temporal import TemporalGrouper, group_sequence
from zone_group_ros.tracking.group_tracker import GroupTracker, TrackingConfig
from zone_group_ros.types import Box, Frame, Group, Pedestrian

H = 100.0          # box height (px); widths 40
DT = 0.5           # seconds between keyframes
PARAMS = GroupingParams(method='temporal', horizon_ratio=0.0, pedestrian_classes=())   # temporal defaults


def ped(pid: int, foot_x: float, foot_y: float, h: float = H) -> Pedestrian:
    return Pedestrian(pid, Box(foot_x - 0.2 * h, foot_y - h, 0.4 * h, h))


def frame(i: int, peds: list[Pedestrian]) -> Frame:
    return Frame(i, peds, 1920, 1080)


def together(result: object, a: int, b: int) -> bool:
    labels = result.grouping.label_map()  # type: ignore[attr-defined]
    return labels[a] == labels[b]


# ---------------------------------------------------------------- association

def test_association_keeps_identities_through_a_crossing() -> None:
    """Two people walk towards each other on the same line and cross; input ids are shuffled every frame."""
    assoc = Associator(AssociationParams())
    rng = np.random.default_rng(0)
    first: dict[str, int] = {}
    order = np.arange(2)
    out = None
    for i in range(21):
        a = (200.0 + 40.0 * i, 600.0)      # 80 px/s to the right
        b = (1000.0 - 40.0 * i, 610.0)     # 80 px/s to the left; they meet at i = 10
        order = rng.permutation(2)
        peds = [ped(int(rng.integers(1000)) + k * 1000, *(a, b)[o]) for k, o in enumerate(order)]
        out = assoc.update(peds, i * DT)
        ids = {('a', 'b')[o]: int(out.track_ids[k]) for k, o in enumerate(order)}
        if i == 0:
            first = ids
        assert ids == first, f'identities swapped at keyframe {i}'
    assert out is not None
    vel = {('a', 'b')[o]: float(out.velocities[k, 0]) for k, o in enumerate(order)}
    assert vel['a'] == pytest.approx(80.0) and vel['b'] == pytest.approx(-80.0)


def test_association_bridges_an_occlusion_gap_and_forgets_after_max_age() -> None:
    assoc = Associator(AssociationParams(max_age=2.0))
    ids = []
    for i in range(12):
        if 4 <= i <= 6:          # hidden for three keyframes (1.5 s), still walking at 60 px/s
            out = assoc.update([], i * DT)
            continue
        out = assoc.update([ped(7, 300.0 + 30.0 * i, 500.0)], i * DT)
        ids.append(int(out.track_ids[0]))
    assert len(set(ids)) == 1
    assert out.velocities[0, 0] == pytest.approx(60.0)
    # unseen at keyframes 2.5 s after its last sighting (> max_age): dropped, so it comes back as a new track
    assoc.update([], 12 * DT)
    assert assoc.update([], 16 * DT).dropped == (ids[0],)
    out = assoc.update([ped(7, 300.0 + 30.0 * 18, 500.0)], 18 * DT)
    assert int(out.track_ids[0]) != ids[0]


def test_given_mode_keeps_input_ids_and_measures_pixels_per_second() -> None:
    assoc = Associator(AssociationParams(mode='given'))
    assoc.update([ped(42, 100.0, 500.0), ped(7, 900.0, 500.0)], 10.0)
    out = assoc.update([ped(7, 890.0, 505.0), ped(42, 120.0, 500.0)], 10.25)
    assert out.track_ids.tolist() == [7, 42]
    np.testing.assert_allclose(out.velocities, [[-40.0, 20.0], [80.0, 0.0]])
    assert out.velocity_valid.tolist() == [True, True]
    with pytest.raises(ValueError, match='appears twice'):
        assoc.update([ped(1, 0.0, 500.0), ped(1, 50.0, 500.0)], 11.0)


def test_time_must_not_go_back() -> None:
    grouper = TemporalGrouper(PARAMS)
    grouper.update(frame(1, [ped(1, 100.0, 500.0)]), 5.0)
    with pytest.raises(ValueError, match='went back'):
        grouper.update(frame(2, [ped(1, 100.0, 500.0)]), 4.0)
    grouper.reset()
    assert grouper.update(frame(2, [ped(1, 100.0, 500.0)]), 4.0).grouping.groups


# ---------------------------------------------------------------- temporal grouping

def test_a_pair_walking_together_is_a_group_with_a_persistent_id() -> None:
    grouper = TemporalGrouper(PARAMS)
    gids = []
    for i in range(20):
        x = 200.0 + 40.0 * i
        result = grouper.update(frame(i, [ped(1, x, 600.0), ped(2, x + 60.0, 605.0), ped(3, 1700.0, 900.0)]), i * DT)
        if i >= 2:
            assert together(result, 1, 2) and not together(result, 1, 3)
            gids.append(result.grouping.label_map()[1])
    assert len(set(gids)) == 1


def test_people_who_meet_for_one_keyframe_are_not_a_group() -> None:
    """A and B walk separately (far apart) and pass each other in opposite directions once; the single-frame
    base method (Z-DBSCAN) does group them on the meeting keyframe."""
    grouper = TemporalGrouper(PARAMS)
    for i in range(21):
        a, b = ped(1, 200.0 + 40.0 * i, 600.0), ped(2, 1000.0 - 40.0 * i, 600.0)
        result = grouper.update(frame(i, [a, b]), i * DT)
        if i == 10:   # the same spot
            base = group_frame(frame(i, [a, b]), PARAMS, method='z-dbscan')
            assert base.labels[0] == base.labels[1]
        assert not together(result, 1, 2), f'grouped at keyframe {i}'


def test_a_standing_stranger_passed_for_one_keyframe_is_not_joined() -> None:
    """Same direction, given ids: B stands, A (seen apart for 4 s) stands next to B for one keyframe, then leaves."""
    grouper = TemporalGrouper(replace(PARAMS, track_ids='given'))
    for i in range(12):
        ax = 300.0 if i != 8 else 1030.0
        result = grouper.update(frame(i, [ped(1, ax, 600.0), ped(2, 1000.0, 600.0)]), i * DT)
        assert not together(result, 1, 2), f'grouped at keyframe {i}'


@pytest.mark.parametrize('speed', [40.0, 100.0])
def test_a_group_that_splits_is_split_within_a_bounded_number_of_keyframes(speed: float) -> None:
    """A and B walk together for 10 s, then B turns away at ``speed`` px/s (0.4 or 1 box heights per second)."""
    grouper = TemporalGrouper(PARAMS)
    split_at = 20
    first_apart = None
    for i in range(40):
        x = 200.0 + 40.0 * i
        bx = x + 60.0
        by = 600.0 + (speed * DT * (i - split_at) if i > split_at else 0.0)
        result = grouper.update(frame(i, [ped(1, x, 600.0), ped(2, bx, by)]), i * DT)
        if 2 <= i <= split_at:
            assert together(result, 1, 2), f'not together at keyframe {i}'
        elif first_apart is None and not together(result, 1, 2):
            first_apart = i
    assert first_apart is not None
    # bound: by temporal_split_distance (3 heights, from 0.6 heights apart: 2.4 heights to go at speed / H per s)
    bound = math.ceil(3.0 * H / (speed * DT)) + 1
    assert first_apart - split_at <= bound


def random_sequence(seed: int, frames: int = 14) -> dict[int, Frame]:
    """People in small groups walking across a view, with noise, entries and exits."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform([0, 400], [1500, 1000], size=(6, 2))
    vel = rng.uniform(-60, 60, size=(6, 2))
    out = {}
    for i in range(frames):
        peds = []
        for g in range(6):
            for m in range(int(rng.integers(1, 4)) if i == 0 else 2):
                if rng.random() < 0.1:
                    continue   # missed this keyframe
                x, y = starts[g] + vel[g] * i * DT + np.array([70.0 * m, 5.0 * m]) + rng.normal(0, 3, 2)
                peds.append(ped(10 * g + m, float(x), float(y), H * (0.6 + y / 1500)))
        out[i] = frame(i, peds)
    return out


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), cut=st.integers(0, 13))
def test_causality_frames_up_to_t_give_the_groups_at_t(seed: int, cut: int) -> None:
    frames = random_sequence(seed)
    whole = group_sequence(frames, PARAMS, 1.0 / DT)
    prefix = group_sequence({n: f for n, f in frames.items() if n <= cut}, PARAMS, 1.0 / DT)
    assert prefix[cut].grouping.label_map() == whole[cut].grouping.label_map()
    assert prefix[cut].association.track_ids.tolist() == whole[cut].association.track_ids.tolist()


@pytest.mark.parametrize('name', ['temporal_tau', 'temporal_prior', 'temporal_current_weight', 'temporal_max_dt',
                                  'temporal_base_weight', 'temporal_max_distance', 'temporal_companion_distance',
                                  'temporal_min_height_ratio',
                                  'temporal_max_speed_diff', 'temporal_link_threshold', 'temporal_split_distance',
                                  'assoc_gate', 'assoc_gate_speed', 'assoc_min_height_ratio', 'assoc_max_age',
                                  'assoc_velocity_tau'])
@pytest.mark.parametrize('value', [math.nan, math.inf, -1.0])
def test_every_temporal_parameter_is_validated(name: str, value: float) -> None:
    with pytest.raises(ConfigError, match=name):
        GroupingParams(**{name: value})  # type: ignore[arg-type]


def test_bad_modes_are_refused_and_group_frame_points_to_the_grouper() -> None:
    with pytest.raises(ConfigError, match=r"^track_ids must be one of associate, given, got 'guess'$"):
        GroupingParams(track_ids='guess')
    with pytest.raises(ConfigError, match=r"^temporal_base_method must be one of kmeans, dbscan, grid, z-kmeans, z-dbscan, got 'temporal'$"):
        GroupingParams(temporal_base_method='temporal')
    with pytest.raises(ConfigError, match='TemporalGrouper'):
        group_frame(frame(0, [ped(1, 10.0, 500.0)]), PARAMS)


# ---------------------------------------------------------------- the tracker keeps persistent ids

def test_tracker_keeps_the_group_ids_of_a_persistent_method() -> None:
    class Still:
        def init(self, image: np.ndarray, box: Box) -> None:
            self.box = box

        def update(self, image: np.ndarray) -> Box:
            return self.box

    image = np.zeros((240, 320, 3), np.uint8)
    a, b = Group(17, Box(10, 10, 20, 40), (0, 1)), Group(4, Box(200, 50, 30, 60), (2,))
    for method, expected in (('temporal', [[17, 4], [17, 4, 9]]), ('z-dbscan', [[0, 1], [0, 1, 2]])):
        tr = GroupTracker(TrackingConfig(keyframe_interval=1, scale=1.0, threads=1, buffer_size=30), lambda backend, scale: Still())
        out = tr.on_frame(100.0, image) + tr.on_keyframe_groups(100.0, [a, b], method)
        # next keyframe: the members changed (the tracker's member matching would still pair them) and a new group
        a2, b2 = replace(a, member_ids=(5, 6)), replace(b, member_ids=(7,))
        c = Group(9, Box(100, 100, 20, 40), (8,))
        out += tr.on_frame(100.1, image) + tr.on_keyframe_groups(100.1, [b2, a2, c], method)
        got = [sorted(tg.group.id for tg in o.groups) for o in out]
        assert got == [sorted(e) for e in expected], method


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 120), cut=st.floats(0.05, 0.95))
def test_tree_cut_equals_scipy_fcluster(seed: int, n: int, cut: float) -> None:
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial.distance import pdist

    from zone_group_ros.grouping.clustering import relabel_first_appearance
    from zone_group_ros.grouping.temporal import _cut_tree

    tree = linkage(pdist(np.random.default_rng(seed).uniform(0, 1, (n, 2))), method='average')
    expected = relabel_first_appearance(fcluster(tree, t=cut, criterion='distance'))
    assert _cut_tree(tree, cut).tolist() == expected.tolist()
