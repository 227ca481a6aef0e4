"""ARI and group precision/recall/F1, checked against hand computation and scikit-learn."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
from sklearn.metrics import adjusted_rand_score

from zone_group_ros.evaluation.metrics import (
    evaluate,
    frame_ari,
    groups_of,
    matched_groups,
)

# Truth: {1, 2, 3}, {4, 5}, {6}. Prediction: {1, 2}, {3}, {4, 5, 6}.
TRUTH = {1: 0, 2: 0, 3: 0, 4: 1, 5: 1, 6: 2}
PRED = {1: 7, 2: 7, 3: 8, 4: 9, 5: 9, 6: 9}


def test_frame_ari_hand_computed() -> None:
    # Contingency (truth rows x pred cols): [[2,1,0],[0,0,2],[0,0,1]]. sum C(n_ij,2) = 1 + 1 = 2;
    # rows C(3,2)+C(2,2)+0 = 4; cols C(2,2)+0+C(3,2) = 4; C(6,2) = 15. Expected = 4 * 4 / 15 = 16/15.
    # ARI = (2 - 16/15) / ((4 + 4) / 2 - 16/15) = (14/15) / (44/15) = 14/44.
    assert frame_ari(PRED, TRUTH) == pytest.approx(14 / 44)
    assert frame_ari(PRED, TRUTH) == pytest.approx(adjusted_rand_score(list(TRUTH.values()), list(PRED.values())))


def test_frame_ari_conventions() -> None:
    assert frame_ari({1: 0}, {1: 5}) == 1.0
    assert frame_ari({1: 0}, {2: 0}) is None
    assert frame_ari({1: 0, 2: 1}, {1: 3, 2: 4}) == 1.0  # identical partitions, any label names


def test_groups_of_restricts_to_ids() -> None:
    assert groups_of(TRUTH, [1, 3, 6]) == [frozenset({1, 3}), frozenset({6})]


def test_matching_thresholds_hand_computed() -> None:
    truth = groups_of(TRUTH, sorted(TRUTH))
    pred = groups_of(PRED, sorted(PRED))
    # {1,2} vs {1,2,3}: 2 / 3 >= 2/3 -> match at 2/3, not at 1. {3}: 1/3 no. {4,5,6} vs {4,5}: 2/3 -> match at 2/3.
    assert matched_groups(pred, truth, Fraction(2, 3)) == 2
    assert matched_groups(pred, truth, Fraction(1)) == 0
    with pytest.raises(ValueError, match='threshold must exceed 1/2 for unique matches, got 1/2'):
        matched_groups(pred, truth, Fraction(1, 2))


def test_evaluate_pools_frames() -> None:
    pred = {1: PRED, 2: {1: 0, 2: 0, 3: 1}, 3: {99: 0}}
    truth = {1: TRUTH, 2: {1: 0, 2: 0, 3: 1, 50: 2}, 3: {1: 0}, 4: {1: 0}}
    result = evaluate(pred, truth)
    # Frame 3 has no common pedestrian, frame 4 has no prediction: two frames compared (1 and 2).
    assert result.frames == 2
    assert result.pedestrians == 6 + 3
    assert result.ari_per_frame == pytest.approx({1: 14 / 44, 2: 1.0})
    assert result.mean_ari == pytest.approx((14 / 44 + 1.0) / 2)
    # t = 2/3: frame 1: 2 of 3 predicted, 2 of 3 true; frame 2 (pedestrian 50 left out): 2 of 2 and 2 of 2.
    s = result.f1_two_thirds
    assert (s.true_positives, s.predicted, s.truth) == (4, 5, 5)
    assert (s.precision, s.recall, s.f1) == pytest.approx((0.8, 0.8, 0.8))
    s1 = result.f1_one
    assert (s1.true_positives, s1.predicted, s1.truth) == (2, 5, 5)
    assert s1.f1 == pytest.approx(0.4)
    assert result.predicted_groups_per_frame == {1: 3, 2: 2}
    assert result.true_groups_per_frame == {1: 3, 2: 2}
    assert result.mean_group_count_error == 0.0


def test_evaluate_group_count_error_and_empty() -> None:
    result = evaluate({1: {1: 0, 2: 1, 3: 2}}, {1: {1: 0, 2: 0, 3: 0}})
    assert result.mean_group_count_error == 2.0
    assert result.mean_ari == 0.0
    assert result.f1_two_thirds.f1 == 0.0
    empty = evaluate({}, {1: {1: 0}})
    assert empty.frames == 0 and math.isnan(empty.mean_ari) and empty.f1_one.f1 == 0.0
