"""Zone detection (paper Section IV.A) on a worked example."""

from __future__ import annotations

import numpy as np
import pytest

from zone_group_ros.grouping.zones import assign_zones, detect_dividers, zone_dividers

# Worked example: three rows of pedestrians at foot lines 1000 (w 100), 900 (w 40) and 700 (w 20), given
# unsorted. Sorted gaps: 700->700 = 0, 700->900 = 200 > 0.5 * (20 + 40) / 2 = 15 -> divider at 800;
# 900->900 = 0; 900->1000 = 100 > 0.5 * (40 + 100) / 2 = 35 -> divider at 950; 1000->1000 = 0.
FOOT = [1000, 1000, 900, 900, 900, 700, 700]
WIDTH = [100, 100, 40, 40, 40, 20, 20]


def test_detected_dividers_worked_example() -> None:
    np.testing.assert_array_equal(detect_dividers(FOOT, WIDTH), [800.0, 950.0])


def test_gap_must_strictly_exceed_half_the_mean_width() -> None:
    # Gap 30 vs threshold 0.5 * (40 + 80) / 2 = 30: not a divider; 30.001 is.
    assert detect_dividers([900, 930], [40, 80]).size == 0
    np.testing.assert_allclose(detect_dividers([900, 930.001], [40, 80]), [915.0005])


def test_zone_zero_is_nearest() -> None:
    np.testing.assert_array_equal(assign_zones(FOOT, [800.0, 950.0]), [0, 0, 1, 1, 1, 2, 2])


def test_enough_dividers_are_used_as_found() -> None:
    np.testing.assert_array_equal(zone_dividers(FOOT, WIDTH, 1080), [800.0, 950.0])


def test_fewer_than_two_dividers_fall_back_to_fixed_fractions_of_the_height() -> None:
    # Only one gap (900 -> 1000) is large: fall back to 0.6, 0.7, 0.85 of 1080.
    dividers = zone_dividers([1000, 900], [100, 40], 1080)
    np.testing.assert_allclose(dividers, [648.0, 756.0, 918.0])
    np.testing.assert_array_equal(assign_zones([1000, 900, 700, 600], dividers), [0, 1, 2, 3])


def test_fixed_fallback_without_height_uses_the_lowest_foot_line() -> None:
    np.testing.assert_allclose(zone_dividers([1000, 990], [100, 100], 0), [600.0, 700.0, 850.0])


def test_fallback_disabled_and_custom_fixed_dividers() -> None:
    assert zone_dividers([1000, 900], [100, 40], 1080, min_dividers=0).tolist() == [950.0]
    assert zone_dividers([1000, 900], [100, 40], 1000, fixed_dividers=[0.9, 0.5]).tolist() == [500.0, 900.0]


def test_foot_line_on_a_fixed_divider_belongs_to_the_zone_below() -> None:
    assert assign_zones([918.0, 917.9], [648.0, 756.0, 918.0]).tolist() == [0, 1]


def test_empty_and_single_inputs() -> None:
    assert detect_dividers([], []).size == 0
    assert zone_dividers([], [], 1080).size == 0
    assert detect_dividers([500], [10]).size == 0
    assert assign_zones([], [1.0]).size == 0


def test_length_mismatch_is_an_error() -> None:
    with pytest.raises(ValueError, match='foot_lines and widths differ in length: 2 and 1'):
        detect_dividers([1, 2], [1])
