"""``zone-group report --batch-json``: a batch run's tables in the report; a file that is not one is refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.bench.batch import make_sequences
from zone_group_ros.cli.main import main
from zone_group_ros.cli.report import batch_sections
from zone_group_ros.errors import ConfigError


def test_a_batch_run_renders_into_the_report(tmp_path: Path) -> None:
    seqs = make_sequences(tmp_path / 'seqs', 2, 6, (320, 180))
    out = tmp_path / 'batch'
    assert main(['batch', *map(str, seqs), '--boxes', 'gt', '--methods', 'z-dbscan', '--out', str(out),
                 '--serial', '--no-progress']) == 0
    lines = batch_sections([out / 'results.json'])
    text = '\n'.join(lines)
    assert 'z-dbscan' in text
    for seq in seqs:
        assert seq.name in text  # the per-input table names every input


def test_a_file_that_is_not_a_batch_result_is_refused_with_its_name(tmp_path: Path) -> None:
    bad = tmp_path / 'results.json'
    bad.write_text('{"inputs": 3}')
    with pytest.raises(ConfigError, match=r'--batch-json .*results\.json: not the results\.json of zone-group batch'):
        batch_sections([bad])
    for shape in ('{"inputs": [3]}', '{"inputs": [], "overall": [1]}', '{"inputs": [{"status": "failed"}], "run": 7}'):
        bad.write_text(shape)
        with pytest.raises(ConfigError, match=r'not the results\.json of zone-group batch'):
            batch_sections([bad])
    bad.write_bytes(b'\xff\xfe{')
    with pytest.raises(ConfigError, match=r'not a readable results\.json'):
        batch_sections([bad])
