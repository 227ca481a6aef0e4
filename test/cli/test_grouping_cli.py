"""``zone-group group`` and ``zone-group evaluate`` on hand-made files and on the real MOT17 / KITTI boxes."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import VENV_BIN, shared_data

from zone_group_ros.cli import main as cli
from zone_group_ros.cli.group import METHOD_CHOICES, find_seqinfo, parse_image_size
from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping.groups import BOX_METHODS, METHODS

SEQINFO = '[Sequence]\nname=TEST\nimDir=img1\nframeRate=30\nseqLength=3\nimWidth=1920\nimHeight=1080\nimExt=.jpg\n'


def mot_row(frame: int, pid: int, foot_x: float, foot_y: float, w: float, conf: int = 1, cls: int = 1,
            vis: float = 1.0) -> str:
    h = 2.5 * w
    return f'{frame},{pid},{foot_x - w / 2},{foot_y - h},{w},{h},{conf},{cls},{vis}\n'


# Frame 1: the Fig. 7 situation (ids 10..16) plus a far pedestrian (id 20, foot line 400 < 540), a static person
# (class 7, id 21) and an ignored box (consider 0, id 22). Frame 2: only the far one. Frame 3: one pedestrian.
FIG7 = [(10, 400, 1000, 100), (11, 520, 1000, 100), (12, 460, 900, 40), (13, 1400, 900, 40), (14, 1440, 900, 40),
        (15, 1000, 700, 20), (16, 1020, 700, 20)]
ROWS = ([mot_row(1, *r) for r in FIG7] + [mot_row(1, 20, 900, 400, 10), mot_row(1, 21, 1700, 1000, 80, cls=7),
                                          mot_row(1, 22, 100, 1000, 80, conf=0)]
        + [mot_row(2, 20, 900, 400, 10)] + [mot_row(3, 5, 300, 900, 50)])


@pytest.fixture
def mot_seq(tmp_path: Path) -> Path:
    seq = tmp_path / 'SEQ'
    (seq / 'gt').mkdir(parents=True)
    (seq / 'seqinfo.ini').write_text(SEQINFO, encoding='utf-8')
    gt = seq / 'gt' / 'gt.txt'
    gt.write_text(''.join(ROWS), encoding='utf-8')
    return gt


def read_rows(path: Path) -> list[list[str]]:
    with path.open(encoding='utf-8', newline='') as fh:
        return list(csv.reader(fh))


def test_method_choices_match_the_core() -> None:
    assert METHOD_CHOICES == BOX_METHODS and BOX_METHODS[:-1] == METHODS


def test_parse_image_size() -> None:
    assert parse_image_size('1242x375') == (1242, 375)
    assert parse_image_size('640X480') == (640, 480)
    with pytest.raises(ConfigError, match="--image-size must look like 1920x1080, got '1920'"):
        parse_image_size('1920')
    with pytest.raises(ConfigError, match="--image-size must be positive, got '0x375'"):
        parse_image_size('0x375')


def test_find_seqinfo_beside_or_one_up(mot_seq: Path, tmp_path: Path) -> None:
    assert find_seqinfo(mot_seq) == mot_seq.parents[1] / 'seqinfo.ini'
    lone = tmp_path / 'lone' / 'det.txt'
    lone.parent.mkdir()
    assert find_seqinfo(lone) is None


def test_group_z_dbscan_writes_filtered_labels(mot_seq: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'z-dbscan', '--boxes', str(mot_seq), '--out', str(out)]) == 0
    # Ids 20 (far), 21 (class 7) and 22 (consider 0) are filtered out; frame 2 has nobody left, so no rows.
    assert read_rows(out) == [['frame', 'id', 'group'],
                              ['1', '10', '0'], ['1', '11', '0'], ['1', '12', '1'], ['1', '13', '2'], ['1', '14', '2'],
                              ['1', '15', '3'], ['1', '16', '3'], ['3', '5', '0']]
    assert 'z-dbscan: 3 frames (2 with pedestrians), 8 pedestrians in 5 groups, image 1920x1080' in capsys.readouterr().out


def test_group_dbscan_merges_the_depth_pair(mot_seq: Path, tmp_path: Path) -> None:
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'dbscan', '--boxes', str(mot_seq), '--out', str(out)]) == 0
    assert [r[2] for r in read_rows(out)[1:8]] == ['0', '0', '0', '1', '1', '2', '2']


def test_group_no_filter_keeps_every_row(mot_seq: Path, tmp_path: Path) -> None:
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'grid', '--boxes', str(mot_seq), '--out', str(out), '--no-filter']) == 0
    rows = read_rows(out)[1:]
    assert [(r[0], r[1]) for r in rows] == [('1', str(i)) for i in (10, 11, 12, 13, 14, 15, 16, 20, 21, 22)] + [
        ('2', '20'), ('3', '5')]


def test_group_config_sets_parameters(mot_seq: Path, tmp_path: Path) -> None:
    config = tmp_path / 'p.yaml'
    # eps_ratio 1.0 splits the near pair (|AB| = 120 > 100); --method still picks the method.
    config.write_text('/grouping_node:\n  ros__parameters:\n    method: grid\n    eps_ratio: 1.0\n', encoding='utf-8')
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'z-dbscan', '--boxes', str(mot_seq), '--out', str(out),
                     '--config', str(config)]) == 0
    assert [r[2] for r in read_rows(out)[1:8]] == ['0', '1', '2', '3', '3', '4', '4']


def test_group_image_size_without_seqinfo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    det = tmp_path / 'det.txt'
    det.write_text(''.join(mot_row(1, *r) for r in FIG7), encoding='utf-8')
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'z-dbscan', '--boxes', str(det), '--out', str(out)]) == 1
    assert 'needs the image height, which is unknown' in capsys.readouterr().err
    assert cli.main(['group', '--method', 'z-dbscan', '--boxes', str(det), '--out', str(out),
                     '--image-size', '1920x1080']) == 0
    assert len(read_rows(out)) == 1 + 7


def test_group_seqinfo_wins_over_image_size(mot_seq: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'grid', '--boxes', str(mot_seq), '--out', str(out),
                     '--image-size', '640x480']) == 0
    assert 'says 1920x1080; --image-size 640x480 is ignored' in capsys.readouterr().err


def test_group_kitti_format(tmp_path: Path) -> None:
    labels = tmp_path / '0000.txt'
    rows = []
    for pid, fx, fy, w in FIG7:
        # KITTI-sized: scale the 1920x1080 example by 375 / 1080 in y and 1242 / 1920 in x.
        sx, sy = 1242 / 1920, 375 / 1080
        x1, x2 = (fx - w / 2) * sx, (fx + w / 2) * sx
        y1, y2 = (fy - 2.5 * w) * sy, fy * sy
        rows.append(f'0 {pid} Pedestrian 0 0 -10 {x1} {y1} {x2} {y2} -1 -1 -1 -1000 -1000 -1000 -10\n')
    rows.append('0 -1 DontCare -1 -1 -10 10 10 50 50 -1 -1 -1 -1000 -1000 -1000 -10\n')
    rows.append('0 3 Car 0 0 -10 100 200 300 370 -1 -1 -1 -1000 -1000 -1000 -10\n')
    labels.write_text(''.join(rows), encoding='utf-8')
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', 'grid', '--boxes', str(labels), '--format', 'kitti', '--out', str(out),
                     '--image-size', '1242x375']) == 0
    assert [r[1] for r in read_rows(out)[1:]] == [str(r[0]) for r in FIG7]
    assert read_rows(out)[1][0] == '0'  # KITTI frames stay 0-based


def test_evaluate_prints_the_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pred, truth = tmp_path / 'pred.csv', tmp_path / 'truth.csv'
    # Frame 1: truth {1,2,3},{4,5},{6}; prediction {1,2},{3},{4,5,6} (see test_metrics). Frame 2: perfect.
    # Frame 5 only in the prediction: not compared. Pedestrian 9 only in the truth: left out.
    pred.write_text('frame,id,group\n1,1,7\n1,2,7\n1,3,8\n1,4,9\n1,5,9\n1,6,9\n2,1,0\n2,2,1\n5,1,0\n', encoding='utf-8')
    truth.write_text('frame,id,group\n1,1,0\n1,2,0\n1,3,0\n1,4,1\n1,5,1\n1,6,2\n1,9,3\n2,1,4\n2,2,5\n',
                     encoding='utf-8')
    assert cli.main(['evaluate', '--pred', str(pred), '--truth', str(truth)]) == 0
    out = capsys.readouterr().out.splitlines()
    # ARI: frame 1 14/44, frame 2 1.0 -> mean 0.6591. t = 2/3: 2 + 2 matched of 5 and 5 -> F1 0.8; t = 1: 2 of 5.
    assert out == [
        'frames compared: 2',
        'pedestrians compared: 8',
        'mean ARI: 0.6591',
        'F1@2/3: 0.8000 (precision 0.8000, recall 0.8000, 4 matched of 5 predicted / 5 true groups)',
        'F1@1: 0.4000 (precision 0.4000, recall 0.4000, 2 matched of 5 predicted / 5 true groups)',
        'groups per frame: predicted 2.50, true 2.50, mean |difference| 0.00',
    ]


def test_evaluate_nothing_in_common(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pred, truth = tmp_path / 'pred.csv', tmp_path / 'truth.csv'
    pred.write_text('frame,id,group\n1,1,0\n', encoding='utf-8')
    truth.write_text('frame,id,group\n2,1,0\n', encoding='utf-8')
    assert cli.main(['evaluate', '--pred', str(pred), '--truth', str(truth)]) == 1
    assert 'nothing to compare' in capsys.readouterr().err


def test_evaluate_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / 'bad.csv'
    bad.write_text('frame,pedestrian,group\n', encoding='utf-8')
    assert cli.main(['evaluate', '--pred', str(bad), '--truth', str(bad)]) == 1
    assert 'header must be frame,id,group' in capsys.readouterr().err


@pytest.mark.parametrize('method', METHODS)
def test_group_overflowing_boxes_is_one_line_naming_file_and_line(method: str, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 13 item 1: y = h = 1e308 (each finite, the sum not) raised IndexError (z-dbscan) or ValueError
    (kmeans, in scikit-learn) from deep inside the clustering."""
    boxes = tmp_path / 'gt.txt'
    boxes.write_text('1,1,100,200,50,120,1,1,1\n1,2,300,1e308,50,1e308,1,1,1\n', encoding='utf-8')
    assert cli.main(['group', '--boxes', str(boxes), '--method', method, '--image-size', '1920x1080',
                     '--out', str(tmp_path / 'out.csv')]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f'zone-group group: error: {boxes}:2: box y 1e+308 is beyond +-2**52 px']


@pytest.mark.parametrize('which', ['boxes', 'seqinfo', 'truth', 'config'])
def test_non_utf8_input_files_are_one_line(which: str, mot_seq: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 13 item 7: a Latin-1 byte in any input file was a UnicodeDecodeError traceback."""
    gt = mot_seq
    labels = tmp_path / 'labels.csv'
    labels.write_text('frame,id,group\n1,1,0\n', encoding='utf-8')
    config = tmp_path / 'params.yaml'
    config.write_text('/grouping_node:\n  ros__parameters:\n    method: kmeans\n', encoding='utf-8')
    target = {'boxes': gt, 'seqinfo': gt.parent.parent / 'seqinfo.ini', 'truth': labels, 'config': config}[which]
    lines = target.read_bytes().split(b'\n')
    lines[1] += b' caf\xe9'
    target.write_bytes(b'\n'.join(lines))
    if which == 'truth':
        labels.with_name('pred.csv').write_text('frame,id,group\n1,1,0\n', encoding='utf-8')
        code = cli.main(['evaluate', '--pred', str(labels.with_name('pred.csv')), '--truth', str(labels)])
        command = 'evaluate'
    else:
        args = ['group', '--boxes', str(gt), '--method', 'z-dbscan', '--out', str(tmp_path / 'out.csv')]
        code = cli.main([*args, '--config', str(config)] if which == 'config' else args)
        command = 'group'
    assert code == 1
    err = capsys.readouterr().err.strip().splitlines()
    where = f'parameter file {target}, line 2' if which == 'config' else f'{target}:2'
    assert err[-1].startswith(f'zone-group {command}: error: {where}: not UTF-8 text (byte 0xe9'), err
    assert not any('Traceback' in line for line in err)


def test_console_script_help_lists_the_commands() -> None:
    out = subprocess.run([str(VENV_BIN / 'zone-group'), '--help'], capture_output=True, text=True, timeout=60).stdout
    for name in ('group', 'evaluate', 'bench'):
        assert f'    {name}' in out


def _expected_mot_rows(gt: Path) -> int:
    """Pedestrians of MOT17-02 gt.txt that pass the paper's filter, counted independently of the core."""
    rows = np.loadtxt(gt, delimiter=',')
    keep = (rows[:, 7] == 1) & (rows[:, 6] == 1) & (rows[:, 3] + rows[:, 5] >= 0.5 * 1080)
    return int(keep.sum())


def _check_labels(out: Path, expected_rows: int) -> dict[str, dict[str, str]]:
    rows = read_rows(out)
    assert rows[0] == ['frame', 'id', 'group']
    assert len(rows) - 1 == expected_rows
    frames: dict[str, dict[str, str]] = {}
    for frame, pid, group in rows[1:]:
        assert pid not in frames.setdefault(frame, {})
        frames[frame][pid] = group
    for labels in frames.values():  # groups numbered 0..K-1 within each frame
        ids = sorted({int(g) for g in labels.values()})
        assert ids == list(range(len(ids)))
    return frames


def _subset(gt: Path, tmp_path: Path, last_frame: int) -> Path:
    """The first frames of a real gt file, in a temporary sequence folder with its seqinfo.ini."""
    seq = tmp_path / 'subset'
    (seq / 'gt').mkdir(parents=True)
    (seq / 'seqinfo.ini').write_text((gt.parents[1] / 'seqinfo.ini').read_text(encoding='utf-8'), encoding='utf-8')
    lines = [ln for ln in gt.read_text(encoding='utf-8').splitlines(keepends=True)
             if int(ln.split(',', 1)[0]) <= last_frame]
    (seq / 'gt' / 'gt.txt').write_text(''.join(lines), encoding='utf-8')
    return seq / 'gt' / 'gt.txt'


# Exact figures of the deterministic methods on the full files (regression pins; kmeans/z-kmeans depend on
# scikit-learn's k-means++ seeding and are checked for shape only).
MOT17_GROUPS = {'dbscan': 5918, 'grid': 4218, 'z-dbscan': 5540}
KITTI_GROUPS = {'dbscan': 571, 'grid': 639, 'z-dbscan': 674}


@pytest.mark.parametrize('method', METHODS)
def test_real_mot17_02_ground_truth(method: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gt = shared_data('mot17', 'MOT17-02-FRCNN', 'gt', 'gt.txt')
    boxes = gt if method in MOT17_GROUPS else _subset(gt, tmp_path, 60)  # K-Means: 60 frames keep the test short
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', method, '--boxes', str(boxes), '--out', str(out),
                     '--config', str(Path(__file__).parents[2] / 'config' / 'mot17.yaml')]) == 0
    frames = _check_labels(out, _expected_mot_rows(boxes))
    printed = capsys.readouterr().out
    if method in MOT17_GROUPS:
        assert len(frames) == 600
        assert f'11973 pedestrians in {MOT17_GROUPS[method]} groups, image 1920x1080' in printed


@pytest.mark.parametrize('method', METHODS)
def test_real_kitti_0013_ground_truth(method: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    labels = shared_data('kitti-tracking', 'training', 'label_02', '0013.txt')
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', method, '--boxes', str(labels), '--format', 'kitti', '--out', str(out),
                     '--image-size', '1242x375',
                     '--config', str(Path(__file__).parents[2] / 'config' / 'kitti.yaml')]) == 0
    expected = 0
    for line in labels.read_text(encoding='utf-8').splitlines():
        cols = line.split()
        expected += cols[2] == 'Pedestrian' and float(cols[9]) >= 0.5 * 375
    _check_labels(out, expected)
    printed = capsys.readouterr().out
    assert f'{expected} pedestrians' in printed
    if method in KITTI_GROUPS:
        assert f'in {KITTI_GROUPS[method]} groups, image 1242x375' in printed


def test_bench_grouping_prints_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['bench', 'grouping', '--sizes', '5,50', '--repeats', '4', '--methods', 'z-dbscan,grid',
                     '--no-sklearn-baseline']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == 'group_frame latency, 4 frames per cell, ms (share of a 33.3 ms frame)'
    assert 'N=5 median / p95' in lines[1] and 'N=50 median / p95' in lines[1]
    assert [ln.split()[0] for ln in lines[2:4]] == ['z-dbscan', 'grid']
    assert lines[4].startswith('target z-dbscan at 50 pedestrians: median ')
    assert len(lines) == 5  # no kmeans row, so no kmeans target line


def test_bench_grouping_unknown_method(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(['bench', 'grouping', '--methods', 'optics', '--repeats', '1']) == 2
    assert 'unknown method(s): optics' in capsys.readouterr().out


def test_bench_all_runs_every_registered_bench_with_defaults(monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    import sys
    import types

    from zone_group_ros.cli import bench

    calls: list[tuple[str, int]] = []
    for name, code in (('one', 0), ('two', 3)):
        module = types.ModuleType(f'fake_bench_{name}')
        module.add_arguments = lambda p: p.add_argument('--n', type=int, default=7)  # type: ignore[attr-defined]
        module.run = lambda a, name=name, code=code: calls.append((name, a.n)) or code  # type: ignore[attr-defined]
        monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(bench, 'BENCHES', {'one': ('fake_bench_one', 'first'), 'two': ('fake_bench_two', 'second')})
    assert cli.main(['bench', 'all']) == 3
    assert calls == [('one', 7), ('two', 7)]
    assert capsys.readouterr().out.splitlines() == ['=== bench one ===', '=== bench two ===']
    assert cli.main(['bench', 'one', '--n', '2']) == 0
    assert calls[-1] == ('one', 2)


@pytest.mark.parametrize('method', ['dbscan', 'z-dbscan'])
def test_real_eth_ucy_zara01_with_human_group_labels(method: str, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    scene = shared_data('eth-ucy-groups', 'UCY', 'zara01')
    seq = tmp_path / 'zara01'
    assert cli.main(['ethucy', str(scene), '--out', str(seq)]) == 0
    config = tmp_path / 'overhead.yaml'  # an oblique surveillance view: no far-away filter
    config.write_text('/grouping_node:\n  ros__parameters:\n    horizon_ratio: 0.0\n', encoding='utf-8')
    out = tmp_path / 'labels.csv'
    assert cli.main(['group', '--method', method, '--boxes', str(seq / 'gt' / 'gt.txt'), '--out', str(out),
                     '--config', str(config)]) == 0
    capsys.readouterr()
    assert cli.main(['evaluate', '--pred', str(out), '--truth', str(seq / 'groups.csv')]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == 'frames compared: 866'
    ari = float(printed[2].removeprefix('mean ARI: '))
    assert 0.0 < ari <= 1.0
