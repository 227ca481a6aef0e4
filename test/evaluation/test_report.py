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
