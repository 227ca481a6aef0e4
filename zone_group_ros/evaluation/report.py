"""``zone-group report``: regenerate ``docs/results.md``, the evaluation next to the paper's numbers.

Runs the same commands a user would (``label-groups``, ``ethucy``, ``evaluate-sequence``, ``bench pipeline``)
on the data that is at hand and writes one Markdown page:

- MOT17-02 and KITTI-0013 with ground-truth boxes and group labels *proposed* by ``label-groups`` (the paper's
  human labels were never released), on the first ten frames (the paper's "ten-frame sequence") and on all frames;
- the ETH/UCY scenes with their *human* group labels (boxes synthesised from the ground plane);
- the synthetic street scene with its exact labels;
- end-to-end scores (pedestrian recall, group F1 against all true groups at the half / 2/3 / exact criteria)
  with ground-truth boxes and with detector boxes (MOT17-02's detection file and SSDLite on its shipped images,
  HOG on the synthetic scene), beside the ARI over the detected pedestrians;
- the detection + tracking time of the paper's Table 5 (``bench pipeline``);
- ground positions on KITTI 0013 / 0016 against the labels' 3-D locations (``evaluate-locate``), and the metric
  method ground-dbscan against Z-DBSCAN (``zone_group_ros.evaluation.ground_compare``).

Datasets that are absent are listed as skipped. Nothing here is typed by hand: rerun the command to update.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from zone_group_ros.grouping.groups import BOX_METHODS, GroupingParams

METHODS = BOX_METHODS  # ground-dbscan has its own table
#: The methods of the end-to-end table.
E2E_METHODS = ('z-dbscan', 'temporal')

REPO = Path(__file__).resolve().parents[2]
PAPER = {'MOT17-02': 0.635, 'KITTI-0013': 0.781}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``zone-group report``."""
    parser.add_argument('--data', type=Path, default=REPO / '..' / 'shared' / 'data',
                        help='dataset root with mot17/, kitti-tracking/, eth-ucy-groups/ (default ../shared/data)')
    parser.add_argument('--out', type=Path, default=REPO / 'docs' / 'results.md', help='Markdown file to write')
    parser.add_argument('--work', type=Path, help='folder for intermediate files (default: a temp dir)')
    parser.add_argument('--bench-json', type=Path, help='use these `bench pipeline --json` figures instead of '
                                                       'running the benchmark')
    parser.add_argument('--no-bench', action='store_true', help='leave the timing table out')
    parser.add_argument('--synth-frames', type=int, default=150, help='frames of the synthetic scene (default 150)')
    parser.add_argument('--realtime-json', type=Path, help='add the real-time table from this `bench realtime --json` '
                                                           'file (the benchmark takes minutes, so it is not run here)')
    parser.add_argument('--update-realtime', action='store_true',
                        help='only replace the real-time section of the existing --out with --realtime-json')
    parser.add_argument('--no-detectors', action='store_true',
                        help='leave out the rows that run a detector on the synthetic scene')


def _zone_group(*argv: str) -> str:
    """Run a zone-group subcommand in this process; return what it printed; raise on failure."""
    from zone_group_ros.cli.main import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(list(argv))
    if code != 0:
        raise RuntimeError(f'zone-group {" ".join(argv)} exited with {code}')
    return buffer.getvalue()


def _evaluate(dataset: str, seq: Path, labels: Path, out: Path, config: Path, *extra: str) -> dict[str, Any]:
    _zone_group('evaluate-sequence', '--dataset', dataset, '--seq', str(seq), '--labels', str(labels), '--methods',
                'all', '--out', str(out), '--config', str(config), *extra)
    return json.loads((out / 'summary.json').read_text())


REALTIME_BEGIN, REALTIME_END = '<!-- realtime: zone-group report --realtime-json -->', '<!-- /realtime -->'


def render_realtime(result: dict[str, Any]) -> list[str]:
    """The real-time section (``zone-group bench realtime``), between markers so that it can be replaced alone."""
    from zone_group_ros.bench.realtime import format_table

    return [REALTIME_BEGIN, '## Real time: the launched pipeline at camera rates', '',
            'From one `zone-group bench realtime --json` run (three node processes over DDS, the synthetic scene at 1x; '
            'config/synthetic.yaml, detector HOG). Answered = /pedestrian_groups messages, skipped = images the '
            'tracker counted as skipped, coasted = answered with the last known boxes under overload (max_latency). '
            'Latencies in ms, median/p95: detector = image -> /pedestrians, grouping = /pedestrians -> '
            '/keyframe_groups, image -> groups = image -> /pedestrian_groups. CPU = share of one core per node. '
            'Tracked IoU = published group boxes between keyframes vs the true group boxes (one-to-one).', '',
            format_table(result), REALTIME_END, '']


def _splice_realtime(path: Path, result: dict[str, Any]) -> str:
    """``path``'s text with its real-time section replaced (or appended)."""
    text = path.read_text(encoding='utf-8') if path.is_file() else '# Evaluation results\n'
    section = '\n'.join(render_realtime(result))
    if REALTIME_BEGIN in text and REALTIME_END in text:
        head, rest = text.split(REALTIME_BEGIN, 1)
        return head + section + rest.split(REALTIME_END, 1)[1].lstrip('\n')
    return text.rstrip('\n') + '\n\n' + section


def run(args: argparse.Namespace) -> int:
    """Build the report."""
    if args.update_realtime:
        if args.realtime_json is None:
            print('zone-group report: error: --update-realtime needs --realtime-json', file=sys.stderr)
            return 2
        args.out.write_text(_splice_realtime(args.out, json.loads(args.realtime_json.read_text())), encoding='utf-8')
        print(f'wrote the real-time section of {args.out}', file=sys.stderr)
        return 0
    work = args.work or Path(tempfile.mkdtemp(prefix='zone_group_report_'))
    work.mkdir(parents=True, exist_ok=True)
    data: Path = args.data.resolve()
    started = time.monotonic()
    rows: list[tuple[str, str, str, dict[str, Any]]] = []   # (dataset, frames, labels, summary)
    detected: list[tuple[str, str, str, dict[str, Any]]] = []   # the same, with detector boxes
    proposer: dict[str, float] = {}   # ETH/UCY scene -> ARI of the label proposer against the human labels
    skipped: list[str] = []
    cfg = REPO / 'config'

    mot = data / 'mot17' / 'MOT17-02-FRCNN'
    if (mot / 'gt' / 'gt.txt').is_file():
        labels = work / 'mot17-02-groups.csv'
        _zone_group('label-groups', '--format', 'mot', '--boxes', str(mot / 'gt' / 'gt.txt'), '--out', str(labels))
        rows.append(('MOT17-02', '1-10', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-10', cfg / 'mot17.yaml',
                                                               '--frames', '1:10')))
        rows.append(('MOT17-02', 'all', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-all', cfg / 'mot17.yaml')))
        if (mot / 'det').is_dir() and list((mot / 'det').glob('*.txt')):
            detected.append(('MOT17-02', 'all', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-det',
                                                                       cfg / 'mot17.yaml', '--boxes', 'det')))
        if (mot / 'img1').is_dir() and list((mot / 'img1').iterdir()):
            with contextlib.redirect_stderr(io.StringIO()):
                detected.append(('MOT17-02', 'with images', 'proposed',
                                 _evaluate('mot17', mot, labels, work / 'mot17-ssdlite', cfg / 'mot17.yaml',
                                           '--boxes', 'ssdlite')))
    else:
        skipped.append(f'MOT17-02 (no {mot / "gt" / "gt.txt"})')

    kitti = data / 'kitti-tracking' / 'training' / 'label_02' / '0013.txt'
    if kitti.is_file():
        labels = work / 'kitti-0013-groups.csv'
        _zone_group('label-groups', '--format', 'kitti', '--boxes', str(kitti), '--out', str(labels))
        from zone_group_ros.datasets.readers import read_group_labels

        first = sorted(read_group_labels(labels))[:10]
        rows.append(('KITTI-0013', f'{first[0]}-{first[-1]} (first 10 with pedestrians)', 'proposed',
                     _evaluate('kitti', kitti, labels, work / 'kitti-10', cfg / 'kitti.yaml', '--frames',
                               f'{first[0]}:{first[-1]}')))
        rows.append(('KITTI-0013', 'all', 'proposed', _evaluate('kitti', kitti, labels, work / 'kitti-all',
                                                                 cfg / 'kitti.yaml')))
    else:
        skipped.append(f'KITTI-0013 (no {kitti})')

    ethucy = data / 'eth-ucy-groups'
    if ethucy.is_dir():
        converted = work / 'ethucy'
        with contextlib.redirect_stderr(io.StringIO()):
            _zone_group('ethucy', str(ethucy), '--out', str(converted))
        for scene in sorted(p for p in converted.iterdir() if (p / 'seqinfo.ini').is_file()):
            printed = _zone_group('label-groups', '--format', 'mot', '--boxes', str(scene / 'gt' / 'gt.txt'), '--out',
                                  str(work / f'proposed-{scene.name}.csv'), '--truth', str(scene / 'groups.csv'))
            match = re.search(r'mean per-frame ARI against .*: ([-0-9.]+) over', printed)
            if match:
                proposer[scene.name] = float(match.group(1))
            rows.append((f'ETH/UCY {scene.name}', 'all', 'human', _evaluate('ethucy', scene, scene / 'groups.csv',
                                                                             work / f'eth-{scene.name}', cfg / 'ethucy.yaml')))
    else:
        skipped.append(f'ETH/UCY (no {ethucy})')

    synth = work / 'synthetic'
    if not synth.exists():
        with contextlib.redirect_stderr(io.StringIO()):
            _zone_group('synth', '--out', str(synth), '--frames', str(args.synth_frames), '--seed', '0',
                        '--no-progress')
    rows.append(('synthetic (seed 0)', 'all', 'exact', _evaluate('mot17', synth, synth / 'groups.csv',
                                                                work / 'synth-eval', cfg / 'synthetic.yaml')))
    if not args.no_detectors:
        with contextlib.redirect_stderr(io.StringIO()):
            detected.append(('synthetic (seed 0)', 'all', 'exact',
                             _evaluate('mot17', synth, synth / 'groups.csv', work / 'synth-hog', cfg / 'synthetic.yaml',
                                       '--boxes', 'hog')))

    from zone_group_ros.evaluation import ground_compare
    from zone_group_ros.geometry.evaluate import format_table, kitti_table
    from zone_group_ros.geometry.evaluate import evaluate_synth as _synth_score

    kitti_labels = work / 'kitti-0013-groups.csv'
    metric = ground_compare.run_all(data, synth, kitti_labels if kitti_labels.is_file() else None, cfg)
    locate_rows = kitti_table(data / 'kitti-tracking')
    from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
    from zone_group_ros.geometry.ground import CueModel

    scene = simulate(SynthConfig(frames=args.synth_frames, seed=0))
    synth_scores = {'foot line only (the configured synthetic setting)': _synth_score(scene, CueModel(use_height=False)),
                    'foot line + box height (defaults)': _synth_score(scene)}
    ground_md = render_ground(locate_rows, format_table(locate_rows) if locate_rows else '', synth_scores) \
        + ground_compare.render(metric, GroupingParams.from_yaml(cfg / 'synthetic.yaml').ground_eps)

    bench: dict[str, Any] | None = None
    if args.bench_json is not None:
        bench = json.loads(args.bench_json.read_text())
    elif not args.no_bench:
        bench_file = work / 'bench_pipeline.json'
        subprocess.run([sys.executable, '-m', 'zone_group_ros.cli.main', 'bench', 'pipeline', '--json', str(bench_file)],
                       check=True)
        bench = json.loads(bench_file.read_text())

    args.out.parent.mkdir(parents=True, exist_ok=True)
    text = render(rows, skipped, bench, proposer, time.monotonic() - started, detected)
    if args.realtime_json is not None:
        text += '\n' + '\n'.join(render_realtime(json.loads(args.realtime_json.read_text())))
    text = text.rstrip('\n') + '\n\n' + '\n'.join(ground_md).rstrip('\n') + '\n'
    args.out.write_text(text, encoding='utf-8')
    print(f'wrote {args.out}', file=sys.stderr)
    return 0


def render_ground(locate_rows: list[Any], table: str, synth: dict[str, Any]) -> list[str]:
    """The ground-position section: the KITTI table (``zone-group evaluate-locate`` prints it) and the synthetic
    scene's errors."""
    out = ['## Ground positions (zone_group_ros.geometry)', '',
           'KITTI tracking 0013 and 0016, label boxes of pedestrians not truncated, occlusion <= 1, closer than 40 m, '
           'against the labels\' own 3-D `location`: relative range error |r - r_true| / r_true and lateral error '
           '(across the true viewing direction), medians. `zone-group evaluate-locate` prints this table. The box '
           'height cue\'s scale is measured on the pedestrians nearer than 10 m (known mounting); the '
           'self-calibration uses a 1.79 m box-height prior measured on the other KITTI sequences.', '']
    out += [table if table else 'KITTI absent: skipped.', '']
    out += ['Synthetic scene (seed 0, the generator\'s exact camera), every unclipped person of every frame, '
            'error |p - p_true| / range_true:', '', '| cues | people | median | p95 | max |', '|---|---:|---:|---:|---:|']
    for name, sc in synth.items():
        out.append(f'| {name} | {sc.placed}/{sc.people} | {100 * sc.median_rel:.2f} % | {100 * sc.p95_rel:.2f} % | '
                   f'{100 * sc.max_rel:.2f} % |')
    return out + ['']


def _commit() -> str:
    try:
        return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=REPO, capture_output=True, text=True,
                              timeout=10).stdout.strip() or 'unknown'
    except OSError:
        return 'unknown'


def _f(value: float | None) -> str:
    return '-' if value is None else f'{value:.3f}'


def render(rows: list[tuple[str, str, str, dict[str, Any]]], skipped: list[str], bench: dict[str, Any] | None,
           proposer: dict[str, float], seconds: float,
           detected: list[tuple[str, str, str, dict[str, Any]]] | None = None) -> str:
    """The Markdown page."""
    out = ['# Evaluation results', '',
           f'Generated by `zone-group report` (commit {_commit()}, {time.strftime("%Y-%m-%d")}, '
           f'{platform.machine()} with {_cpus()} CPUs, {seconds:.0f} s). Do not edit by hand: rerun the command.', '',
           'Mean per-frame Adjusted Rand Index (the paper\'s measure) of each grouping method, ground-truth boxes.',
           '`temporal` is the online method beyond the paper (evidence over keyframes, `associate` track ids: the',
           'dataset\'s ids are ignored); the others group each frame on its own.',
           'F1@2/3 and F1@1 are group F1 scores with the GCFF match rule |G∩T|/max(|G|,|T|) >= t.', '']
    head = '| data | frames | labels | ' + ' | '.join(METHODS) + ' | paper Z-DBSCAN |'
    out += ['## ARI', '', head, '|' + '---|' * (4 + len(METHODS))]
    for name, frames, labels, summary in rows:
        by = {r['method']: r for r in summary['methods']}
        best = max((by[m]['mean_ari'] or -2.0 for m in METHODS), default=None)
        cells = []
        for m in METHODS:
            v = by[m]['mean_ari']
            cells.append(f'**{_f(v)}**' if v is not None and v == best else _f(v))
        paper = PAPER.get(name)
        out.append(f'| {name} | {frames} | {labels} | ' + ' | '.join(cells) + f' | {_f(paper) if paper else ""} |')
    out += ['', '## F1@2/3 / F1@1', '', '| data | frames | ' + ' | '.join(METHODS) + ' |',
            '|' + '---|' * (2 + len(METHODS))]
    for name, frames, _labels, summary in rows:
        by = {r['method']: r for r in summary['methods']}
        out.append(f'| {name} | {frames} | ' + ' | '.join(f'{_f(by[m]["f1_2_3"])} / {_f(by[m]["f1_1"])}'
                                                         for m in METHODS) + ' |')
    out += ['', 'Frames and pedestrians compared:', '']
    for name, frames, _labels, summary in rows:
        r = summary['methods'][0]
        out.append(f'- {name}, {frames}: {r["frames"]} frames, {r["pedestrians"]} pedestrians ({summary["boxes"]})')
    out += render_end_to_end(rows, detected or [])
    if skipped:
        out += ['', 'Skipped (data absent): ' + '; '.join(skipped) + '.']
    checked = ', '.join(f'{k} {v:.3f}' for k, v in sorted(proposer.items())) or 'not measured (ETH/UCY absent)'
    out += ['', '## Where our labels differ from the paper\'s', '',
            '- **MOT17-02 and KITTI-0013**: the paper\'s annotators\' group labels were not released. The labels here',
            '  are proposed by `zone-group label-groups` from the full ground-truth trajectories (people who stay close',
            '  relative to their box size, at similar depth and velocity, for a sustained time): an approximation of',
            f'  human annotation. Its mean ARI against the human ETH/UCY labels: {checked}. It also groups people',
            '  standing together (MOT17-02\'s background crowd), which the paper\'s annotators may not have done.',
            '  The paper\'s ten frames are not identified; we use the first ten with pedestrians.',
            '- **ETH/UCY**: real human group labels, but overhead views with boxes synthesised from the ground-plane',
            '  scale (no detector boxes exist). The zone method assumes a forward-looking camera whose depth grows',
            '  upwards in the image; in these views it does not, so its zones carry no depth meaning there.',
            '- **Synthetic**: exact labels by construction; a forward-looking camera 1.5 m high, the situation the',
            '  zone method is designed for.', '']
    if bench:
        out += render_bench(bench)
    return '\n'.join(out) + '\n'


def render_end_to_end(rows: list[tuple[str, str, str, dict[str, Any]]],
                      detected: list[tuple[str, str, str, dict[str, Any]]]) -> list[str]:
    """End-to-end scores beside the ARI over the detected pedestrians, ground-truth and detector boxes."""
    out = ['', '## End to end: against all true pedestrians and groups', '',
           'ARI\\* is over the detected (matched) pedestrians only, as above; *ped rec* is the share of the true',
           'pedestrians present in the output (found by the detector, matched at IoU 0.5 and kept by the filter),',
           'and the group F1 at the half / 2/3 / exact criteria (|G∩T| >= t·max(|G|,|T|), one to one, singletons',
           'included) is against **all** true groups: a true group whose members were not detected counts as',
           'missed, and a false detection makes its group wrong. Ground-truth boxes score below 1 only where the',
           'object filter drops people (far away, low visibility).', '',
           '| data | frames | boxes | method | ped rec | ARI\\* | F1 1/2 | F1 2/3 | F1 1 | P / R at 2/3 |',
           '|---|---|---|---|---|---|---|---|---|---|']
    for name, frames, _labels, summary in [*rows, *detected]:
        by = {r['method']: r for r in summary['methods']}
        for m in E2E_METHODS:
            r = by.get(m)
            if r is None or 'e2e_pedestrian_recall' not in r:
                continue
            out.append(f'| {name} | {frames} | {summary["boxes"]} | {m} | {_f(r["e2e_pedestrian_recall"])} | '
                       f'{_f(r["mean_ari"])} | {_f(r["e2e_f1_half"])} | {_f(r["e2e_f1_2_3"])} | {_f(r["e2e_f1_1"])} | '
                       f'{_f(r["e2e_precision_2_3"])} / {_f(r["e2e_recall_2_3"])} |')
    return out


def render_bench(bench: dict[str, Any]) -> list[str]:
    """The paper's Table 5: detection + tracking time per ten-frame window, individuals vs groups."""
    out = ['## Detection + tracking time (the paper\'s Table 5)', '',
           'Per ten-frame window (detect and group on the first frame, track the rest), from one `zone-group bench '
           'pipeline` run; individuals = one tracker per pedestrian, groups = one tracker per group.', '',
           '| scene | method | detect ms | group ms | track ms (individuals) | track ms (groups) | total ms '
           '(individuals) | total ms (groups) | time saved |', '|---|---|---|---|---|---|---|---|---|']
    for scene, entry in _bench_scenes(bench):
        for method, r in entry.items():
            ti, tg = r['total_ms_individuals'], r['total_ms_groups']
            saved = f'{100.0 * (ti - tg) / ti:.1f}%' if ti else '-'
            out.append(f'| {scene} | {method} | {r["detect_ms"]:.0f} | {r["group_ms"]:.1f} | '
                       f'{r["track_ms_individuals"]:.0f} | {r["track_ms_groups"]:.0f} | {ti:.0f} | {tg:.0f} | {saved} |')
    settings = bench.get('settings', {})
    if settings:
        out += ['', f"Tracker {settings.get('tracker')} at scale {settings.get('scale')}, {settings.get('threads')} "
                    f"thread(s), {settings.get('repeats')} repeat(s), boxes from {settings.get('boxes')}."]
    for scene, entry in (bench.get('scenes') or {}).items():
        if isinstance(entry, dict) and 'note' in entry:
            out.append(f"- {scene}: detector {entry.get('detector')}, {entry['note']}.")
    out += ['', 'The paper reports 4.5%-14.1% less total time with groups (Table 5; five tests per method).', '']
    return out


def _bench_scenes(bench: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """(scene, {method: figures}) from the bench JSON (see zone_group_ros.bench.pipeline)."""
    scenes = bench.get('scenes', bench)
    if isinstance(scenes, dict):
        return [(name, entry.get('methods', entry)) for name, entry in scenes.items()]
    return [(entry.get('name', f'scene {i}'), entry['methods']) for i, entry in enumerate(scenes)]


def _cpus() -> int:
    import os

    return os.cpu_count() or 0
