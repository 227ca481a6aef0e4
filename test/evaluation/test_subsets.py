"""The scores a planner cares about: end-to-end recall and group F1 over the pedestrians the far filter keeps and
over those within 20 m (true positions), worked by hand."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.evaluation.metrics import END_TO_END_THRESHOLDS, end_to_end
from zone_group_ros.evaluation.sequence import (
    SequenceBoxes,
    evaluate_sequence,
    sequence_camera,
    subset_ids,
    summary_rows,
)
from zone_group_ros.types import Box, Frame, Pedestrian

HALF, TWO_THIRDS, ONE = END_TO_END_THRESHOLDS
#: The demo's camera: f 685.5 px, principal point (480, 270), level, 1.5 m high: feet at row 270 + 1028.3 / Z.
FOCAL = 685.511


def _calib(tmp_path: Path) -> Path:
    path = tmp_path / 'calib.txt'
    path.write_text(f'P2: {FOCAL} 0 480 0 0 {FOCAL} 270 0 0 0 1 0\n')
    return path


def _at(pid: int, depth: float, x: float = 400.0) -> Pedestrian:
    """A 1.7 m person standing ``depth`` metres ahead of the demo's camera."""
    foot = 270.0 + FOCAL * 1.5 / depth
    h = FOCAL * 1.7 / depth
    return Pedestrian(pid, Box(x, foot - h, 0.4 * h, h))


def test_end_to_end_keep_cuts_truth_and_prediction() -> None:
    truth = {1: {1: 0, 2: 0, 3: 0, 4: 1}}       # {1,2,3}, {4}
    pred = {1: {1: 10, 2: 10, 3: 11, -5: 11}}   # {1,2}, {3,-5}; 4 missed
    everything = end_to_end(pred, truth)
    assert (everything.found_pedestrians, everything.true_pedestrians) == (3, 4)
    # keep 1, 2 and 4 (3 and the false detection -5 are elsewhere): {1,2} is the whole kept group, {4} is missed
    kept = end_to_end(pred, truth, keep={1: {1, 2, 4}})
    assert (kept.found_pedestrians, kept.true_pedestrians) == (2, 3)
    assert {t: (s.true_positives, s.predicted, s.truth) for t, s in kept.scores.items()} == {
        HALF: (1, 1, 2), TWO_THIRDS: (1, 1, 2), ONE: (1, 1, 2)}
    assert end_to_end(pred, truth, keep={}).true_pedestrians == 0


def test_subset_ids_by_foot_line_and_true_distance(tmp_path: Path) -> None:
    camera = sequence_camera(_calib(tmp_path), 1.5, 0.0, 960, 540)
    people = [_at(1, 8.0), _at(2, 19.0), _at(3, 21.0), _at(4, 35.0),
              Pedestrian(5, Box(10, 200, 10, 50))]  # feet at row 250: above the far line (270)
    got = subset_ids(people, 540, 0.5, camera)
    assert got == {'kept': {1, 2, 3, 4}, 'within_20m': {1, 2}}
    assert subset_ids(people, 540, 0.5) == {'kept': {1, 2, 3, 4}}  # no camera: no distances
    assert sequence_camera(None, 1.5) is None


def test_evaluate_sequence_scores_the_subsets(tmp_path: Path) -> None:
    # truth: a near pair (8 m) and a far pair (30 m); the detector found the near pair and one far person
    truth = Frame(1, [_at(1, 8.0, 100), _at(2, 8.0, 200), _at(3, 30.0, 600), _at(4, 30.0, 640)], 960, 540)
    found = Frame(1, [_at(1, 8.0, 100), _at(2, 8.0, 200), _at(3, 30.0, 600)], 960, 540)
    boxes = SequenceBoxes('S', {1: found}, 960, 540, 'test', 10.0, {1: truth}, _calib(tmp_path))
    labels = {1: {1: 0, 2: 0, 3: 1, 4: 1}}
    camera = sequence_camera(boxes.calib_path, 1.5, 0.0, 960, 540)
    result = evaluate_sequence(boxes, labels, ['z-dbscan'], camera=camera)['z-dbscan']
    assert result.end_to_end.pedestrian_recall == pytest.approx(0.75)
    assert result.subsets['kept'].pedestrian_recall == pytest.approx(0.75)
    assert result.subsets['within_20m'].pedestrian_recall == pytest.approx(1.0)
    # the true groups of each subset: only the near pair is within 20 m; the far filter keeps both pairs
    assert (result.subsets['within_20m'].scores[ONE].truth, result.subsets['kept'].scores[ONE].truth) == (1, 2)
    row = summary_rows({'z-dbscan': result})[0]
    assert row['e2e_within_20m_pedestrian_recall'] == 1.0 and row['e2e_kept_pedestrian_recall'] == 0.75
    assert row['e2e_kept_f1_2_3'] is not None
