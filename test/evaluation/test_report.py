"""docs/results.md generation: every row comes from an evaluate-sequence summary, absent data is listed as skipped."""

from __future__ import annotations

import json
import re
from pathlib import Path

from zone_group_ros.cli.main import main


def test_report_without_shared_data_has_the_synthetic_row_from_its_summary(tmp_path: Path) -> None:
    out = tmp_path / 'results.md'
    work = tmp_path / 'work'
    assert main(['report', '--data', str(tmp_path / 'no-data'), '--work', str(work), '--out', str(out), '--no-bench',
                 '--synth-frames', '20']) == 0
    text = out.read_text()
    assert 'Skipped (data absent): MOT17-02' in text and 'KITTI-0013' in text and 'ETH/UCY' in text
    summary = json.loads((work / 'synth-eval' / 'summary.json').read_text())
    zdb = next(r for r in summary['methods'] if r['method'] == 'z-dbscan')
    row = next(line for line in text.splitlines() if line.startswith('| synthetic (seed 0) |'))
    cells = [c.strip().strip('*') for c in row.strip('|').split('|')]
    assert cells[:3] == ['synthetic (seed 0)', 'all', 'exact']
    assert cells[7] == f'{zdb["mean_ari"]:.3f}'
    assert re.search(r'synthetic \(seed 0\), all: 20 frames', text)
    # the default detector's end-to-end row carries the kept / 20 m columns of its summary
    det = json.loads((work / 'synth-zone_hog' / 'summary.json').read_text())
    temporal = next(r for r in det['methods'] if r['method'] == 'temporal')
    row = next(line for line in text.splitlines() if line.startswith('| synthetic (seed 0) | all | detector zone_hog')
               and '| temporal |' in line)
    cells = [c.strip() for c in row.strip('|').split('|')]
    assert cells[-4:] == [f'{temporal[k]:.3f}' for k in ('e2e_kept_pedestrian_recall', 'e2e_kept_f1_2_3',
                                                          'e2e_within_20m_pedestrian_recall', 'e2e_within_20m_f1_2_3')]


def test_bench_table_shows_the_saving() -> None:
    from zone_group_ros.evaluation.report import render_bench

    bench = {'scenes': {'synthetic': {'methods': {'z-dbscan': {
        'detect_ms': 100.0, 'group_ms': 0.5, 'track_ms_individuals': 900.0, 'track_ms_groups': 400.0,
        'total_ms_individuals': 1000.5, 'total_ms_groups': 500.5}}}}}
    lines = render_bench(bench)
    row = next(line for line in lines if line.startswith('| synthetic | z-dbscan |'))
    assert row.endswith('| 50.0% |')


def test_shipped_configs_are_found_and_a_missing_one_is_named() -> None:
    import pytest

    from zone_group_ros.errors import ConfigError
    from zone_group_ros.settings.files import find_config

    assert find_config('synthetic.yaml').read_text().startswith('#')
    with pytest.raises(ConfigError, match=r'config/nope.yaml not found in '):
        find_config('nope.yaml')


def test_detector_table_totals_the_unseen_sequences_apart() -> None:
    from zone_group_ros.evaluation.detection import DetectionCounts
    from zone_group_ros.evaluation.report import render_detector

    rows = [('MOT17-10-FRCNN', True, 5, DetectionCounts(tp=3, fp=1, fn=1), DetectionCounts(tp=3, fp=1, fn=0), 200.0),
            ('MOT17-02-FRCNN', False, 4, DetectionCounts(tp=1, fp=1, fn=3), DetectionCounts(tp=1, fp=0, fn=1), 210.0),
            ('MOT17-04-FRCNN', False, 8, DetectionCounts(tp=5, fp=3, fn=5), DetectionCounts(tp=4, fp=4, fn=0), 250.0)]
    lines = render_detector(rows, 'zone_hog', ('MOT17-10-FRCNN',))
    assert '| MOT17-02-FRCNN | unseen | 4 | 0.250 | 0.500 | 0.500 | 1.000 | 210 |' in lines
    # unseen: tp 6, fp 4, fn 8 -> recall 6/14, precision 6/10; kept tp 5 fp 4 fn 1
    assert '| **total, unseen** | | 12 | 0.429 | 0.600 | 0.833 | 0.556 | |' in lines
    assert '| **total, tuned on** | | 5 | 0.750 | 0.750 | 1.000 | 0.750 | |' in lines
    assert '| **total, all** | | 17 | 0.500 | 0.643 | 0.889 | 0.615 | |' in lines


def test_a_rebuilt_report_keeps_its_real_time_section(tmp_path: Path) -> None:
    from zone_group_ros.evaluation.report import REALTIME_BEGIN, REALTIME_END

    out = tmp_path / 'results.md'
    section = f'{REALTIME_BEGIN}\n## Real time\n\n| measured by hand 42 |\n{REALTIME_END}'
    out.write_text(f'# old\n\nstale text\n\n{section}\n')
    assert main(['report', '--data', str(tmp_path / 'no-data'), '--work', str(tmp_path / 'work'), '--out', str(out),
                 '--no-bench', '--no-detectors', '--synth-frames', '10']) == 0
    text = out.read_text()
    assert 'stale text' not in text and text.count(REALTIME_BEGIN) == 1 and section in text
