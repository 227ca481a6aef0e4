"""``zone-group bench realtime --crowd`` (issue #21.4): the crowd scene and bag it plays, and its options.

No DDS run here (a crowd at 1080p takes minutes to render); ``test_bench_realtime.py`` runs the launched pipeline.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from zone_group_ros.bench import realtime
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    realtime.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_the_crowd_options_default_to_200_people() -> None:
    assert (parse().crowd, parse('--crowd').crowd, parse('--crowd').crowd_size) == (False, True, 200)
    assert parse('--crowd', '--crowd-size', '1000').crowd_size == 1000


def test_a_bad_crowd_size_is_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match='--crowd-size must be positive'):
        realtime.run(parse('--crowd', '--crowd-size', '0', '--work', str(tmp_path)))


def test_the_crowd_scene_and_bag_are_generated_once_under_their_own_name(tmp_path: Path) -> None:
    scene, bag = realtime._scene_bag(tmp_path, 480, 270, 30.0, 2, crowd=200)
    assert scene.name == '480x270_30fps_2_crowd200' and bag.exists()
    seq = open_mot_sequence(scene)
    people = [len(seq.boxes[n].pedestrians) for n in seq.frame_numbers]
    assert min(people) >= 150
    assert len(set(read_group_labels(scene / 'groups.csv')[seq.first_frame].values())) >= 50
    street, _ = realtime._scene_bag(tmp_path, 480, 270, 30.0, 2)
    assert street.name == '480x270_30fps_2' and street != scene
    stamp = (scene / 'done').stat().st_mtime_ns
    assert realtime._scene_bag(tmp_path, 480, 270, 30.0, 2, crowd=200)[0] == scene
    assert (scene / 'done').stat().st_mtime_ns == stamp  # cached, not generated again
