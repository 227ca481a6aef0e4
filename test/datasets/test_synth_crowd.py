"""Tests of the synthetic crowd scene (``SynthConfig.crowd``, ``zone-group synth --crowd``): size, groups, seed."""

from __future__ import annotations

from pathlib import Path

import pytest

from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import read_mot_boxes
from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
from zone_group_ros.errors import ConfigError

CROWD = SynthConfig(frames=6, width=1920, height=1080, seed=5, crowd=200)


@pytest.fixture(scope='module')
def crowd_scene():
    return simulate(CROWD)


def test_a_crowd_of_200_holds_about_200_people_in_50_plus_groups_on_every_frame(crowd_scene) -> None:
    for index, people in crowd_scene.frames.items():
        assert 160 <= len(people) <= 240, (index, len(people))
        assert len({p.group_id for p in people}) >= 50
        assert all(0.0 <= p.visibility <= 1.0 for p in people)
    sizes = [len(g.members) for g in crowd_scene.groups]
    assert min(sizes) == 1 and max(sizes) <= 5 and any(s >= 3 for s in sizes)
    assert {g.kind for g in crowd_scene.groups} == {'toward', 'away', 'cross'}


def test_the_crowd_is_deterministic_per_seed_and_not_the_street(crowd_scene) -> None:
    again = simulate(CROWD)
    rows = [[(p.id, p.group_id, p.box, p.visibility) for p in f] for f in crowd_scene.frames.values()]
    assert rows == [[(p.id, p.group_id, p.box, p.visibility) for p in f] for f in again.frames.values()]
    other = simulate(SynthConfig(frames=6, width=1920, height=1080, seed=6, crowd=200))
    assert [(p.id, p.box) for p in other.frames[1]] != [(p.id, p.box) for p in crowd_scene.frames[1]]
    street = simulate(SynthConfig(frames=6, width=1920, height=1080, seed=5))
    assert len(street.frames[1]) < 60  # crowd 0: the street scene with its 9 groups


def test_a_crowd_of_1000_fills_the_street() -> None:
    scene = simulate(SynthConfig(frames=2, width=1920, height=1080, seed=1, crowd=1000))
    assert len(scene.frames[1]) >= 700 and len({p.group_id for p in scene.frames[1]}) >= 300


@pytest.mark.parametrize('crowd', [-1, 5001])
def test_the_crowd_size_is_checked(crowd: int) -> None:
    with pytest.raises(ConfigError, match=r'^crowd must be in \[0, 5000\] people, got'):
        SynthConfig(crowd=crowd)


def test_the_cli_writes_a_crowd_sequence(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'crowd'
    assert cli_main(['synth', '--out', str(out), '--crowd', '200', '--size', '960x540', '--frames', '2',
                     '--no-progress']) == 0
    gt = read_mot_boxes(out / 'gt' / 'gt.txt', 960, 540)
    labels = read_group_labels(out / 'groups.csv')
    assert len(gt[1].pedestrians) >= 150 and len(set(labels[1].values())) >= 50
    assert 'pedestrians' in capsys.readouterr().out
