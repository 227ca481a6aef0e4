"""Tests of zone_group_ros.tracking.velocity: window fit, re-anchoring jumps removed, implausible speeds refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.tracking.velocity import PlausibleVelocity, VelocityConfig


def walk(pv: PlausibleVelocity, n: int, v: tuple[float, float, float], fps: float = 30.0, noise: float = 0.0,
         t0: float = 0.0, p0: tuple[float, float, float] = (0.0, 0.0, 10.0)) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    vel, ok = np.zeros(3), np.zeros(1, bool)
    for i in range(n):
        t = t0 + i / fps
        p = np.array(p0) + np.array(v) * (t - t0) + rng.normal(0.0, noise, 3)
        vel, ok = pv.update([7], t, p[None], [True])
    return vel, ok


def test_walking_group_velocity_from_noisy_positions() -> None:
    """Foot-line jitter of 0.2 m a frame at 30 fps: differencing would say ~8 m/s; the 1 s fit is close."""
    vel, ok = walk(PlausibleVelocity(), 60, (1.2, 0.0, -0.5), noise=0.2)
    assert ok[0]
    assert np.linalg.norm(vel[0] - [1.2, 0.0, -0.5]) < 0.5


def test_not_valid_before_min_span() -> None:
    vel, ok = walk(PlausibleVelocity(VelocityConfig(min_span=0.3)), 5, (1.0, 0.0, 0.0))
    assert not ok[0] and np.all(vel == 0)


def test_implausible_speed_is_never_valid() -> None:
    pv = PlausibleVelocity(VelocityConfig(max_speed=4.0))
    _, ok = walk(pv, 40, (6.0, 0.0, 0.0))
    assert not ok[0] and pv.refused_fast > 0
    _, ok = walk(PlausibleVelocity(VelocityConfig(max_speed=4.0)), 40, (3.0, 0.0, 0.0))
    assert ok[0]


def test_reanchoring_jump_is_removed_and_velocity_goes_on() -> None:
    pv = PlausibleVelocity()
    walk(pv, 30, (1.0, 0.0, 0.0))
    t = 30 / 30.0
    expected = np.array([1.0 * t, 0.0, 10.0])
    # the keyframe re-anchors the box 2 m off where the track was: without the fix this is a 60 m/s sample
    vel, ok = pv.update([7], t, (expected + [2.0, 0.0, 0.0])[None], [True], reanchored=[True])
    assert ok[0] and vel[0] == pytest.approx([1.0, 0.0, 0.0], abs=0.05) and pv.jumps_removed == 1
    vel, ok = pv.update([7], t + 1 / 30, (expected + [2.0 + 1 / 30, 0.0, 0.0])[None], [True])
    assert ok[0] and vel[0] == pytest.approx([1.0, 0.0, 0.0], abs=0.05)
    # the same jump not marked as re-anchoring is a jump in the fit
    pv2 = PlausibleVelocity()
    walk(pv2, 30, (1.0, 0.0, 0.0))
    vel2, _ = pv2.update([7], t, (expected + [2.0, 0.0, 0.0])[None], [True])
    assert abs(vel2[0][0] - 1.0) > 0.3


def test_invalid_points_and_bad_config() -> None:
    pv = PlausibleVelocity()
    vel, ok = pv.update([1, 2], 0.0, [[np.nan, 0, 0], [0, 0, 1]], [True, False])
    assert not ok.any() and vel.shape == (2, 3)
    with pytest.raises(ValueError, match='max_speed must be finite'):
        VelocityConfig(max_speed=float('inf'))


def test_last_velocity_for_a_coasted_group() -> None:
    pv = PlausibleVelocity()
    walk(pv, 30, (1.0, 0.0, 0.0))
    last = pv.last(7)
    assert last is not None and last[0] == pytest.approx(1.0, abs=0.05)
    assert pv.last(8) is None
    fast = PlausibleVelocity()
    walk(fast, 30, (9.0, 0.0, 0.0))
    assert fast.last(7) is None


def test_slow_stream_uses_the_last_points() -> None:
    """One frame a second: the 1 s window holds two positions; the last three are fitted."""
    vel, ok = walk(PlausibleVelocity(), 4, (0.1, 0.0, 0.0), fps=1.0)
    assert ok[0] and vel[0] == pytest.approx([0.1, 0.0, 0.0], abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.001, 0.5), st.floats(-50.0, 50.0), st.floats(-50.0, 50.0)), min_size=1,
                max_size=700), st.integers(0, 699))
def test_kept_positions_and_fit_are_a_window_and_polyfit(steps: list[tuple[float, float, float]], jump_at: int) -> None:
    """The ring of kept positions holds the last _KEPT appended (past the arrays' end too), a jump shifts them
    all, and the closed-form slope is numpy.polyfit's."""
    from zone_group_ros.tracking import velocity as mod

    track, kept, t = mod._Track(), [], 0.0
    for i, (dt, x, z) in enumerate(steps):
        t += dt
        if i == jump_at:
            track.shift(np.array([1.0, 0.0, -2.0]))
            kept = [(s, p + np.array([1.0, 0.0, -2.0])) for s, p in kept]
        track.append(t, np.array([x, 0.5, z]))
        kept = (kept + [(t, np.array([x, 0.5, z]))])[-mod._KEPT:]
    assert np.array_equal(track.stamps, [s for s, _ in kept])
    assert np.allclose(track.points, [p for _, p in kept], rtol=0, atol=1e-12)
    cfg = VelocityConfig(window=1e9, min_span=1e-9, min_points=2)
    stamps, points = track.stamps, track.points
    fitted = track.fit(cfg)
    if len(stamps) < 2 or stamps[-1] - stamps[0] <= 0:
        return
    assert fitted is not None
    expected = np.polyfit(stamps - stamps[-1], points, 1)[0]
    assert np.allclose(fitted, expected, rtol=1e-6, atol=1e-6)


def test_a_velocity_that_is_not_finite_is_never_valid() -> None:
    """Positions near float64's end make the fit overflow to inf / NaN: neither is marked valid."""
    pv = PlausibleVelocity()
    for i, x in enumerate([1e308, -1e308, 1e308, -1e308, 1e308]):
        vel, ok = pv.update([3], i / 10.0, [[x, 0.0, 1e308]], [True])
        assert not ok[0] and np.all(vel[0] == 0)
    assert pv.last(3) is None
