"""Tests of zone_group_ros.tracking.group_tracker: id matching, hold-back/catch-up, failures, retirement, velocity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError, TrackingError
from zone_group_ros.tracking.group_tracker import (
    GroupSource,
    GroupTracker,
    TrackedFrame,
    TrackingConfig,
)
from zone_group_ros.tracking.matching import jaccard, match_groups, match_scores
from zone_group_ros.tracking.visual import OpenCVTracker, make_tracker
from zone_group_ros.types import Box, Group, Pedestrian


def paper_config(**changes: object) -> TrackingConfig:
    """The paper's tracker settings (csrt at full scale, serial, 30 buffered frames) with ``changes``: what these
    tests were written against; TrackingConfig's own defaults are the tracker node's (flow, 0.5, ...)."""
    return TrackingConfig(**{'backend': 'csrt', 'scale': 1.0, 'threads': 1, 'buffer_size': 30,  # type: ignore[arg-type]
                             **changes})

W, H = 320, 240


class FakeTracker:
    """Moves its box by (dx, dy) work pixels per update; fails on the updates listed in ``fail_on``."""

    def __init__(self, dx: float = 0.0, dy: float = 0.0, fail_on: set[int] | None = None) -> None:
        self.dx, self.dy = dx, dy
        self.fail_on = fail_on or set()
        self.box = Box(0, 0, 1, 1)
        self.updates = 0

    def init(self, image: np.ndarray, box: Box) -> None:
        self.box = box

    def update(self, image: np.ndarray) -> Box | None:
        self.updates += 1
        if self.updates in self.fail_on:
            return None
        self.box = Box(self.box.x + self.dx, self.box.y + self.dy, self.box.w, self.box.h)
        return self.box


def fake_factory(created: list[FakeTracker], **kwargs: object):  # type: ignore[no-untyped-def]
    def factory(backend: str, scale: float) -> FakeTracker:
        t = FakeTracker(**kwargs)  # type: ignore[arg-type]
        created.append(t)
        return t
    return factory


def blank() -> np.ndarray:
    return np.zeros((H, W, 3), np.uint8)


def stamp(i: int) -> float:
    return 100.0 + 0.1 * i


def g(gid: int, x: float, y: float, w: float, h: float, members: tuple[int, ...], zone: int = 0) -> Group:
    return Group(gid, Box(x, y, w, h), members, zone)


# ---------------------------------------------------------------- matching, worked by hand

def test_jaccard_by_hand() -> None:
    assert jaccard((1, 2, 3), (2, 3, 4)) == pytest.approx(2 / 4)
    assert jaccard((), ()) == 0.0


def test_match_scores_by_hand() -> None:
    # IoU of (0,0,10,10) and (1,0,10,10): 90 / 110; Jaccard of (1,2) and (1,2): 1 -> 0.5 + 0.5 * 9/11
    scores = match_scores([g(0, 0, 0, 10, 10, (1, 2))], [g(5, 1, 0, 10, 10, (1, 2))], member_weight=0.5)
    assert scores[0, 0] == pytest.approx(0.5 + 0.5 * 90 / 110)


_coord = st.floats(-50.0, 50.0, allow_nan=False)
_size = st.floats(0.0, 40.0, allow_nan=False)
_groups = st.lists(st.builds(lambda x, y, w, h, m: g(0, x, y, w, h, tuple(m)), _coord, _coord, _size, _size,
                             st.lists(st.integers(0, 6), max_size=5)), max_size=6)


@settings(max_examples=200, deadline=None)
@given(_groups, _groups, st.sampled_from([0.0, 0.3, 0.5, 1.0]))
def test_match_scores_are_the_per_pair_scores_bit_for_bit(groups: list[Group], tracked: list[Group],
                                                          weight: float) -> None:
    # the per-pair definition the array version replaced (jaccard and Box.iou), duplicates and empty boxes included
    expected = np.array([[weight * jaccard(a.member_ids, b.member_ids) + (1.0 - weight) * a.box.iou(b.box)
                          for b in tracked] for a in groups], dtype=np.float64).reshape(len(groups), len(tracked))
    assert np.array_equal(match_scores(groups, tracked, weight), expected)


def test_match_groups_optimal_assignment_beats_greedy() -> None:
    # Greedy would give keyframe group 0 to track 10 (0.9) and leave group 1 unmatched (0.0 with track 11).
    # Scores (member_weight=1, so Jaccard only): g0-t10 = 1.0 (members 1,2 vs 1,2)... build a real conflict:
    # g0 members (1,2,3) ; g1 members (1,2)
    # t10 members (1,2)   -> J(g0)=2/3, J(g1)=1
    # t11 members (1,2,3,4) -> J(g0)=3/4, J(g1)=2/4
    # greedy best first: g1-t10 (1.0), then g0-t11 (0.75): total 1.75; alternative g0-t10 + g1-t11 = 1.1667
    groups = [g(0, 0, 0, 5, 5, (1, 2, 3)), g(1, 50, 0, 5, 5, (1, 2))]
    tracked = [g(10, 100, 100, 5, 5, (1, 2)), g(11, 200, 100, 5, 5, (1, 2, 3, 4))]
    assert match_groups(groups, tracked, member_weight=1.0, min_score=0.1) == {0: 11, 1: 10}


def test_match_groups_min_score_leaves_weak_pairs_unmatched() -> None:
    groups = [g(0, 0, 0, 10, 10, (1,)), g(1, 100, 100, 10, 10, (7,))]
    tracked = [g(3, 0, 0, 10, 10, (1,)), g(4, 105, 100, 10, 10, (8,))]
    # g1-t4: Jaccard 0, IoU 50/150 = 1/3 -> 0.5 * 1/3 = 0.1667 < 0.3
    assert match_groups(groups, tracked, member_weight=0.5, min_score=0.3) == {0: 3}
    assert match_groups(groups, tracked, member_weight=0.5, min_score=0.15) == {0: 3, 1: 4}


# ---------------------------------------------------------------- hold back and catch up

def run_stream(tr: GroupTracker, n: int, results_after: dict[int, tuple[int, list[Group]]]) -> list[TrackedFrame]:
    """Feed n frames; after frame i, deliver the keyframe groups results_after[i] = (keyframe index, groups)."""
    out: list[TrackedFrame] = []
    for i in range(n):
        out += tr.on_frame(stamp(i), blank(), tag=i)
        if i in results_after:
            k, groups = results_after[i]
            out += tr.on_keyframe_groups(stamp(k), groups, method='z-dbscan')
    return out


def test_catch_up_gives_one_output_per_frame_in_order() -> None:
    created: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=5, buffer_size=10), fake_factory(created, dx=2.0))
    groups = [g(0, 10, 10, 20, 40, (0, 1)), g(1, 100, 50, 30, 60, (2,))]
    # keyframe 0's groups arrive after frame 2, keyframe 5's after frame 8
    out = run_stream(tr, 12, {2: (0, groups), 8: (5, groups)})
    assert [o.index for o in out] == list(range(10))  # frames 10, 11 wait for keyframe 10's groups
    assert tr.pending_index == 10
    assert [o.tag for o in out] == list(range(10))
    assert [o.stamp for o in out] == [stamp(i) for i in range(10)]
    assert [o.keyframe for o in out] == [True, False, False, False, False, True, False, False, False, False]
    assert out[0].method == 'z-dbscan'
    assert all(tg.source == GroupSource.DETECTED for tg in out[0].groups)
    assert all(tg.source == GroupSource.TRACKED for tg in out[3].groups)
    # frames 1..4 were tracked from keyframe 0: 2 px per update to the right
    assert out[3].groups[0].group.box == Box(16.0, 10.0, 20.0, 40.0)
    assert out[3].groups[0].age_frames == 3
    assert out[3].groups[0].age_sec == pytest.approx(0.3)
    # keyframe 5's groups (same boxes) keep their ids 0 and 1 (IoU with the tracked boxes high enough)
    assert [tg.group.id for tg in out[5].groups] == [0, 1]
    assert out[5].groups[0].age_frames == 5
    assert tr.stats.keyframes_applied == 2


def test_frames_are_held_until_the_keyframe_groups_arrive() -> None:
    tr = GroupTracker(paper_config(keyframe_interval=10, buffer_size=10), fake_factory([]))
    assert tr.on_frame(stamp(0), blank()) == []
    assert tr.on_frame(stamp(1), blank()) == []
    assert tr.pending_index == 0
    out = tr.on_keyframe_groups(stamp(0), [g(0, 10, 10, 20, 40, (0,))])
    assert [o.index for o in out] == [0, 1]
    assert tr.pending_index is None
    assert [o.index for o in tr.on_frame(stamp(2), blank())] == [2]


def test_buffer_bound_gives_up_waiting_and_late_groups_still_catch_up() -> None:
    created: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=100, buffer_size=3), fake_factory(created, dx=1.0))
    out: list[TrackedFrame] = []
    for i in range(4):
        out += tr.on_frame(stamp(i), blank())
    # frame 3 arrived with 3 frames held: frames 0..2 released without groups, frame 3 followed live
    assert [o.index for o in out] == [0, 1, 2, 3]
    assert not any(o.keyframe for o in out) and all(o.groups == () for o in out)
    assert tr.stats.keyframes_given_up == 1
    # keyframe 0 is no longer buffered (buffer holds 1..3): stale
    assert tr.on_keyframe_groups(stamp(0), [g(0, 10, 10, 20, 40, (0,))]) == []
    assert tr.stats.stale_results == 1
    # a late result for a frame still buffered restarts the trackers there and silently catches up
    assert tr.on_keyframe_groups(stamp(2), [g(0, 10, 10, 20, 40, (0,))]) == []
    nxt = tr.on_frame(stamp(4), blank())
    assert [o.index for o in nxt] == [4]
    assert nxt[0].groups[0].group.box == Box(12.0, 10.0, 20.0, 40.0)  # frame 3 and frame 4: 2 updates
    assert nxt[0].groups[0].age_frames == 2


def test_release_pending_tracks_held_frames_with_the_previous_groups() -> None:
    tr = GroupTracker(paper_config(keyframe_interval=3, buffer_size=20), fake_factory([], dx=1.0))
    out = run_stream(tr, 4, {0: (0, [g(0, 10, 10, 20, 40, (0,))])})
    assert [o.index for o in out] == [0, 1, 2]  # frame 3 is the next keyframe, held
    released = tr.release_pending()
    assert [o.index for o in released] == [3]
    assert released[0].keyframe is False
    assert released[0].groups[0].group.box == Box(13.0, 10.0, 20.0, 40.0)
    assert tr.stats.keyframes_given_up == 1


def test_groups_for_a_later_keyframe_give_up_the_pending_one() -> None:
    tr = GroupTracker(paper_config(keyframe_interval=2, buffer_size=20), fake_factory([]))
    out: list[TrackedFrame] = []
    for i in range(4):
        out += tr.on_frame(stamp(i), blank())
    assert out == [] and tr.pending_index == 0
    out += tr.on_keyframe_groups(stamp(2), [g(0, 10, 10, 20, 40, (0,))])
    assert [(o.index, o.keyframe) for o in out] == [(0, False), (1, False), (2, True), (3, False)]


def test_groups_before_their_frame_are_kept_until_it_arrives() -> None:
    tr = GroupTracker(paper_config(keyframe_interval=10), fake_factory([]))
    assert tr.on_keyframe_groups(stamp(0), [g(0, 10, 10, 20, 40, (0,))], method='kmeans') == []
    out = tr.on_frame(stamp(0), blank())
    assert [(o.index, o.keyframe, o.method, len(o.groups)) for o in out] == [(0, True, 'kmeans', 1)]


# ---------------------------------------------------------------- failures and retirement

def test_tracker_failure_drops_the_group_and_reports_it() -> None:
    created: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=4), fake_factory(created))
    groups = [g(0, 10, 10, 20, 40, (0,)), g(1, 100, 50, 30, 60, (1,))]
    out = tr.on_frame(stamp(0), blank()) + tr.on_keyframe_groups(stamp(0), groups)
    created[0].fail_on = {2}  # group 0's tracker fails on its 2nd update (frame 2)
    for i in range(1, 6):
        out += tr.on_frame(stamp(i), blank())
        if i == 4:
            out += tr.on_keyframe_groups(stamp(4), groups)
    assert [o.index for o in out] == [0, 1, 2, 3, 4, 5]
    assert [tg.group.id for tg in out[1].groups] == [0, 1]
    assert out[2].lost_ids == (0,)
    assert [tg.group.id for tg in out[2].groups] == [1]
    assert out[3].lost_ids == () and [tg.group.id for tg in out[3].groups] == [1]
    # the next keyframe brings it back with its old id (box IoU with its last box: the same box)
    assert [tg.group.id for tg in out[4].groups] == [0, 1]
    assert tr.stats.tracker_failures == 1


def test_lost_groups_are_retired_after_max_misses_keyframes() -> None:
    tr = GroupTracker(paper_config(keyframe_interval=1, max_misses=2), fake_factory([]))
    a, b = g(0, 10, 10, 20, 40, (0,)), g(1, 200, 50, 30, 60, (1,))
    out = tr.on_frame(stamp(0), blank()) + tr.on_keyframe_groups(stamp(0), [a, b])
    assert tr.track_ids == [0, 1]
    out += tr.on_frame(stamp(1), blank()) + tr.on_keyframe_groups(stamp(1), [a])  # b missed once: remembered
    assert tr.track_ids == [0, 1]
    assert [tg.group.id for tg in out[1].groups] == [0]
    out += tr.on_frame(stamp(2), blank()) + tr.on_keyframe_groups(stamp(2), [a, b])  # b back: old id
    assert [tg.group.id for tg in out[2].groups] == [0, 1]
    for i in (3, 4):
        out += tr.on_frame(stamp(i), blank()) + tr.on_keyframe_groups(stamp(i), [a])
    assert tr.track_ids == [0]  # b missed twice in a row: retired
    out += tr.on_frame(stamp(5), blank()) + tr.on_keyframe_groups(stamp(5), [a, b])
    assert [tg.group.id for tg in out[5].groups] == [0, 2]  # b comes back as a new group


# ---------------------------------------------------------------- real OpenCV trackers

def moving_scene(i: int, dx: float = 6.0) -> np.ndarray:
    """A textured background with a textured rectangle moving right (x = 40 + dx * i)."""
    rng = np.random.default_rng(0)
    img = (rng.integers(0, 60, (H, W, 3))).astype(np.uint8)
    patch = np.random.default_rng(1).integers(150, 255, (60, 30, 3)).astype(np.uint8)
    x = int(40 + dx * i)
    img[90:150, x:x + 30] = patch
    return img


@pytest.mark.parametrize(('backend', 'scale'), [('csrt', 1.0), ('kcf', 1.0), ('csrt', 0.5), ('flow', 1.0),
                                               ('flow', 0.5)])
def test_velocity_sign_on_a_moving_rectangle(backend: str, scale: float) -> None:
    tr = GroupTracker(paper_config(backend=backend, scale=scale, keyframe_interval=20))
    out = tr.on_frame(stamp(0), moving_scene(0)) + tr.on_keyframe_groups(stamp(0), [g(0, 40, 90, 30, 60, (0,))])
    for i in range(1, 8):
        out += tr.on_frame(stamp(i), moving_scene(i))
    last = out[-1].groups[0]
    assert last.source == GroupSource.TRACKED
    assert last.velocity[0] > 20.0  # truth: 6 px / 0.1 s = 60 px/s
    assert abs(last.velocity[1]) < 20.0
    assert last.group.box.x == pytest.approx(40 + 6 * 7, abs=6)


def test_threads_give_the_same_boxes_as_serial() -> None:
    boxes = []
    for threads in (1, 2):
        with GroupTracker(paper_config(backend='kcf', threads=threads, keyframe_interval=20)) as tr:
            out = tr.on_frame(stamp(0), moving_scene(0)) + tr.on_keyframe_groups(
                stamp(0), [g(0, 40, 90, 30, 60, (0,)), g(1, 200, 20, 40, 40, (1,))])
            for i in range(1, 5):
                out += tr.on_frame(stamp(i), moving_scene(i))
            boxes.append([tg.group.box for tg in out[-1].groups])
    assert boxes[0] == boxes[1]


def test_track_individuals_unions_member_boxes() -> None:
    created: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=10, track_individuals=True), fake_factory(created, dx=1.0))
    peds = [Pedestrian(7, Box(10, 10, 10, 30)), Pedestrian(8, Box(30, 12, 10, 30)), Pedestrian(9, Box(200, 50, 20, 40))]
    groups = [g(0, 10, 10, 30, 32, (7, 8)), g(1, 200, 50, 20, 40, (9,))]
    out = tr.on_frame(stamp(0), blank()) + tr.on_keyframe_groups(stamp(0), groups, pedestrians=peds)
    assert len(created) == 3  # one tracker per pedestrian
    created[1].fail_on = {2}  # member 8 is lost on frame 2: the group shrinks to member 7's box
    out += tr.on_frame(stamp(1), blank()) + tr.on_frame(stamp(2), blank())
    assert out[1].groups[0].group.box == Box(11.0, 10.0, 30.0, 32.0)
    assert out[2].groups[0].group.box == Box(12.0, 10.0, 10.0, 30.0)
    assert out[2].lost_ids == ()
    with pytest.raises(TrackingError, match=r'track_individuals needs the keyframe pedestrians \(member boxes\)'):
        tr.on_keyframe_groups(stamp(2), groups)


# ---------------------------------------------------------------- bad input

def test_bad_input_errors() -> None:
    tr = GroupTracker(paper_config(), fake_factory([]))
    with pytest.raises(TrackingError, match=r'expected an \(H, W, 3\) uint8 image, got shape \(4, 4\) dtype uint8'):
        tr.on_frame(1.0, np.zeros((4, 4), np.uint8))
    tr.on_frame(1.0, blank())
    with pytest.raises(TrackingError, match=r'frame stamp 1.000000000 is not after the previous frame stamp 1.000000000'):
        tr.on_frame(1.0, blank())
    with pytest.raises(TrackingError, match=r'group 3 has an invalid box \(x=0, y=0, w=0, h=5\)'):
        tr.on_keyframe_groups(1.0, [Group(3, Box(0, 0, 0, 5), (1,))])
    with pytest.raises(TrackingError, match="unknown OpenCV tracker backend 'flow' \\(choose from csrt, kcf\\)"):
        OpenCVTracker('flow')  # flow is a backend of make_tracker, not an OpenCV tracker
    with pytest.raises(TrackingError, match="unknown tracker backend 'mil' \\(choose from csrt, kcf, flow, flow-box\\)"):
        make_tracker('mil')


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'backend': 'mil'}, "^tracker must be one of csrt, kcf, flow, flow-box, got 'mil'$"),
    ({'scale': 0.0}, r'^scale must be in \(0, 1\], got 0.0$'),
    ({'threads': 0}, '^threads must be >= 1, got 0$'),
    ({'buffer_size': 0}, '^buffer_size must be >= 1, got 0$'),
    ({'max_misses': 0}, '^max_misses must be >= 1, got 0$'),
    ({'min_match_score': 1.5}, r'^min_match_score must be in \[0, 1\], got 1.5$'),
    ({'keyframe_interval': -1}, '^keyframe_interval must be >= 0, got -1$'),
    ({'threads': 1.5}, '^threads must be an integer, got 1.5$'),
])
def test_config_validation(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        GroupTracker(paper_config(**kwargs))  # type: ignore[arg-type]


def test_keyframe_counter_resynchronises_when_the_detector_counted_differently() -> None:
    # The detector lost no frame but the tracker lost one: the detector's keyframe 10 is the tracker's frame 9.
    tr = GroupTracker(paper_config(keyframe_interval=10, buffer_size=30), fake_factory([]))
    grp = [g(0, 10, 10, 20, 40, (0,))]
    out = run_stream(tr, 12, {1: (0, grp)})
    assert [o.index for o in out] == list(range(10))  # frames 10, 11 held for the expected keyframe 10
    out += tr.on_keyframe_groups(stamp(9), grp)  # late result for frame 9, emitted already
    assert [o.index for o in out] == list(range(12))
    assert not out[10].keyframe and tr.pending_index is None
    for i in range(12, 20):
        out += tr.on_frame(stamp(i), blank())
    assert [o.index for o in out] == list(range(19))
    assert tr.pending_index == 19  # the next keyframe is now expected on the detector's count


def test_a_per_frame_cap_updates_the_longest_waiting_groups_and_coasts_the_others() -> None:
    created: list[FakeTracker] = []
    config = paper_config(keyframe_interval=20, max_groups_per_frame=2)
    tr = GroupTracker(config, fake_factory(created, dx=1.0))
    groups = [g(i, 10 + 50 * i, 10, 20, 20, (i,)) for i in range(3)]
    out = tr.on_frame(stamp(0), blank()) + tr.on_keyframe_groups(stamp(0), groups)
    for i in range(1, 4):
        out += tr.on_frame(stamp(i), blank())
    assert [tk.updates for tk in created] == [2, 2, 2]  # 2 a frame over 3 frames: each group twice, in turn
    coasted = [[tg.group.id for tg in o.groups if tg.source == GroupSource.COASTED] for o in out[1:]]
    assert coasted == [[2], [1], [0]]  # the groups that had their turn most recently wait
    assert all(len(o.groups) == 3 for o in out) and tr.stats.capped_groups == 3
    assert out[1].groups[2].group.box == groups[2].box  # a coasted group keeps its last box
    uncapped = GroupTracker(paper_config(keyframe_interval=20, max_groups_per_frame=0), fake_factory([], dx=1.0))
    out = uncapped.on_frame(stamp(0), blank()) + uncapped.on_keyframe_groups(stamp(0), groups)
    out += uncapped.on_frame(stamp(1), blank())
    assert uncapped.stats.capped_groups == 0 and all(tg.source == GroupSource.TRACKED for tg in out[-1].groups)


def _late_keyframe_stream(tr: GroupTracker, fail_new: dict[str, bool] | None = None) -> list[TrackedFrame]:
    """Twelve frames, two groups from keyframe 0, keyframe 5's groups arriving late at frame 8 (with
    ``fail_new['on']`` set meanwhile: the trackers started for them fail their re-tracking)."""
    groups = [g(0, 10, 10, 20, 40, (0, 1)), g(1, 100, 50, 30, 60, (2,))]
    out: list[TrackedFrame] = []
    for i in range(12):
        out += tr.on_frame(stamp(i), blank(), tag=i)
        if i == 0:
            out += tr.on_keyframe_groups(stamp(0), groups, method='z-dbscan')
        if i == 8:
            if fail_new is not None:
                fail_new['on'] = True
            out += tr.on_keyframe_groups(stamp(5), groups, method='z-dbscan')
            if fail_new is not None:
                fail_new['on'] = False
    return out


def test_late_keyframe_group_whose_retracking_fails_keeps_its_live_box() -> None:
    """Keyframe 5's groups come after frames 5-8 were published (live: nothing held). The keyframe's re-tracking
    of group 0 fails on the way; the live tracking still followed it, so it goes on from its live box instead of
    vanishing (kept_live). Group 1, re-tracked fine, takes the re-tracked box."""
    created: list[FakeTracker] = []
    fail_new = {'on': False}

    def factory(backend: str, scale: float) -> FakeTracker:
        t = FakeTracker(dx=2.0, fail_on={1, 2, 3, 4, 5} if fail_new['on'] and not created_late else set())
        created.append(t)
        if fail_new['on']:
            created_late.append(t)
        return t

    created_late: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=0, buffer_size=20), factory)
    out = _late_keyframe_stream(tr, fail_new)
    assert [f.index for f in out] == list(range(12))
    assert tr.stats.kept_live == 1
    last = out[-1]
    assert {t.group.id for t in last.groups} == {0, 1}
    boxes = {t.group.id: t.group.box for t in last.groups}
    # group 0 was at x 10 + 2 * 8 = 26 on frame 8 (live), then 3 more frames: 32
    assert boxes[0].x == pytest.approx(32.0)
    # group 1 restarted on keyframe 5 at x 100, re-tracked over frames 6-8, then 9-11: 100 + 2 * 6
    assert boxes[1].x == pytest.approx(112.0)


def test_late_keyframe_without_live_fallback_loses_the_group() -> None:
    """The same stream, but group 0's live tracking had failed too: nothing to keep, it is lost."""
    created: list[FakeTracker] = []
    tr = GroupTracker(paper_config(keyframe_interval=0, buffer_size=20),
                      lambda b, s: created.append(FakeTracker(dx=2.0, fail_on={3} if len(created) in (0, 2) else set()))
                      or created[-1])
    out = _late_keyframe_stream(tr)
    assert tr.stats.kept_live == 0
    assert {t.group.id for t in out[-1].groups} == {1}
