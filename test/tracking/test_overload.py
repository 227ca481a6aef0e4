"""zone_group_ros.tracking.overload without ROS: the tracker node's latency budget, queue and hold-back release.

The slow-tracker cases run a small discrete-event simulation (a camera at 30 fps, a worker that takes the
oldest queued image, asks the budget and spends the tracking cost on a simulated clock), so they are exact and
take no wall time. The DDS tests of the node itself are test_tracker_overload.py and test_tracker_node.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import pairwise

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.errors import ConfigError
from zone_group_ros.tracking.overload import (
    COST_DECAY,
    COST_SMOOTHING,
    Action,
    ArrivalQueue,
    LatencyBudget,
    OverloadConfig,
)

FPS = 30.0


@dataclass
class Run:
    """What the simulated node did with each frame (by index)."""

    answered: dict[int, Action] = field(default_factory=dict)  # TRACK or COAST: one message each
    latency: dict[int, float] = field(default_factory=dict)  # arrival -> published, seconds
    dropped: list[int] = field(default_factory=list)  # by the policy
    queue_dropped: list[int] = field(default_factory=list)  # by max_queue


def simulate(config: OverloadConfig, n: int, track_cost: float, interval: int = 10,
             coast_cost: float = 0.001) -> Run:
    """n frames at FPS (every ``interval``-th a keyframe) through an ArrivalQueue and a LatencyBudget, with a
    worker whose tracking takes ``track_cost`` seconds of simulated time."""
    queue: ArrivalQueue[int] = ArrivalQueue()
    budget = LatencyBudget(config)
    run = Run()
    now, arrived = 0.0, 0
    while arrived < n or queue.images()[0]:
        while arrived < n and arrived / FPS <= now:  # the camera's frames up to now
            old = queue.put(arrived, arrived / FPS, image=True, max_queue=config.max_queue)
            if old is not None:
                run.queue_dropped.append(old)
            arrived += 1
        item = queue.take(timeout=0.0)
        if item is None:
            now = arrived / FPS  # idle until the next frame
            continue
        decision = budget.decide(now - item.arrived, keyframe=item.payload % interval == 0)
        if decision.action is Action.DROP:
            run.dropped.append(item.payload)
        elif decision.action is Action.COAST:
            now += coast_cost
            run.answered[item.payload] = Action.COAST
        else:
            now += track_cost
            budget.tracked(track_cost)
            run.answered[item.payload] = Action.TRACK
        run.latency.setdefault(item.payload, now - item.arrived)
        queue.done()
    return run


def test_without_a_budget_nothing_is_shed_and_the_lag_grows() -> None:
    run = simulate(OverloadConfig(max_latency=0.0, overload_policy='drop', max_queue=1000), 90, track_cost=0.05)
    assert set(run.answered.values()) == {Action.TRACK} and len(run.answered) == 90
    assert not run.dropped and not run.queue_dropped
    assert run.latency[89] > 1.0  # 90 frames x 50 ms for 3 s of camera: 1.5 s behind at the end


@pytest.mark.parametrize('lag', [0.0, 0.3, 10.0, 1e9])
@pytest.mark.parametrize('keyframe', [True, False])
def test_budget_zero_never_sheds(lag: float, keyframe: bool) -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.0, overload_policy='drop'))
    budget.tracked(5.0)
    decision = budget.decide(lag, keyframe)
    assert decision == budget.decide(lag, keyframe)
    assert decision.action is Action.TRACK and decision.decode and decision.reason == 'no budget'
    assert budget.cost == pytest.approx(COST_SMOOTHING * 5.0)  # no decay without a budget


def test_a_slow_tracker_gets_frames_coasted_and_the_lag_stays_bounded() -> None:
    # 50 ms a tracked frame against a 33 ms camera and a 100 ms budget (test_tracker_overload.py's case)
    run = simulate(OverloadConfig(max_latency=0.1, overload_policy='coast', max_queue=60), 300, track_cost=0.05)
    assert len(run.answered) == 300 and not run.dropped and not run.queue_dropped
    actions = list(run.answered.values())
    assert actions.count(Action.COAST) > 30 and actions.count(Action.TRACK) > 100
    assert max(run.latency.values()) <= 0.5 * 0.1 + 0.05 + 1e-9  # waited at most half the budget, then tracked
    tracked = [i for i, a in run.answered.items() if a is Action.TRACK]
    assert max(b - a for a, b in pairwise(tracked)) < 30  # the cost decays: tracked again and again


def test_with_drop_the_late_frames_are_dropped_but_never_keyframes() -> None:
    run = simulate(OverloadConfig(max_latency=0.1, overload_policy='drop'), 300, track_cost=0.05)
    assert run.dropped and all(i % 10 != 0 for i in run.dropped)
    assert all(i in run.answered for i in range(0, 300, 10))
    assert Action.COAST not in run.answered.values()
    assert sorted([*run.answered, *run.dropped]) == list(range(300))


@pytest.mark.parametrize('policy', ['coast', 'drop'])
def test_a_late_keyframe_is_decoded(policy: str) -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.1, overload_policy=policy))  # type: ignore[arg-type]
    decision = budget.decide(1.0, keyframe=True)
    assert decision.decode and decision.action is (Action.COAST if policy == 'coast' else Action.TRACK)
    assert 'waited over half the budget' in decision.reason
    other = budget.decide(1.0, keyframe=False)
    assert not other.decode and other.action is (Action.COAST if policy == 'coast' else Action.DROP)


def test_a_frame_that_would_end_over_the_budget_is_late() -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.1))
    budget.cost = 0.05
    assert budget.decide(0.04, keyframe=False).action is Action.TRACK  # 0.04 + 0.05 <= 0.1
    assert budget.decide(0.06, keyframe=False).reason == 'waited over half the budget'
    budget.cost = 0.08
    decision = budget.decide(0.03, keyframe=False)  # under half the budget, but 0.03 + 0.08 > 0.1
    assert decision.action is Action.COAST and decision.reason == 'would end over the budget'


def test_coasting_needs_the_image_size() -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.1))
    coasted = budget.decide(1.0, keyframe=False)
    assert coasted.action is Action.COAST and not coasted.decode
    fallback = LatencyBudget.without_size(coasted)
    assert fallback.action is Action.TRACK and fallback.decode and 'no size' in fallback.reason
    keyframe = budget.decide(1.0, keyframe=True)
    assert LatencyBudget.without_size(keyframe) is keyframe  # decoded anyway: its size is known


def test_the_expected_cost_smooths_and_decays() -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.1))
    budget.tracked(1.0)
    budget.tracked(1.0)
    assert budget.cost == pytest.approx(COST_SMOOTHING + (1 - COST_SMOOTHING) * COST_SMOOTHING)
    start = budget.cost
    for k in range(1, 40):
        assert budget.decide(0.0, keyframe=False).reason == 'would end over the budget'
        assert budget.cost == pytest.approx(start * COST_DECAY ** k)
        if budget.cost <= 0.1:
            break
    assert budget.decide(0.0, keyframe=False).action is Action.TRACK  # decayed below the budget: tracked again
    assert 0.1 * COST_DECAY < budget.cost <= 0.1


def test_max_queue_drops_the_oldest_image_and_counts_it() -> None:
    queue: ArrivalQueue[str] = ArrivalQueue()
    assert queue.put('groups', 0.0) is None  # not an image: never counted against max_queue
    for i in range(3):
        assert queue.put(f'image {i}', float(i), image=True, max_queue=3) is None
    assert queue.images() == (3, 0.0)
    assert queue.put('image 3', 3.0, image=True, max_queue=3) == 'image 0'
    assert queue.dropped == 1 and queue.images() == (3, 1.0)
    taken = []
    while (item := queue.take(timeout=0.0)) is not None:
        taken.append(item.payload)
        queue.done()
    assert taken == ['groups', 'image 1', 'image 2', 'image 3']  # arrival order, the oldest image gone
    assert queue.wait_idle(0.0)


def test_wait_idle_times_out_while_an_item_is_being_handled() -> None:
    queue: ArrivalQueue[int] = ArrivalQueue()
    queue.put(1, 0.0)
    assert not queue.wait_idle(0.01)
    assert queue.take(timeout=0.0) is not None
    assert not queue.wait_idle(0.01)  # busy until done()
    queue.done()
    assert queue.wait_idle(0.01)
    assert not queue.stopped
    queue.stop()
    assert queue.stopped and queue.take(timeout=1.0) is None  # stopped: no wait


def test_catchup_is_what_half_the_budget_pays_for() -> None:
    assert LatencyBudget(OverloadConfig(max_latency=0.0)).catchup_allowed(0.0) is None
    budget = LatencyBudget(OverloadConfig(max_latency=0.2, catchup_frames=0))
    budget.cost = 0.01
    assert budget.catchup_allowed(0.0) == 10  # 100 ms at 10 ms a frame
    assert budget.catchup_allowed(0.05) == 5
    assert budget.catchup_allowed(5.0) == 1  # at least the newest
    budget.config = OverloadConfig(max_latency=0.2, catchup_frames=4)
    assert budget.catchup_allowed(0.0) == 4
    budget.cost = 0.0
    assert budget.catchup_allowed(0.0) == 4  # no cost known yet: the least cost, then the limit


def test_held_frames_go_out_after_half_the_budget() -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.2, keyframe_wait_timeout=2.0))
    assert budget.check_hold(None, None, 0, 0.0) is None
    assert budget.check_hold(7, 0.0, 3, 0.05) is None
    release = budget.check_hold(7, 0.0, 3, 0.1)
    assert release is not None and release.reason == 'budget' and not release.coast
    budget.cost = 0.05  # 3 held frames x 50 ms after 100 ms: over the budget -> coasted
    release = budget.check_hold(7, 0.0, 3, 0.1)
    assert release is not None and release.coast
    budget.config = OverloadConfig(max_latency=0.2, overload_policy='drop')
    release = budget.check_hold(7, 0.0, 3, 0.1)
    assert release is not None and not release.coast  # drop tracks them: held frames are answered


def test_without_a_budget_held_frames_wait_for_the_timeout_of_their_keyframe() -> None:
    budget = LatencyBudget(OverloadConfig(max_latency=0.0, keyframe_wait_timeout=2.0))
    assert budget.check_hold(3, 0.0, 5, 100.0) is None  # starts the clock for keyframe 3
    assert budget.check_hold(3, 0.0, 5, 101.9) is None
    assert budget.check_hold(4, 0.0, 5, 101.9) is None  # another keyframe: its own clock
    release = budget.check_hold(4, 0.0, 5, 103.9)
    assert release is not None and release.reason == 'timeout' and not release.coast
    assert budget.check_hold(4, 0.0, 5, 104.0) is None  # restarted
    never = LatencyBudget(OverloadConfig(max_latency=0.0, keyframe_wait_timeout=0.0))
    assert never.check_hold(1, 0.0, 5, 0.0) is None and never.check_hold(1, 0.0, 5, 1e9) is None


@pytest.mark.parametrize(('change', 'message'), [
    ({'max_latency': math.nan}, 'max_latency must be finite and >= 0, got nan'),
    ({'max_latency': math.inf}, 'max_latency must be finite and >= 0, got inf'),
    ({'max_latency': -0.1}, 'max_latency must be finite and >= 0, got -0.1'),
    ({'keyframe_wait_timeout': math.nan}, 'keyframe_wait_timeout must be finite and >= 0'),
    ({'overload_policy': 'shed'}, "overload_policy must be coast or drop, got 'shed'"),
    ({'max_queue': 0}, 'max_queue must be at least 1, got 0'),
    ({'catchup_frames': -1}, 'catchup_frames must be >= 0, got -1'),
])
def test_config_refuses_values_out_of_range(change: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        OverloadConfig(**change)  # type: ignore[arg-type]


@settings(max_examples=100, deadline=None)
@given(gaps=st.lists(st.floats(0.0, 0.2), min_size=1, max_size=60),
       keyframes=st.lists(st.booleans(), min_size=60, max_size=60),
       costs=st.lists(st.floats(0.0, 0.3), min_size=60, max_size=60),
       takes=st.lists(st.integers(0, 3), min_size=60, max_size=60),
       max_latency=st.sampled_from([0.0, 0.03, 0.1, 1.0]), policy=st.sampled_from(['coast', 'drop']),
       max_queue=st.integers(1, 8))
def test_every_frame_is_answered_exactly_once_or_counted(gaps: list[float], keyframes: list[bool],
                                                         costs: list[float], takes: list[int], max_latency: float,
                                                         policy: str, max_queue: int) -> None:
    """Random arrivals, keyframe flags and tracking costs; the worker takes 0-3 items after each arrival, then
    works off the rest: every frame is answered (tracked or coasted) once, or dropped and counted."""
    queue: ArrivalQueue[int] = ArrivalQueue()
    budget = LatencyBudget(OverloadConfig(max_latency=max_latency, overload_policy=policy,  # type: ignore[arg-type]
                                          max_queue=max_queue))
    answered: list[int] = []
    dropped: list[int] = []
    now = 0.0

    def work_one() -> bool:
        nonlocal now
        item = queue.take(timeout=0.0)
        if item is None:
            return False
        decision = budget.decide(now - item.arrived, keyframe=keyframes[item.payload])
        assert not (decision.action is Action.DROP and keyframes[item.payload])  # keyframes are never dropped
        assert decision.action is not Action.DROP or policy == 'drop'
        assert max_latency > 0 or decision.action is Action.TRACK
        if decision.action is Action.DROP:
            dropped.append(item.payload)
        else:
            answered.append(item.payload)
            if decision.action is Action.TRACK:
                now += costs[item.payload]
                budget.tracked(costs[item.payload])
        assert math.isfinite(budget.cost) and budget.cost >= 0
        queue.done()
        return True

    for i, gap in enumerate(gaps):
        now += gap
        queue.put(i, now, image=True, max_queue=max_queue)
        assert queue.images()[0] <= max_queue
        for _ in range(takes[i]):
            work_one()
    while work_one():
        pass
    assert len(answered) == len(set(answered))
    assert not set(answered) & set(dropped)
    assert len(answered) + len(dropped) + queue.dropped == len(gaps)
    assert queue.wait_idle(0.0) and queue.images() == (0, None)
