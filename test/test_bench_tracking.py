"""Tests of zone_group_ros.bench.tracking on tiny scenes (the timings themselves are only printed)."""

from __future__ import annotations

import argparse

import pytest
from conftest import shared_data

from zone_group_ros.bench import tracking as bench
from zone_group_ros.errors import ConfigError


def test_bench_on_a_tiny_synthetic_scene_pairs_groups_with_individuals() -> None:
    scene = bench.synthetic_scene(frames=4, width=320, interval=3)
    assert [f.pedestrians is not None for f in scene] == [True, False, False, True]
    results = bench.bench_tracking({'synthetic': [scene]}, backends=('kcf',), scales=(1.0, 0.5), interval=3)
    assert [(r.backend, r.scale, r.mode) for r in results] == [
        ('kcf', 1.0, 'groups'), ('kcf', 1.0, 'individuals'), ('kcf', 0.5, 'groups'), ('kcf', 0.5, 'individuals')]
    assert all(r.frames == 4 and r.tracked_frames == 2 for r in results)
    groups, individuals = results[0], results[1]
    assert groups.tracks_per_frame <= individuals.tracks_per_frame
    table = bench.format_table(results)
    assert 'groups / individuals' in table
    assert table.count('synthetic        kcf   scale') == 2


def test_bench_reads_the_real_mot17_frames() -> None:
    seq = shared_data('mot17', 'MOT17-09-FRCNN')
    scene = bench.mot_scene(seq, frames=2, width=480, interval=10)
    assert [f.image.shape for f in scene] == [(270, 480, 3)] * 2
    assert scene[0].pedestrians is not None and scene[1].pedestrians is None
    assert scene[0].pedestrians.image_width == 480
    result = bench.time_tracking([scene], 'kcf', 1.0, True, 10, scene_name='MOT17-09')
    assert result.tracked_frames == 1 and result.tracks_per_frame > 0


def test_run_rejects_bad_options() -> None:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    with pytest.raises(ConfigError, match='need --frames >= 2, --interval >= 1 and --width >= 64'):
        bench.run(parser.parse_args(['--frames', '1']))
