"""Scoring a recorded run: member ids mapped to truth through the keyframe detections, id switches, box IoU."""

from __future__ import annotations

import pytest

from zone_group_ros.evaluation.online import OutputFrame, OutputGroup, score_run
from zone_group_ros.types import Box, Frame, Pedestrian

TRUTH = {f: Frame(f, [Pedestrian(10, Box(0, 0, 10, 20)), Pedestrian(11, Box(12, 0, 10, 20)),
                      Pedestrian(20, Box(100, 0, 10, 20))]) for f in (1, 2, 3, 4)}
LABELS = {f: {10: 0, 11: 0, 20: 1} for f in (1, 2, 3, 4)}
# Keyframe 1 detections (index order differs from the truth ids), keyframe 3 likewise.
DETS = {1: Frame(1, [Pedestrian(0, Box(100, 0, 10, 20)), Pedestrian(1, Box(0, 0, 10, 20)),
                     Pedestrian(2, Box(12, 0, 10, 20))]),
        3: Frame(3, [Pedestrian(0, Box(0, 0, 10, 20)), Pedestrian(1, Box(12, 0, 10, 20)),
                     Pedestrian(2, Box(100, 0, 10, 20))])}
PAIR = Box(0, 0, 22, 20)
SOLO = Box(100, 0, 10, 20)


def test_perfect_run_has_ari_one_and_no_switch() -> None:
    outputs = [OutputFrame(1, True, (OutputGroup(5, (1, 2), PAIR), OutputGroup(6, (0,), SOLO))),
               OutputFrame(2, False, (OutputGroup(5, (1, 2), PAIR), OutputGroup(6, (0,), SOLO))),
               OutputFrame(3, True, (OutputGroup(5, (0, 1), PAIR), OutputGroup(6, (2,), SOLO))),
               OutputFrame(4, False, (OutputGroup(5, (0, 1), PAIR), OutputGroup(6, (2,), SOLO)))]
    scores = score_run(outputs, DETS, TRUTH, LABELS)
    assert scores.keyframe_evaluation.frames == 2
    assert scores.keyframe_evaluation.mean_ari == pytest.approx(1.0)
    assert scores.id_switches == 0
    assert scores.true_group_frames == 8
    assert scores.keyframe_box_iou == pytest.approx(1.0)
    assert scores.tracked_box_iou == pytest.approx(1.0)


def test_new_id_for_the_same_group_at_a_keyframe_is_a_switch() -> None:
    outputs = [OutputFrame(1, True, (OutputGroup(5, (1, 2), PAIR), OutputGroup(6, (0,), SOLO))),
               OutputFrame(3, True, (OutputGroup(7, (0, 1), PAIR), OutputGroup(6, (2,), SOLO)))]
    scores = score_run(outputs, DETS, TRUTH, LABELS)
    assert scores.id_switches == 1


def test_drifted_tracked_box_lowers_tracked_iou_only() -> None:
    outputs = [OutputFrame(1, True, (OutputGroup(5, (1, 2), PAIR),)),
               OutputFrame(2, False, (OutputGroup(5, (1, 2), Box(11, 0, 22, 20)),))]
    scores = score_run(outputs, DETS, TRUTH, LABELS)
    assert scores.keyframe_box_iou == pytest.approx(1.0)
    # overlap 11 x 20 of two 22 x 20 boxes: 220 / (440 + 440 - 220) = 1/3
    assert scores.tracked_box_iou == pytest.approx(1 / 3)


def test_merged_groups_lower_the_ari() -> None:
    outputs = [OutputFrame(1, True, (OutputGroup(5, (0, 1, 2), Box(0, 0, 110, 20)),))]
    scores = score_run(outputs, DETS, TRUTH, LABELS)
    assert scores.keyframe_evaluation.mean_ari == pytest.approx(0.0)


def test_late_keyframe_groups_are_scored_against_their_own_keyframe() -> None:
    """Live: frame 4 still carries keyframe 1's groups (keyframe 3's came later); its member ids are keyframe 1's
    detection indices. With ref_frame (from keyframe_age_sec) every true group stays assigned to its group; read
    against keyframe 3's detections, frames 3 and 4 lose a true group and the pair's box looks misplaced."""
    late = (OutputGroup(5, (1, 2), PAIR), OutputGroup(6, (0,), SOLO))   # keyframe 1's indices
    outputs = [OutputFrame(1, True, late, 1), OutputFrame(2, False, late, 1), OutputFrame(3, False, late, 1),
               OutputFrame(4, False, late, 1)]
    scores = score_run(outputs, DETS, TRUTH, LABELS)
    assert scores.id_switches == 0 and scores.true_group_frames == 8
    assert scores.tracked_box_iou == pytest.approx(1.0)
    unreferenced = [OutputFrame(o.frame, o.keyframe, o.groups) for o in outputs]
    wrong = score_run(unreferenced, DETS, TRUTH, LABELS)
    assert wrong.true_group_frames == 6 and wrong.tracked_box_iou < 0.9
