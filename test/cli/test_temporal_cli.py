"""``zone-group group --method temporal``: the labels contract (frame,id,group; id = the input row's id; one row
per kept pedestrian; frames in order), causality through the CLI (a file cut at frame t gives the same labels up
to t), ``--track-ids``, and, on the shipped ETH/UCY zara01 scene with human labels, the issue's target."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from conftest import shared_data

from zone_group_ros.cli import main as cli

SEQINFO = '[Sequence]\nname=T\nimDir=img1\nframeRate=2\nseqLength=12\nimWidth=1920\nimHeight=1080\nimExt=.jpg\n'


def rows(frames: int) -> str:
    """A pair walking together (ids 1, 2), a loner (3) and a far-away box (9, filtered); 2 fps."""
    out = []
    for f in range(1, frames + 1):
        for pid, x, y in ((1, 300 + 40 * f, 900), (2, 380 + 40 * f, 905), (3, 1700 - 40 * f, 800), (9, 900, 300)):
            w, h = 60.0, 150.0
            out.append(f'{f},{pid},{x - w / 2},{y - h},{w},{h},1,1,1.0\n')
    return ''.join(out)


def write_seq(folder: Path, frames: int) -> Path:
    (folder / 'gt').mkdir(parents=True)
    (folder / 'seqinfo.ini').write_text(SEQINFO, encoding='utf-8')
    (folder / 'gt' / 'gt.txt').write_text(rows(frames), encoding='utf-8')
    return folder / 'gt' / 'gt.txt'


def read(path: Path) -> list[list[str]]:
    with path.open(encoding='utf-8', newline='') as fh:
        return list(csv.reader(fh))


@pytest.mark.parametrize('track_ids', ['associate', 'given'])
def test_temporal_labels_contract_and_causality(tmp_path: Path, track_ids: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    whole, cut = tmp_path / 'whole.csv', tmp_path / 'cut.csv'
    assert cli.main(['group', '--method', 'temporal', '--boxes', str(write_seq(tmp_path / 'a', 12)), '--out',
                     str(whole), '--track-ids', track_ids]) == 0
    assert 'temporal: 12 frames (12 with pedestrians), 36 pedestrians' in capsys.readouterr().out
    table = read(whole)
    assert table[0] == ['frame', 'id', 'group']
    body = [(int(f), int(i), int(g)) for f, i, g in table[1:]]
    assert [f for f, _, _ in body] == sorted(f for f, _, _ in body)
    assert {(f, i) for f, i, _ in body} == {(f, i) for f in range(1, 13) for i in (1, 2, 3)}   # 9 filtered
    group = {(f, i): g for f, i, g in body}
    for f in range(3, 13):
        assert group[(f, 1)] == group[(f, 2)] != group[(f, 3)]
    assert len({group[(f, 1)] for f in range(3, 13)}) == 1        # the pair's group id persists
    assert cli.main(['group', '--method', 'temporal', '--boxes', str(write_seq(tmp_path / 'b', 7)), '--out', str(cut),
                     '--track-ids', track_ids]) == 0
    assert read(cut)[1:] == [r for r in table[1:] if int(r[0]) <= 7]


def test_temporal_given_ids_must_be_unique(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gt = write_seq(tmp_path / 'a', 2)
    gt.write_text(gt.read_text() + '2,1,100,700,60,150,1,1,1.0\n', encoding='utf-8')
    assert cli.main(['group', '--method', 'temporal', '--boxes', str(gt), '--out', str(tmp_path / 'x.csv'),
                     '--track-ids', 'given']) == 1
    assert 'zone-group group: error: frame 2: track_ids given: an id appears twice in one frame' in \
        capsys.readouterr().err


def test_real_eth_ucy_zara01_temporal_meets_the_target(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = shared_data('eth-ucy-groups', 'UCY', 'zara01')
    seq = tmp_path / 'zara01'
    assert cli.main(['ethucy', str(scene), '--out', str(seq)]) == 0
    config = Path(__file__).resolve().parents[2] / 'config' / 'ethucy.yaml'
    scores = {}
    for method in ('z-dbscan', 'temporal'):
        out = tmp_path / f'{method}.csv'
        assert cli.main(['group', '--method', method, '--boxes', str(seq / 'gt' / 'gt.txt'), '--out', str(out),
                         '--config', str(config)]) == 0
        capsys.readouterr()
        assert cli.main(['evaluate', '--pred', str(out), '--truth', str(seq / 'groups.csv')]) == 0
        scores[method] = float(capsys.readouterr().out.splitlines()[2].removeprefix('mean ARI: '))
    assert scores['temporal'] >= 0.75 and scores['temporal'] >= scores['z-dbscan'] + 0.15, scores
