"""Tests of zone_group_ros.datasets.label_groups and the ``zone-group label-groups`` command."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from zone_group_ros.cli.main import main as cli_main
from zone_group_ros.datasets import label_groups as lg
from zone_group_ros.datasets.groups_csv import read_group_labels, write_group_labels
from zone_group_ros.datasets.mot import write_mot_boxes
from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Box, Frame, Pedestrian

SHARED = Path(__file__).parents[2] / '..' / 'shared' / 'data'
FPS = 10.0


def ped(pid: int, foot_x: float, foot_y: float, h: float = 100.0) -> Pedestrian:
    return Pedestrian(id=pid, box=Box(foot_x - h / 4, foot_y - h, h / 2, h), class_name='1')


def scene(n_frames: int = 40) -> dict[int, Frame]:
    """1 and 2 walk side by side; 3 walks the other way past them; 4 walks with them but much farther away."""
    frames: dict[int, Frame] = {}
    for n in range(1, n_frames + 1):
        t = (n - 1) / FPS
        frames[n] = Frame(n, [
            ped(1, 100 + 100 * t, 500),
            ped(2, 160 + 100 * t, 510),
            ped(3, 600 - 100 * t, 505),
            ped(4, 130 + 100 * t, 470, h=40.0),
        ])
    return frames


def test_pair_walking_together_is_a_group_crossing_and_far_people_are_not() -> None:
    labels = lg.propose_group_labels(scene(), FPS)
    assert sorted(labels) == list(range(1, 41))
    assert all(frame == {1: 1, 2: 1, 3: 3, 4: 4} for frame in labels.values())


def test_pair_measures_values() -> None:
    m = lg.pair_measures(scene(3), FPS)
    rows = [(int(f), int(a), int(b)) for f, a, b in zip(m.frame, m.id_a, m.id_b)]
    assert rows[:3] == [(1, 1, 2), (2, 1, 2), (3, 1, 2)]
    k = rows.index((1, 1, 2))
    assert m.distance[k] == pytest.approx((60 ** 2 + 10 ** 2) ** 0.5 / 100)
    assert m.height_ratio[k] == 1.0
    assert m.speed_diff[k] == pytest.approx(0.0)
    k = rows.index((2, 1, 3))
    assert m.speed_diff[k] == pytest.approx(200 / 100)  # opposite directions at 100 px/s each
    k = rows.index((1, 1, 4))
    assert m.height_ratio[k] == pytest.approx(0.4)


def test_short_overlap_is_not_linked() -> None:
    frames = scene(8)  # 0.8 s together
    assert lg.propose_group_labels(frames, FPS)[1] == {1: 1, 2: 2, 3: 3, 4: 4}
    params = dataclasses.replace(lg.DEFAULT_PARAMS, min_overlap_s=0.5)
    assert lg.propose_group_labels(frames, FPS, params)[1] == {1: 1, 2: 1, 3: 3, 4: 4}


def test_sliding_window_follows_a_group_that_splits() -> None:
    frames: dict[int, Frame] = {}
    for n in range(1, 61):
        x2 = 160 if n <= 30 else 160 + 40 * (n - 30)  # 2 walks off after 3 s
        frames[n] = Frame(n, [ped(1, 100, 500), ped(2, x2, 500)])
    params = dataclasses.replace(lg.DEFAULT_PARAMS, window_s=2.0, max_speed_diff=100.0)
    labels = lg.propose_group_labels(frames, FPS, params)
    # close in frames 1-31 (at frame 31 they are exactly one height apart); frame 29's window (19-39) has
    # 13 of 21 close frames (>= 0.6), frame 30's (20-40) only 12
    assert [n for n in labels if labels[n][2] == 1] == list(range(1, 30))
    whole = lg.propose_group_labels(frames, FPS, dataclasses.replace(params, window_s=0.0))
    assert all(f[2] == 2 for f in whole.values())  # close in only half of the co-visible time


def test_chains_are_split_by_average_linkage() -> None:
    # four people standing in a row, 90 px apart: only neighbours are within one box height
    frames = {n: Frame(n, [ped(i, 100 + 90 * i, 500) for i in range(1, 5)]) for n in range(1, 31)}
    chained = lg.propose_group_labels(frames, FPS, dataclasses.replace(lg.DEFAULT_PARAMS, min_link_fraction=0.0))
    assert chained[1] == {1: 1, 2: 1, 3: 1, 4: 1}
    split = lg.propose_group_labels(frames, FPS)
    groups = sorted(sorted(i for i, g in split[1].items() if g == gid) for gid in set(split[1].values()))
    assert groups == [[1, 2], [3, 4]]
    assert split[1] == {1: 1, 2: 1, 3: 3, 4: 3}


@pytest.mark.parametrize(('field', 'value', 'message'), [
    ('max_distance', 0.0, 'max_distance must be positive, got 0.0'),
    ('min_height_ratio', 1.5, r'min_height_ratio must be in \(0, 1\], got 1.5'),
    ('window_s', -1.0, r'window_s must be 0 \(whole co-visible time\) or positive, got -1.0'),
    ('min_close_fraction', 0.0, r'min_close_fraction must be in \(0, 1\], got 0.0'),
    ('min_link_fraction', 2.0, r'min_link_fraction must be in \[0, 1\], got 2.0'),
])
def test_params_are_validated(field: str, value: float, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        lg.propose_group_labels(scene(3), FPS, dataclasses.replace(lg.DEFAULT_PARAMS, **{field: value}))


def test_bad_frame_rate_and_duplicate_ids() -> None:
    with pytest.raises(ConfigError, match='frame_rate must be positive, got 0'):
        lg.propose_group_labels(scene(3), 0)
    frames = {1: Frame(1, [ped(1, 0, 100), ped(1, 10, 100)])}
    with pytest.raises(ConfigError, match='frame 1: an id appears twice'):
        lg.propose_group_labels(frames, FPS)


def test_mean_ari_and_group_sizes() -> None:
    truth = {1: {1: 1, 2: 1, 3: 3}, 2: {1: 1, 2: 1, 3: 3, 4: 4}, 3: {7: 7}}
    assert lg.mean_ari(truth, truth) == (1.0, 2)
    singletons = {n: {i: i for i in f} for n, f in truth.items()}
    assert lg.mean_ari(singletons, truth) == (0.0, 2)
    assert lg.mean_ari({}, truth)[1] == 0
    assert lg.group_size_counts(truth) == {1: 4, 2: 2}


def test_cli_mot_with_truth(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gt = tmp_path / 'seq' / 'gt' / 'gt.txt'
    write_mot_boxes(gt, scene())
    (tmp_path / 'seq' / 'seqinfo.ini').write_text(
        '[Sequence]\nname=toy\nframeRate=10\nseqLength=40\nimWidth=800\nimHeight=600\n', encoding='utf-8')
    truth = tmp_path / 'truth.csv'
    write_group_labels(truth, {n: {1: 1, 2: 1, 3: 3, 4: 4} for n in range(1, 41)})
    out = tmp_path / 'groups.csv'
    assert cli_main(['label-groups', '--format', 'mot', '--boxes', str(gt), '--out', str(out),
                     '--truth', str(truth)]) == 0
    text = capsys.readouterr().out
    assert '40 frames, 160 pedestrian boxes, 10 fps' in text
    assert 'groups (size >= 2): 40 group instances over all frames, 1 distinct group ids, 50.0% of' in text
    assert 'group-instance counts by size: 1: 80, 2: 40' in text
    assert 'mean per-frame ARI against' in text and ': 1.000 over 40 frames' in text
    assert read_group_labels(out)[5] == {1: 1, 2: 1, 3: 3, 4: 4}
    assert cli_main(['label-groups', '--format', 'mot', '--boxes', str(gt), '--out', str(out),
                     '--max-distance', '-1']) == 1
    assert 'max_distance must be positive, got -1.0' in capsys.readouterr().err


def test_cli_kitti_only_pedestrians(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = []
    for n in range(30):
        for tid, x in ((0, 100.0), (1, 150.0)):
            lines.append(f'{n} {tid} Pedestrian 0 0 0 {x} 200 {x + 40} 300 1.7 0.6 0.8 1 1 10 0')
        lines.append(f'{n} 2 Car 0 0 0 120 200 300 300 1.5 1.6 4 1 1 10 0')
        lines.append(f'{n} -1 DontCare -1 -1 -10 0 0 50 50 -1 -1 -1 -1000 -1000 -1000 -10')
    labels_file = tmp_path / '0000.txt'
    labels_file.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    out = tmp_path / 'g.csv'
    assert cli_main(['label-groups', '--format', 'kitti', '--boxes', str(labels_file), '--out', str(out),
                     '--image-size', '1242x375']) == 0
    assert '30 frames, 60 pedestrian boxes, 10 fps' in capsys.readouterr().out
    assert read_group_labels(out)[0] == {0: 0, 1: 0}


@pytest.mark.parametrize(('fmt', 'rel'), [
    ('mot', 'mot17/MOT17-02-FRCNN/gt/gt.txt'),
    ('kitti', 'kitti-tracking/training/label_02/0013.txt'),
])
def test_real_sequences_group_sizes(fmt: str, rel: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = SHARED / rel
    if not path.is_file():
        pytest.skip(f'{path} not found (shared/data is not part of the repository)')
    out = tmp_path / 'g.csv'
    assert cli_main(['label-groups', '--format', fmt, '--boxes', str(path), '--out', str(out)]) == 0
    labels = read_group_labels(out)
    sizes = lg.group_size_counts(labels)
    assert max(sizes) <= 10  # chains are split; no crowd-sized "groups"
    assert 2 in sizes and sizes[1] > 0
    # frames holding a pedestrian: MOT17-02 all 600; KITTI 0013 261 with a 'Pedestrian' row (awk count; 'Person',
    # KITTI's sitting people, are not pedestrians)
    assert len(labels) == (600 if fmt == 'mot' else 261)


def test_calibration_on_zara01_human_labels() -> None:
    from zone_group_ros.datasets import ethucy

    scene_dir = SHARED / 'eth-ucy-groups' / 'UCY' / 'zara01'
    if not (scene_dir / 'obsmat.txt').is_file():
        pytest.skip(f'{scene_dir} not found (shared/data is not part of the repository)')
    conv = ethucy.convert_scene(scene_dir)
    ari, scored = lg.mean_ari(lg.propose_group_labels(conv.frames, ethucy.ANNOTATION_RATE_HZ), conv.labels)
    assert scored == 856
    assert ari == pytest.approx(0.907, abs=0.005)
