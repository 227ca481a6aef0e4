"""Offline evaluation: detection-to-truth matching, per-method scores, the written outputs and the CLI."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from conftest import VENV_BIN, shared_data

from zone_group_ros.datasets.groups_csv import write_group_labels
from zone_group_ros.datasets.mot import write_mot_boxes
from zone_group_ros.evaluation.sequence import (
    evaluate_sequence,
    load_boxes,
    match_to_truth,
)
from zone_group_ros.types import Box, Frame, Pedestrian


def _ped(pid: int, x: float, y: float, w: float = 40, h: float = 100) -> Pedestrian:
    return Pedestrian(pid, Box(x, y, w, h))


def test_match_to_truth_takes_gt_ids_one_to_one() -> None:
    truth = Frame(1, [_ped(7, 0, 0), _ped(9, 100, 0)])
    detected = Frame(1, [_ped(0, 102, 2), _ped(1, 1, 1), _ped(2, 500, 500)])
    matched = match_to_truth(detected, truth)
    assert [p.id for p in matched.pedestrians] == [9, 7, -3]


def test_match_to_truth_rejects_low_overlap() -> None:
    truth = Frame(1, [_ped(7, 0, 0)])
    matched = match_to_truth(Frame(1, [_ped(0, 30, 60)]), truth)
    assert [p.id for p in matched.pedestrians] == [-1]


def _write_sequence(root: Path) -> Path:
    """A near pair and a far pair that overlap in x (the paper's Fig. 7 situation), over three frames."""
    seq = root / 'SEQ-01'
    (seq / 'gt').mkdir(parents=True)
    (seq / 'img1').mkdir()
    (seq / 'img1' / '000001.jpg').write_bytes(b'')  # the folder must hold at least one image
    (seq / 'seqinfo.ini').write_text('[Sequence]\nname=SEQ-01\nimDir=img1\nframeRate=10\nseqLength=3\n'
                                     'imWidth=1000\nimHeight=600\nimExt=.jpg\n')
    frames = {}
    labels = {}
    for f in (1, 2, 3):
        dx = 5 * f
        peds = [_ped(1, 300 + dx, 300, 80, 250), _ped(2, 390 + dx, 305, 80, 250),   # near pair, feet ~y 550
                _ped(3, 330 + dx, 280, 20, 60), _ped(4, 352 + dx, 281, 20, 60)]     # far pair, feet ~y 340
        frames[f] = Frame(f, peds, 1000, 600)
        labels[f] = {1: 0, 2: 0, 3: 1, 4: 1}
    write_mot_boxes(seq / 'gt' / 'gt.txt', frames)
    write_group_labels(seq / 'groups.csv', labels)
    return seq


def test_zone_dbscan_separates_depths_that_dbscan_can_merge(tmp_path: Path) -> None:
    seq = _write_sequence(tmp_path)
    boxes = load_boxes('mot17', seq, 'gt')
    truth = {f: {1: 0, 2: 0, 3: 1, 4: 1} for f in (1, 2, 3)}
    results = evaluate_sequence(boxes, truth, ['z-dbscan'])
    ev = results['z-dbscan'].evaluation
    assert ev.frames == 3
    assert ev.mean_ari == pytest.approx(1.0)
    assert ev.f1_one.f1 == pytest.approx(1.0)


def test_cli_writes_summary_and_plots(tmp_path: Path) -> None:
    seq = _write_sequence(tmp_path)
    out = tmp_path / 'out'
    result = subprocess.run([str(VENV_BIN / 'zone-group'), 'evaluate-sequence', '--dataset', 'mot17', '--seq', str(seq),
                             '--methods', 'all', '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert [r['method'] for r in summary['methods']] == ['kmeans', 'dbscan', 'grid', 'z-kmeans', 'z-dbscan',
                                                         'temporal']
    zdb = next(r for r in summary['methods'] if r['method'] == 'z-dbscan')
    assert zdb['frames'] == 3 and zdb['mean_ari'] == 1.0
    assert zdb['e2e_pedestrian_recall'] is not None and 'e2e_f1_half' in zdb
    for name in ('per_frame.csv', 'methods.png', 'ari_per_frame.png', f'scatter_frame_{summary["scatter_frame"]}.png'):
        assert (out / name).stat().st_size > 0, name
    assert 'z-dbscan' in result.stdout


def test_cli_unknown_method_is_refused(tmp_path: Path) -> None:
    seq = _write_sequence(tmp_path)
    result = subprocess.run([str(VENV_BIN / 'zone-group'), 'evaluate-sequence', '--dataset', 'mot17', '--seq', str(seq),
                             '--methods', 'z-dbscan,optics', '--out', str(tmp_path / 'o')],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert 'unknown method(s) optics' in result.stderr


def test_public_detections_of_real_mot17_match_ground_truth(tmp_path: Path) -> None:
    seq = shared_data('mot17', 'MOT17-02-FRCNN')
    if not list((seq / 'det').glob('*.txt')):
        pytest.skip('MOT17-02 has no detection file in det/')
    boxes = load_boxes('mot17', seq, 'det', progress=False)
    gt = load_boxes('mot17', seq, 'gt')
    first = min(boxes.frames)
    matched = [p.id for p in boxes.frames[first].pedestrians if p.id >= 0]
    gt_ids = {p.id for p in gt.frames[first].pedestrians}
    assert matched and set(matched) <= gt_ids
    assert len(matched) == len(set(matched))
