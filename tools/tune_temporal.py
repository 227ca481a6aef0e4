"""Grid search of the temporal grouping's defaults on the scenes in ../shared/data (how they were chosen).

Usage: ``python tools/tune_temporal.py [--data ../shared/data] [--grid name=v1,v2 ...]``. Prints, for every
combination of the grid, the mean per-frame ARI of ``temporal`` (associate mode, ground-truth boxes) on each
scene, beside single-frame Z-DBSCAN, and the worst margin over the targets of issue 11. The scenes: ETH/UCY
seq_eth, zara01, students03 (human labels, converted by ``zone-group ethucy``), the synthetic scene (seed 0, 150
frames, exact labels), MOT17-02 and KITTI-0013 (labels proposed by ``zone-group label-groups``). Intermediate
files go to ``--work`` (default /tmp/zone_group_tune).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import itertools
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _zg(*argv: str) -> None:
    from zone_group_ros.cli.main import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        if main(list(argv)) != 0:
            raise RuntimeError(f'zone-group {" ".join(argv)} failed')


def scenes(data: Path, work: Path) -> list[tuple[str, str, Path, Path, Path]]:
    """(name, dataset, seq, labels, config) of every scene at hand, preparing labels and conversions."""
    work.mkdir(parents=True, exist_ok=True)
    cfg = REPO / 'config'
    out = []
    if not (work / 'ethucy').is_dir():
        _zg('ethucy', str(data / 'eth-ucy-groups'), '--out', str(work / 'ethucy'))
    for scene in ('seq_eth', 'zara01', 'students03'):
        seq = work / 'ethucy' / scene
        out.append((scene, 'ethucy', seq, seq / 'groups.csv', cfg / 'ethucy.yaml'))
    synth = work / 'synth'
    if not synth.is_dir():
        _zg('synth', '--out', str(synth), '--frames', '150', '--seed', '0', '--no-progress')
    out.append(('synthetic', 'mot17', synth, synth / 'groups.csv', cfg / 'synthetic.yaml'))
    mot = data / 'mot17' / 'MOT17-02-FRCNN'
    if not (work / 'mot.csv').is_file():
        _zg('label-groups', '--format', 'mot', '--boxes', str(mot / 'gt' / 'gt.txt'), '--out', str(work / 'mot.csv'))
    out.append(('MOT17-02', 'mot17', mot, work / 'mot.csv', cfg / 'mot17.yaml'))
    kitti = data / 'kitti-tracking' / 'training' / 'label_02' / '0013.txt'
    if not (work / 'kitti.csv').is_file():
        _zg('label-groups', '--format', 'kitti', '--boxes', str(kitti), '--out', str(work / 'kitti.csv'))
    out.append(('KITTI-0013', 'kitti', kitti, work / 'kitti.csv', cfg / 'kitti.yaml'))
    return out


def main() -> int:
    """Run the grid and print one line per combination."""
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.evaluation.sequence import evaluate_sequence, load_boxes
    from zone_group_ros.grouping.groups import GroupingParams

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--data', type=Path, default=REPO / '..' / 'shared' / 'data')
    parser.add_argument('--work', type=Path, default=Path('/tmp/zone_group_tune'))
    parser.add_argument('--grid', nargs='*', default=[], metavar='NAME=V1,V2',
                        help='temporal parameters to vary (default: just the defaults)')
    parser.add_argument('--scenes', help='comma-separated subset of the scene names')
    args = parser.parse_args()
    loaded = []
    for name, dataset, seq, labels, config in scenes(args.data.resolve(), args.work):
        if args.scenes and name not in args.scenes.split(','):
            continue
        params = GroupingParams.from_yaml(config)
        boxes = load_boxes(dataset, seq, 'gt', progress=False)
        truth = read_group_labels(labels)
        base = evaluate_sequence(boxes, truth, ['z-dbscan'], params)['z-dbscan'].evaluation.mean_ari
        loaded.append((name, boxes, truth, params, base))
    print('z-dbscan: ' + '  '.join(f'{n} {b:.3f}' for n, _, _, _, b in loaded), flush=True)
    grid = [(g.split('=')[0], [float(v) if v.replace('.', '').replace('-', '').isdigit() else v
                                 for v in g.split('=')[1].split(',')]) for g in args.grid]
    names = [n for n, _ in grid]
    for values in itertools.product(*[v for _, v in grid]):
        changes = dict(zip(names, values))
        cells = []
        margins = []
        for name, boxes, truth, params, base in loaded:
            p = replace(params, **changes)
            ari = evaluate_sequence(boxes, truth, ['temporal'], p)['temporal'].evaluation.mean_ari
            cells.append(f'{name} {ari:.3f}')
            if name in ('seq_eth', 'zara01', 'students03'):
                margins.append(min(ari - 0.75, ari - base - 0.15))
            elif name == 'synthetic':
                margins.append(ari - 0.90)
            else:
                margins.append(ari - base)
        print(f'{changes}  ' + '  '.join(cells) + f'  worst margin {min(margins):+.3f}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
