"""End-to-end scores (pedestrian recall, group P/R/F1 against all true groups at 1/2, 2/3, 1), worked by hand,
and the evaluation of detector boxes that find few of the people: ARI over the found ones stays perfect, the
end-to-end scores do not."""

from __future__ import annotations

from fractions import Fraction

import pytest

from zone_group_ros.evaluation.metrics import END_TO_END_THRESHOLDS, end_to_end, evaluate, one_to_one_matches
from zone_group_ros.evaluation.sequence import SequenceBoxes, evaluate_sequence, summary_rows
from zone_group_ros.types import Box, Frame, Pedestrian

HALF, TWO_THIRDS, ONE = END_TO_END_THRESHOLDS


def test_thresholds_are_half_two_thirds_exact() -> None:
    assert (Fraction(1, 2), Fraction(2, 3), Fraction(1)) == END_TO_END_THRESHOLDS


def test_half_criterion_matches_one_to_one() -> None:
    # {1,2} meets the half criterion with both {1} and {2}; only one of them may count
    assert one_to_one_matches([frozenset({1, 2})], [frozenset({1}), frozenset({2})], HALF) == 1
    assert one_to_one_matches([frozenset({1, 2}), frozenset({3})], [frozenset({1}), frozenset({2, 3})], HALF) == 2


def test_end_to_end_by_hand() -> None:
    truth = {1: {1: 0, 2: 0, 3: 0, 4: 1, 5: 1, 6: 2},     # groups {1,2,3}, {4,5}, {6}
             2: {1: 0, 2: 0}}                            # frame without any prediction: its group is missed
    # frame 1: {1,2} (+ a false detection -7), 3 alone, 4 and 5 undetected, 6 found alone
    pred = {1: {1: 10, 2: 10, -7: 10, 3: 11, 6: 12}}
    e2e = end_to_end(pred, truth)
    assert (e2e.true_pedestrians, e2e.found_pedestrians) == (8, 4)
    assert e2e.pedestrian_recall == pytest.approx(0.5)
    # predicted groups: {1,2,-7}, {3}, {6} (3); true groups: 3 + 1 = 4
    # half: {1,2,-7} vs {1,2,3}: 2 >= 1.5 yes; {6} = {6}; {3} vs {1,2,3}: 1 < 1.5 -> 2 matches
    # 2/3: 2 >= 2 yes -> 2; exact: only {6} -> 1
    got = {t: (s.true_positives, s.predicted, s.truth) for t, s in e2e.scores.items()}
    assert got == {HALF: (2, 3, 4), TWO_THIRDS: (2, 3, 4), ONE: (1, 3, 4)}
    assert e2e.scores[ONE].f1 == pytest.approx(2 * (1 / 3) * (1 / 4) / (1 / 3 + 1 / 4))


def _frame(n: int, ids: list[int]) -> Frame:
    return Frame(n, [Pedestrian(i, Box(100.0 * k, 500.0, 40.0, 100.0), class_name='1') for k, i in enumerate(ids)],
                 1920, 1080)


def test_few_detections_score_perfect_ari_but_not_end_to_end() -> None:
    """Ten true people in five pairs; the 'detector' found one pair: ARI over the found is 1, recall 0.2."""
    truth = {1: {i: i // 2 for i in range(10)}}
    boxes = SequenceBoxes('toy', {1: _frame(1, [0, 1])}, 1920, 1080, 'detector', 10.0)
    result = evaluate_sequence(boxes, truth, ['dbscan'])['dbscan']
    assert result.evaluation.mean_ari == pytest.approx(1.0)
    assert evaluate(result.labels, truth).f1_one.f1 == pytest.approx(1.0)
    row = summary_rows({'dbscan': result})[0]
    assert row['e2e_pedestrian_recall'] == pytest.approx(0.2)
    assert row['e2e_recall_1'] == pytest.approx(0.2) and row['e2e_precision_1'] == pytest.approx(1.0)
