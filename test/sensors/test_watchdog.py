"""Tests of zone_group_ros.sensors.watchdog: learned rate, gaps by stamp spacing, silence, slow-down, start-up."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from zone_group_ros.sensors.watchdog import ERROR, OK, WARN, StreamWatch, Watchdog, WatchdogConfig


def feed(watch: StreamWatch, n: int, period: float = 1 / 30, t0: float = 0.0, start: float = 0.0) -> float:
    """n messages at ``period`` (stamp and arrival alike); returns the last arrival time."""
    for i in range(n):
        watch.on_message(t0 + i * period, start + i * period)
    return start + (n - 1) * period


def test_learns_the_rate_and_counts_missing_frames_by_stamp_spacing() -> None:
    dog = Watchdog(0.0)
    w = dog.watch('image')
    last = feed(w, 30)
    assert w.period == pytest.approx(1 / 30)
    # stopped (SIGSTOP) for 5 s after the frame due next: 150 frames never came, the next one says so
    missing = w.on_message(30 / 30 + 5.0, last + 5.0)
    assert missing == 150 and w.input_gaps == 150 and w.gap_events == 1
    assert dog.values(last + 5.0)['input_gaps'] == '150'
    assert w.period == pytest.approx(1 / 30)  # a gap does not teach a slower rate (median)


def test_camera_stopped_warns_then_errors_and_ok_while_streaming() -> None:
    dog = Watchdog(0.0)
    w = dog.watch('image')
    last = feed(w, 60)
    assert dog.check(last + 0.02) == (OK, [])
    level, problems = dog.check(last + 0.6)
    assert level == WARN and 'image stopped 0.6 s ago' in problems[0].text
    assert dog.check(last + 5.1)[0] == ERROR


def test_rate_under_half_the_learned_one_warns() -> None:
    dog = Watchdog(0.0)
    w = dog.watch('image')
    last = feed(w, 90)
    # now every third frame only (10 Hz of stamps, arriving as they are stamped)
    for i in range(1, 31):
        w.on_message(89 / 30 + i * 0.1, last + i * 0.1)
    level, problems = dog.check(last + 3.0)
    assert level == WARN and 'under 0.5 of the learned 30.0 Hz' in problems[0].text
    assert w.input_gaps == 60


def test_required_stream_missing_after_grace_and_optional_one_not_judged() -> None:
    dog = Watchdog(0.0, WatchdogConfig(startup_grace=2.0, stall_error=5.0))
    dog.watch('camera_info')
    dog.watch('keyframe_groups', required=False)
    assert dog.check(1.0)[0] == OK
    level, problems = dog.check(2.5)
    assert level == WARN and [p.text for p in problems] == ['no camera_info received in 2.5 s']
    assert dog.check(7.5)[0] == ERROR
    assert dog.check(2.5, only=('keyframe_groups',)) == (OK, [])


def test_slow_stream_stalls_after_its_periods() -> None:
    """Keyframe groups at 1 Hz are stalled after 3 periods (3 s), not after 0.5 s."""
    dog = Watchdog(0.0)
    w = dog.watch('keyframe_groups')
    last = feed(w, 10, period=1.0)
    assert dog.check(last + 2.0)[0] == OK
    assert dog.check(last + 3.1)[0] == WARN


def test_stamp_back_in_time_relearns() -> None:
    w = Watchdog(0.0).watch('image')
    last = feed(w, 30, t0=100.0)
    w.on_message(0.0, last + 0.03)
    assert w.time_resets == 1 and w.period is None and w.input_gaps == 0


def test_bad_config_is_refused() -> None:
    with pytest.raises(ValueError, match='stall_warn must be finite'):
        WatchdogConfig(stall_warn=float('nan'))
    with pytest.raises(ValueError, match='stall_error'):
        WatchdogConfig(stall_warn=2.0, stall_error=1.0)


@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(0, 1e6)), max_size=60))
def test_any_stamps_never_raise_and_gaps_stay_non_negative(events: list[tuple[float, float]]) -> None:
    dog = Watchdog(0.0)
    w = dog.watch('image')
    now = 0.0
    for stamp, dt in events:
        now += dt
        assert w.on_message(stamp, now) >= 0
    level, _ = dog.check(now + 1.0)
    assert level in (OK, WARN, ERROR) and w.input_gaps >= 0
    assert set(dog.values(now)) >= {'input_gaps', 'image.received'}
