"""``zone-group bench realtime`` (issue 10): its box score, its table in docs/results.md, and one short run over DDS.

The DDS run uses ROS_DOMAIN_ID 204.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from conftest import VENV_BIN, ros_env

from zone_group_ros.evaluation.online import OutputFrame, OutputGroup
from zone_group_ros.evaluation.realtime import format_table, tracked_box_iou
from zone_group_ros.evaluation.report import REALTIME_BEGIN, REALTIME_END, splice_realtime
from zone_group_ros.types import Box, Frame, Pedestrian

TRUTH = {5: Frame(5, [Pedestrian(1, Box(0, 0, 10, 20)), Pedestrian(2, Box(10, 0, 10, 20)),
                      Pedestrian(3, Box(100, 0, 10, 20))])}
LABELS = {5: {1: 0, 2: 0, 3: 1}}  # group 0 = union (0, 0, 20, 20); group 1 = (100, 0, 10, 20)


def out(boxes: list[Box], keyframe: bool = False) -> OutputFrame:
    return OutputFrame(5, keyframe, tuple(OutputGroup(i, (), b, 0) for i, b in enumerate(boxes)))


def test_tracked_box_iou_matches_groups_one_to_one_without_member_ids() -> None:
    assert tracked_box_iou([out([Box(100, 0, 10, 20), Box(0, 0, 20, 20)])], TRUTH, LABELS) == pytest.approx(1.0)
    assert tracked_box_iou([out([Box(0, 0, 10, 20)])], TRUTH, LABELS) == pytest.approx(0.5)
    # a third group has no true group left: it scores 0
    three = [Box(0, 0, 20, 20), Box(100, 0, 10, 20), Box(0, 0, 20, 20)]
    assert tracked_box_iou([out(three)], TRUTH, LABELS) == pytest.approx(2 / 3)
    assert tracked_box_iou([out([Box(0, 0, 20, 20)], keyframe=True)], TRUTH, LABELS) is None  # keyframes left out


ROW = {'tracker': 'kcf', 'size': '960x540', 'fps': 30.0, 'frames': 180, 'published': 179, 'skipped': 1,
       'coasted': 3, 'output_fps': 29.9, 'tracked_box_iou': 0.5,
       'latency': {'detector': {'median_ms': 250.0, 'p95_ms': 300.0}, 'grouping': {'median_ms': 2.0, 'p95_ms': 4.0},
                   'tracker': {'median_ms': 20.0, 'p95_ms': 90.0}},
       'cpu_percent': {'detector_node': 80.0, 'grouping_node': 1.0, 'tracker_node': 30.0}}


def test_the_table_and_its_section_in_results_md(tmp_path: Path) -> None:
    result = {'rows': [ROW, {**ROW, 'tracker': 'csrt', 'published': 150, 'skipped': 30}], 'detector': 'hog',
              'machine': {'cpus': 2, 'loadavg_before': '1.0', 'loadavg_after': '2.0'}, 'when': 'now'}
    table = format_table(result)
    assert '| csrt | 960x540 | 30 | 180 | 150 | 30 |' in table and '| kcf | 960x540 | 30 | 180 | 179 | 1 |' in table
    assert table.index('| csrt') < table.index('| kcf')  # side by side: same size and rate together
    page = tmp_path / 'results.md'
    page.write_text('# Evaluation results\n\nthe rest\n')
    page.write_text(splice_realtime(page, result))
    page.write_text(splice_realtime(page, {**result, 'rows': [ROW]}))  # replaced, not appended twice
    text = page.read_text()
    assert text.count(REALTIME_BEGIN) == 1 and text.count(REALTIME_END) == 1 and 'the rest' in text
    assert '| kcf | 960x540 |' in text and '| csrt |' not in text


def test_a_short_run_over_dds_answers_or_counts_every_image(tmp_path: Path) -> None:
    pytest.importorskip('rclpy')
    out_json = tmp_path / 'rt.json'
    result = subprocess.run(
        [str(VENV_BIN / 'zone-group'), 'bench', 'realtime', '--duration', '2', '--rates', '15', '--sizes', '480x270',
         '--trackers', 'kcf', '--detector', 'ground_truth', '--work', str(tmp_path / 'work'), '--json', str(out_json)],
        env=ros_env(70), capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    data = json.loads(out_json.read_text())
    (row,) = data['rows']
    assert row['frames'] == 30 and row['published'] + row['skipped'] == 30
    assert row['latency']['tracker']['n'] == row['published'] and row['cpu_percent']['tracker_node'] > 0
    assert '| kcf | 480x270 | 15 | 30 |' in result.stdout
