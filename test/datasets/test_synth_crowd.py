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


def test_a_crowd_file_reads_the_same_through_the_fast_and_the_row_by_row_reader(tmp_path: Path,
                                                                               crowd_scene,
                                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from zone_group_ros.datasets import mot
    from zone_group_ros.datasets.groups_csv import write_group_labels

    path = tmp_path / 'gt.txt'
    mot.write_mot_boxes(path, crowd_scene.annotations())
    fast = mot.read_mot_boxes(path, 1920, 1080)
    assert mot._read_mot_fast(path, 1920, 1080) == fast and sum(len(f.pedestrians) for f in fast.values()) > 900
    monkeypatch.setattr(mot, '_read_mot_fast', lambda *args: None)
    assert mot.read_mot_boxes(path, 1920, 1080) == fast  # the same Frames, float for float
    monkeypatch.undo()
    spaced = tmp_path / 'spaced.txt'
    spaced.write_text(path.read_text().replace(',', ' '))  # not for numpy's comma reader: the row-by-row one
    assert mot._read_mot_fast(spaced, 1920, 1080) is None and mot.read_mot_boxes(spaced, 1920, 1080) == fast
    labels = crowd_scene.group_labels()
    write_group_labels(tmp_path / 'groups.csv', labels)
    assert read_group_labels(tmp_path / 'groups.csv') == labels


@pytest.mark.parametrize(('row', 'message'), [('1,2,3,4,0,6,1,1,1', 'box size'), ('0,2,3,4,5,6,1,1,1', 'below 1'),
                                              ('1,2,3,4,5,6,1,99,1', 'unknown MOT class'),
                                              ('1,2,3,nan,5,6,1,1,1', 'not finite'),
                                              ('1,2.5,3,4,5,6,1,1,1', 'not an integer')])
def test_a_bad_row_in_a_big_file_is_still_named_by_its_line(tmp_path: Path, row: str, message: str) -> None:
    from zone_group_ros.datasets.mot import read_mot_boxes
    from zone_group_ros.errors import DatasetError

    path = tmp_path / 'gt.txt'
    path.write_text('\n'.join(['1,1,10,10,5,5,1,1,1'] * 50 + [row]) + '\n')
    with pytest.raises(DatasetError, match=rf'gt.txt:51: .*{message}'):
        read_mot_boxes(path, 100, 100)
