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
    assert all(0.0 <= r.iou <= 1.0 and 0.0 <= r.lost <= 1.0 for r in results)
    table = bench.format_table(results)
    assert 'groups / individuals' in table
    assert table.count('synthetic      kcf        scale') == 2
    header = table.splitlines()[0].split()
    assert header[-2:] == ['IoU', 'lost'] and 'ms/update' in header and 'ms/frame' in header


def test_bench_variants_and_flow_run_and_score_against_the_truth() -> None:
    scene = bench.synthetic_scene(frames=5, width=480, interval=4)
    assert all(f.truth is not None for f in scene)
    results = bench.bench_tracking({'synthetic': [scene]}, backends=('flow', 'mosse', 'medianflow', 'csrt-cheap'),
                                   scales=(1.0,), interval=4, modes=('groups',))
    assert [r.backend for r in results] == ['flow', 'mosse', 'medianflow', 'csrt-cheap']
    assert all(r.tracked_frames == 3 and r.tracks_per_frame >= 0 for r in results)
    assert 'individuals' not in bench.format_table(results)


def test_a_crowd_scene_tracks_its_true_groups_in_one_pass_and_per_group_side_by_side() -> None:
    scene = bench.synthetic_scene(frames=3, width=640, interval=3, crowd=200)
    key = scene[0]
    assert key.groups is not None and scene[1].groups is None and len(key.groups) >= 40
    assert key.pedestrians is not None
    visible = {p.id for p in key.pedestrians.pedestrians if p.visibility >= 0.25}
    assert {m for g in key.groups for m in g.member_ids} == visible
    results = bench.bench_tracking({'crowd': [scene]}, backends=('flow', 'flow-box'), scales=(0.5,), interval=3,
                                   modes=('groups',))
    assert [r.backend for r in results] == ['flow', 'flow-box']
    assert all(r.tracked_frames == 2 and r.tracks_per_frame >= 30 for r in results)
    assert all(0.0 <= r.iou <= 1.0 for r in results)


def test_box_quality_by_hand() -> None:
    from zone_group_ros.tracking.group_tracker import GroupSource, TrackedFrame, TrackedGroup
    from zone_group_ros.types import Box, Frame, Group, Pedestrian

    def tg(gid: int, box: Box) -> TrackedGroup:
        return TrackedGroup(Group(gid, box, ()), GroupSource.TRACKED, 1, 0.1, (0.0, 0.0))

    truth = Frame(3, [Pedestrian(1, Box(0, 0, 10, 5)), Pedestrian(2, Box(0, 5, 10, 5)), Pedestrian(3, Box(20, 0, 10, 10))])
    out = TrackedFrame(0.3, 3, False, 'z-dbscan', (tg(0, Box(0, 0, 10, 10)), tg(5, Box(25, 0, 10, 10))), (), 100, 100)
    ious: list[float] = []
    # group 0 = people 1 + 2, exactly tracked; group 5 = person 3, half off (IoU 50 / 150); group 7 lost;
    # group 9's members are not in the truth of this frame: not scored
    lost = bench._box_quality(out, truth, {0: (1, 2), 5: (3,), 7: (3,), 9: (4,)}, ious)
    assert lost == 1
    assert ious == pytest.approx([1.0, 50 / 150, 0.0])
    assert bench._box_quality(out, None, {0: (1, 2)}, ious) == 0 and len(ious) == 3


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
    with pytest.raises(ConfigError, match='need --frames >= 2, --interval >= 1, --widths >= 64 and --crowd >= 1'):
        bench.run(parser.parse_args(['--frames', '1']))
    with pytest.raises(ConfigError, match='--crowd >= 1'):
        bench.run(parser.parse_args(['--crowd', '0']))
    with pytest.raises(ConfigError, match=r"--backends: unknown 'mil' \(choose from csrt, kcf, flow, flow-box, mosse, "):
        bench.run(parser.parse_args(['--backends', 'flow,mil']))
    with pytest.raises(ConfigError, match=r'--scales must be in \(0, 1\], got 0.5,nan'):
        bench.run(parser.parse_args(['--scales', '0.5,nan']))
    with pytest.raises(ConfigError, match="--widths: cannot read 'wide'"):
        bench.run(parser.parse_args(['--widths', 'wide']))
    with pytest.raises(ConfigError, match="--modes: unknown 'both'"):
        bench.run(parser.parse_args(['--modes', 'both']))
