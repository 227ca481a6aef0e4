"""``zone-group report``: regenerate ``docs/results.md``, the evaluation next to the paper's numbers.

Runs the evaluation API on the data that is at hand (what ``label-groups``, ``ethucy``, ``synth`` and
``evaluate-sequence`` run; ``bench pipeline`` as a child process) and writes one Markdown page
(:mod:`zone_group_ros.evaluation.report` renders it):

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
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ConfigError
from zone_group_ros.evaluation.report import (
    REALTIME_BEGIN,
    REALTIME_END,
    REPO,
    render,
    render_detector,
    render_ground,
    render_realtime,
    splice_realtime,
)

#: (dataset, frames, labels, evaluate-sequence summary): one row of the report's tables.
Row = tuple[str, str, str, dict[str, Any]]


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
    parser.add_argument('--batch-json', type=Path, action='append', default=[], metavar='RESULTS',
                        help='add the tables of a `zone-group batch` run from its results.json (repeatable)')


@dataclass
class _Tables:
    """What the report collects before rendering."""

    rows: list[Row] = field(default_factory=list)        # ground-truth boxes
    detected: list[Row] = field(default_factory=list)    # the same, with detector boxes
    proposer: dict[str, float] = field(default_factory=dict)   # ETH/UCY scene -> ARI of the proposer vs human labels
    skipped: list[str] = field(default_factory=list)
    #: the default detector per MOT17 sequence: (name, tuned on, frames, counts, kept counts, median ms)
    detector: list[tuple[str, bool, int, Any, Any, float]] = field(default_factory=list)


#: The MOT17 sequences that changed a choice of the default detector's parameters (docs/detector.md); the report
#: gives the others apart, as unseen.
DETECTOR_TUNED_ON = ('MOT17-10-FRCNN', 'MOT17-11-FRCNN')
#: The synthetic scene's detector rows: the default backend and plain HOG, the baseline it replaced.
SYNTH_DETECTORS = ('zone_hog', 'hog')


def _evaluate(dataset: str, seq: Path, labels: Path, out: Path, config: Path, frames: tuple[int, int] | None = None,
              boxes: str = 'gt') -> dict[str, Any]:
    """Every single-frame method and temporal on one sequence (``evaluate-sequence``); its summary.json."""
    from zone_group_ros.evaluation.sequence import evaluate_to_folder

    evaluate_to_folder(dataset, seq, labels, out, config, boxes=boxes, frames=frames)
    return json.loads((out / 'summary.json').read_text())


def _propose(fmt: str, boxes: Path, out: Path, truth: Path | None = None) -> float | None:
    """Propose group labels for a ground-truth box file into ``out`` (``label-groups``); with ``truth``, return
    their mean per-frame ARI against it, to the 3 decimals ``label-groups`` prints (None when not a number)."""
    from zone_group_ros.datasets.groups_csv import read_group_labels, write_group_labels
    from zone_group_ros.datasets.label_groups import mean_ari
    from zone_group_ros.evaluation.labels import propose_file_labels

    labels = propose_file_labels(fmt, boxes).labels
    write_group_labels(out, labels)
    if truth is None:
        return None
    ari, _ = mean_ari(labels, read_group_labels(truth))
    return None if math.isnan(ari) else float(f'{ari:.3f}')


def _mot17(data: Path, work: Path, cfg: Path, tables: _Tables) -> None:
    mot = data / 'mot17' / 'MOT17-02-FRCNN'
    if not (mot / 'gt' / 'gt.txt').is_file():
        tables.skipped.append(f'MOT17-02 (no {mot / "gt" / "gt.txt"})')
        return
    labels = work / 'mot17-02-groups.csv'
    config = cfg / 'mot17.yaml'
    _propose('mot', mot / 'gt' / 'gt.txt', labels)
    tables.rows.append(('MOT17-02', '1-10', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-10', config,
                                                                  (1, 10))))
    tables.rows.append(('MOT17-02', 'all', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-all', config)))
    if (mot / 'det').is_dir() and list((mot / 'det').glob('*.txt')):
        tables.detected.append(('MOT17-02', 'all', 'proposed', _evaluate('mot17', mot, labels, work / 'mot17-det',
                                                                         config, boxes='det')))
    if (mot / 'img1').is_dir() and list((mot / 'img1').iterdir()):
        with contextlib.redirect_stderr(io.StringIO()):
            tables.detected.append(('MOT17-02', 'with images', 'proposed',
                                    _evaluate('mot17', mot, labels, work / 'mot17-ssdlite', config, boxes='ssdlite')))


def _kitti(data: Path, work: Path, cfg: Path, tables: _Tables) -> None:
    from zone_group_ros.datasets.groups_csv import read_group_labels

    kitti = data / 'kitti-tracking' / 'training' / 'label_02' / '0013.txt'
    if not kitti.is_file():
        tables.skipped.append(f'KITTI-0013 (no {kitti})')
        return
    labels = work / 'kitti-0013-groups.csv'
    _propose('kitti', kitti, labels)
    first = sorted(read_group_labels(labels))[:10]
    tables.rows.append(('KITTI-0013', f'{first[0]}-{first[-1]} (first 10 with pedestrians)', 'proposed',
                        _evaluate('kitti', kitti, labels, work / 'kitti-10', cfg / 'kitti.yaml',
                                  (first[0], first[-1]))))
    tables.rows.append(('KITTI-0013', 'all', 'proposed', _evaluate('kitti', kitti, labels, work / 'kitti-all',
                                                                    cfg / 'kitti.yaml')))


def _ethucy(data: Path, work: Path, cfg: Path, tables: _Tables) -> None:
    from zone_group_ros.datasets import ethucy

    root = data / 'eth-ucy-groups'
    if not root.is_dir():
        tables.skipped.append(f'ETH/UCY (no {root})')
        return
    converted = work / 'ethucy'
    with contextlib.redirect_stderr(io.StringIO()):
        for scene_dir, out in ethucy.find_scenes(root, converted):
            ethucy.write_mot_sequence(ethucy.convert_scene(scene_dir), out, reference=scene_dir / 'reference.png')
    for scene in sorted(p for p in converted.iterdir() if (p / 'seqinfo.ini').is_file()):
        ari = _propose('mot', scene / 'gt' / 'gt.txt', work / f'proposed-{scene.name}.csv', scene / 'groups.csv')
        if ari is not None:
            tables.proposer[scene.name] = ari
        tables.rows.append((f'ETH/UCY {scene.name}', 'all', 'human', _evaluate(
            'ethucy', scene, scene / 'groups.csv', work / f'eth-{scene.name}', cfg / 'ethucy.yaml')))


def _synthetic(work: Path, cfg: Path, frames: int, detectors: bool, tables: _Tables) -> Path:
    """The synthetic scene's rows (generated once into ``work/synthetic``, seed 0); returns its folder."""
    from zone_group_ros.datasets.synth import generate_sequence
    from zone_group_ros.datasets.synth_scene import SynthConfig

    synth = work / 'synthetic'
    if not synth.exists():
        generate_sequence(synth, SynthConfig(frames=frames, seed=0))
    config = cfg / 'synthetic.yaml'
    tables.rows.append(('synthetic (seed 0)', 'all', 'exact', _evaluate('mot17', synth, synth / 'groups.csv',
                                                                       work / 'synth-eval', config)))
    if detectors:
        for backend in SYNTH_DETECTORS:
            with contextlib.redirect_stderr(io.StringIO()):
                tables.detected.append(('synthetic (seed 0)', 'all', 'exact', _evaluate(
                    'mot17', synth, synth / 'groups.csv', work / f'synth-{backend}', config, boxes=backend)))
    return synth


def _mot17_detector(data: Path, tables: _Tables) -> None:
    """The default detector on every MOT17 sequence at hand with its images (``zone-group detect``'s scores)."""
    from zone_group_ros.cli.detect import detect_sequence
    from zone_group_ros.datasets.mot import open_mot_sequence
    from zone_group_ros.detection.base import DEFAULT_BACKEND
    from zone_group_ros.detection.factory import make_detector

    seqs = sorted(p for p in (data / 'mot17').glob('MOT17-*') if (p / 'gt' / 'gt.txt').is_file() and (p / 'img1').is_dir())
    if not seqs:
        tables.skipped.append(f'MOT17 detector rows (no {data / "mot17" / "MOT17-*"} with img1/ and gt/gt.txt)')
        return
    detector = make_detector(DEFAULT_BACKEND, score_threshold=None, classes=('person',))
    for path in seqs:
        seq = open_mot_sequence(path)
        result, kept = detect_sequence(detector, seq, sorted(seq.images))
        tables.detector.append((seq.name, seq.name in DETECTOR_TUNED_ON, result.frames, result.counts, kept,
                                result.median_ms))


def _kept_realtime(path: Path) -> str:
    """The real-time section of the page ``path`` holds now ('' when none): kept when the report is rebuilt
    without ``--realtime-json``, since the benchmark behind it takes minutes and is not run by the report."""
    text = path.read_text(encoding='utf-8') if path.is_file() else ''
    if REALTIME_BEGIN not in text or REALTIME_END not in text:
        return ''
    return REALTIME_BEGIN + text.split(REALTIME_BEGIN, 1)[1].split(REALTIME_END, 1)[0] + REALTIME_END + '\n'


def _ground(data: Path, work: Path, synth: Path, cfg: Path, frames: int) -> list[str]:
    """The ground-position section: KITTI locate errors, the synthetic scene's, ground-dbscan vs Z-DBSCAN."""
    from zone_group_ros.datasets.synth_scene import SynthConfig, simulate
    from zone_group_ros.evaluation import ground_compare
    from zone_group_ros.evaluation.locate import evaluate_synth, format_table, kitti_table
    from zone_group_ros.geometry.ground import CueModel
    from zone_group_ros.grouping.groups import GroupingParams

    kitti_labels = work / 'kitti-0013-groups.csv'
    metric = ground_compare.run_all(data, synth, kitti_labels if kitti_labels.is_file() else None, cfg)
    locate_rows = kitti_table(data / 'kitti-tracking')
    scene = simulate(SynthConfig(frames=frames, seed=0))
    synth_scores = {
        'foot line only (the configured synthetic setting)': evaluate_synth(scene, CueModel(use_height=False)),
        'foot line + box height (defaults)': evaluate_synth(scene),
    }
    return render_ground(locate_rows, format_table(locate_rows) if locate_rows else '', synth_scores) \
        + ground_compare.render(metric, GroupingParams.from_yaml(cfg / 'synthetic.yaml').ground_eps)


def _bench(args: argparse.Namespace, work: Path) -> dict[str, Any] | None:
    """The ``bench pipeline`` figures: from ``--bench-json``, else one run in a child process (unless --no-bench)."""
    if args.bench_json is not None:
        return json.loads(args.bench_json.read_text())
    if args.no_bench:
        return None
    bench_file = work / 'bench_pipeline.json'
    subprocess.run([sys.executable, '-m', 'zone_group_ros.cli.main', 'bench', 'pipeline', '--json', str(bench_file)],
                   check=True)
    return json.loads(bench_file.read_text())


def batch_sections(paths: list[Path]) -> list[str]:
    """Markdown of each ``zone-group batch`` results.json; a file that does not read is a ConfigError naming it."""
    from zone_group_ros.batch.render import render_batch

    lines: list[str] = []
    for path in paths:
        try:
            results = json.loads(path.read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ConfigError(f'--batch-json {path}: not a readable results.json ({exc})') from exc
        if not isinstance(results, dict) or not isinstance(results.get('inputs'), list):
            raise ConfigError(f'--batch-json {path}: not the results.json of zone-group batch (no inputs list)')
        try:
            lines += ['', *render_batch(results)]
        except (AttributeError, KeyError, TypeError, ValueError) as exc:  # entries of the wrong shape
            raise ConfigError(f'--batch-json {path}: not the results.json of zone-group batch '
                              f'({type(exc).__name__}: {exc})') from exc
    return lines


def run(args: argparse.Namespace) -> int:
    """Build the report (or, with --update-realtime, replace its real-time section)."""
    batch_md = batch_sections(args.batch_json)  # checked first: a bad file fails before minutes of work
    if args.update_realtime:
        if args.realtime_json is None:
            print('zone-group report: error: --update-realtime needs --realtime-json', file=sys.stderr)
            return 2
        args.out.write_text(splice_realtime(args.out, json.loads(args.realtime_json.read_text())), encoding='utf-8')
        print(f'wrote the real-time section of {args.out}', file=sys.stderr)
        return 0
    work = args.work or Path(tempfile.mkdtemp(prefix='zone_group_report_'))
    work.mkdir(parents=True, exist_ok=True)
    data: Path = args.data.resolve()
    started = time.monotonic()
    tables = _Tables()
    cfg = REPO / 'config'
    _mot17(data, work, cfg, tables)
    _kitti(data, work, cfg, tables)
    _ethucy(data, work, cfg, tables)
    synth = _synthetic(work, cfg, args.synth_frames, not args.no_detectors, tables)
    if not args.no_detectors:
        _mot17_detector(data, tables)
    ground_md = _ground(data, work, synth, cfg, args.synth_frames)
    bench = _bench(args, work)

    args.out.parent.mkdir(parents=True, exist_ok=True)
    text = render(tables.rows, tables.skipped, bench, tables.proposer, time.monotonic() - started, tables.detected)
    if tables.detector:
        from zone_group_ros.detection.base import DEFAULT_BACKEND

        text = text.rstrip('\n') + '\n' + '\n'.join(render_detector(tables.detector, DEFAULT_BACKEND,
                                                                     DETECTOR_TUNED_ON)) + '\n'
    if args.realtime_json is not None:
        text += '\n' + '\n'.join(render_realtime(json.loads(args.realtime_json.read_text())))
    elif kept := _kept_realtime(args.out):
        text += '\n' + kept
    text = text.rstrip('\n') + '\n\n' + '\n'.join(ground_md).rstrip('\n') + '\n'
    if batch_md:
        text += '\n'.join(batch_md).rstrip('\n') + '\n'
    args.out.write_text(text, encoding='utf-8')
    print(f'wrote {args.out}', file=sys.stderr)
    return 0
