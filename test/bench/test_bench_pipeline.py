"""Tests of zone_group_ros.bench.pipeline on tiny runs: structure and invariants (the timings are only printed)."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import pytest
from conftest import shared_data

from zone_group_ros.bench import pipeline as bench
from zone_group_ros.cli.bench import BENCHES
from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping.groups import METHODS

FIELDS = ['detect_ms', 'group_ms', 'track_ms_groups', 'track_ms_individuals', 'track_cpu_ms_groups',
          'track_cpu_ms_individuals', 'total_ms_groups', 'total_ms_individuals', 'trackers_groups',
          'trackers_individuals', 'ratio_total', 'ratio_track']


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    return parser.parse_args(list(argv))


def _check_invariants(record: dict[str, float]) -> None:
    assert list(record) == FIELDS
    assert record['trackers_groups'] <= record['trackers_individuals']
    for mode in ('groups', 'individuals'):
        parts = record['detect_ms'] + record['group_ms'] + record[f'track_ms_{mode}']
        assert record[f'total_ms_{mode}'] == pytest.approx(parts, rel=1e-12)
    assert record['ratio_total'] == pytest.approx(record['total_ms_groups'] / record['total_ms_individuals'])
    assert record['ratio_track'] == pytest.approx(record['track_ms_groups'] / record['track_ms_individuals'])
    assert all(record[k] >= 0 for k in FIELDS)


def test_registered_in_bench_and_run_through_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    from zone_group_ros.cli.main import main

    assert BENCHES['pipeline'][0] == 'zone_group_ros.bench.pipeline'
    assert main(['bench', 'pipeline', '--frames', '3', '--windows', '1', '--repeats', '1', '--size', '320x180',
                 '--tracker', 'kcf', '--methods', 'grid', '--boxes', 'gt', '--no-mot']) == 0
    out = capsys.readouterr().out
    assert 'synthetic: detector ground-truth boxes (no detector, detection time 0); 1 window(s)' in out
    assert out.splitlines()[-2].split()[0] == 'grid'
    assert main(['bench', 'pipeline', '--methods', 'optics']) == 1
    assert 'zone-group bench: error: unknown method(s) optics' in capsys.readouterr().err


def test_detector_settings_come_from_the_pipeline_configs() -> None:
    assert bench.detector_kwargs('synthetic.yaml', 'hog') == {
        'score_threshold': None, 'max_detections': 1000, 'classes': ('person',), 'scale': 1.05}
    assert bench.detector_kwargs('mot17.yaml', 'ssdlite')['tiling'] is True
    assert bench.detector_kwargs('mot17.yaml', 'hog') == {}  # the config is for another backend: defaults
    # a missing config is an error, not a silent fall-back to other settings
    with pytest.raises(ConfigError, match=r'config/no-such.yaml not found'):
        bench.detector_kwargs('no-such.yaml', 'hog')


def test_synthetic_windows_have_ground_truth_on_their_keyframes_only() -> None:
    windows = bench.synthetic_windows(windows=2, frames=3, width=320, height=200)
    assert [len(w) for w in windows] == [3, 3]
    assert [[f.pedestrians is not None for f in w] for w in windows] == [[True, False, False]] * 2
    assert windows[0][0].image.shape == (200, 320, 3)
    assert [f.stamp for w in windows for f in w] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])


def test_tiny_run_on_ground_truth_boxes_writes_the_json(tmp_path: Path) -> None:
    out = tmp_path / 'sub' / 'pipeline.json'
    code = bench.run(_args('--frames', '4', '--windows', '1', '--repeats', '1', '--size', '320x180',
                           '--tracker', 'kcf', '--methods', 'z-dbscan', '--boxes', 'gt', '--no-mot',
                           '--json', str(out)))
    assert code == 0
    report = json.loads(out.read_text(encoding='utf-8'))
    assert report['bench'] == 'pipeline'
    assert report['settings'] == {'frames': 4, 'windows': 1, 'repeats': 1, 'tracker': 'kcf', 'scale': 0.5,
                                  'threads': 1, 'size': [320, 180], 'boxes': 'gt', 'methods': ['z-dbscan']}
    assert list(report['scenes']) == ['synthetic']
    scene = report['scenes']['synthetic']
    assert (scene['detector'], scene['windows'], scene['frames'], scene['image_size']) == ('gt', 1, [4], [320, 180])
    record = scene['methods']['z-dbscan']
    _check_invariants(record)
    assert record['detect_ms'] == 0.0
    assert record['trackers_groups'] >= 1  # the synthetic street has people on its first frame
    assert record['trackers_groups'] < record['trackers_individuals']


def test_bench_scene_with_a_detector_times_every_method_with_shared_detection() -> None:
    from zone_group_ros.detection.factory import make_detector

    scene = bench.Scene('synthetic', 'hog', bench.synthetic_windows(1, 3, 320, 180),
                        bench.grouping_params('synthetic.yaml', gt_boxes=False))
    results = bench.bench_scene(scene, make_detector('hog'), METHODS, repeats=2, backend='kcf', scale=0.5)
    assert list(results) == list(METHODS)
    assert len({r.detect_ms for r in results.values()}) == 1  # one detection per window, shared by the methods
    assert next(iter(results.values())).detect_ms > 0
    for r in results.values():
        _check_invariants(asdict(r))
    table = bench.format_table('synthetic', results)
    assert table.splitlines()[1].split()[:4] == ['method', 'detect', 'group', 'track']
    assert [line.split()[0] for line in table.splitlines()[2:7]] == list(METHODS)


def test_mot17_windows_are_as_long_as_the_shipped_frames() -> None:
    mot = shared_data('mot17')
    windows, names = bench.mot_windows(mot, frames=10, width=480)
    assert 'MOT17-02-FRCNN' in names and len(windows) == len(names)
    lengths = dict(zip(names, (len(w) for w in windows), strict=True))
    assert lengths['MOT17-02-FRCNN'] == 4 and lengths['MOT17-04-FRCNN'] == 8
    assert all(w[0].pedestrians is not None and all(f.pedestrians is None for f in w[1:]) for w in windows)
    assert windows[0][0].image.shape == (270, 480, 3)


@pytest.mark.parametrize(('argv', 'message'), [
    (['--frames', '1'], 'need --frames >= 2, --windows >= 1, --repeats >= 1 and --threads >= 1'),
    (['--repeats', '0'], 'need --frames >= 2, --windows >= 1, --repeats >= 1 and --threads >= 1'),
    (['--scale', '1.5'], r'--scale must be in \(0, 1\], got 1.5'),
    (['--size', '960'], "--size must be WIDTHxHEIGHT, got '960'"),
    (['--size', '32x32'], "--size must be at least 64x64, got '32x32'"),
    (['--methods', 'z-dbscan,optics'], 'unknown method\\(s\\) optics'),
])
def test_run_rejects_bad_options(argv: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        bench.run(_args(*argv))
