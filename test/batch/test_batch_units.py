"""``zone-group batch`` without Ray: ``--set`` parsing (hypothesis), the sweep grid, inputs, aggregation, rendering,
and the serial runner end to end (failed inputs, resume, sweeps, bags, Ctrl-C, usage errors).

The sequences are tiny synthetic ones (8 frames, 320x180) scored with ground-truth boxes, so the module stays quick.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from zone_group_ros.batch import settings as sweep
from zone_group_ros.batch.aggregate import aggregate, spread
from zone_group_ros.batch.inputs import KIND_BAG, KIND_KITTI, KIND_MOT, detect_kind, expand_inputs
from zone_group_ros.batch.jobs import BatchOptions, Job, make_jobs
from zone_group_ros.batch.render import format_table, render_batch
from zone_group_ros.batch.runner import comparable, run_batch
from zone_group_ros.batch.work import run_job
from zone_group_ros.bench.batch import make_sequences
from zone_group_ros.cli.main import main
from zone_group_ros.errors import BatchError, DatasetError
from zone_group_ros.grouping.groups import GroupingParams

METHODS = 'z-dbscan,kmeans'


@pytest.fixture(scope='module')
def seqs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Three synthetic sequences (seeds 0-2, 8 frames, 320x180) with groups.csv."""
    return make_sequences(tmp_path_factory.mktemp('seqs'), 3, 8, (320, 180))


def _results(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / 'results.json').read_text(encoding='utf-8'))
    return data


# --- --set parsing ------------------------------------------------------------------------------------------

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=1, max_size=6))
def test_set_float_values_round_trip(values: list[float]) -> None:
    axis = sweep.parse_set('grouping_node.eps_ratio=' + ','.join(repr(v) for v in values))
    assert axis.node == 'grouping_node' and axis.param == 'eps_ratio'
    assert [float(v) for v in axis.values] == values


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(min_value=-10**9, max_value=10**9), min_size=1, max_size=6), st.booleans())
def test_set_int_and_bool_values(values: list[int], flag: bool) -> None:
    axis = sweep.parse_set(f'grouping_node.grid_rows={",".join(map(str, values))}')
    assert list(axis.values) == values and all(type(v) is int for v in axis.values)
    assert sweep.parse_set(f'grouping_node.require_consider={str(flag).lower()}').values == (flag,)


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=40))
def test_set_any_text_parses_or_raises_batch_error(text: str) -> None:
    try:
        axis = sweep.parse_set(text)
    except BatchError as exc:
        assert str(exc)
        return
    assert axis.node in sweep.NODES and axis.values


def test_set_lists_and_words() -> None:
    axis = sweep.parse_set('grouping_node.fixed_zone_dividers=[0.6, 0.7],[0.5, 0.8, 0.9]')
    assert axis.values == ([0.6, 0.7], [0.5, 0.8, 0.9])
    assert sweep.parse_set('grouping_node.temporal_base_method=z-dbscan,kmeans').values == ('z-dbscan', 'kmeans')
    assert sweep.parse_set('grouping_node.eps_ratio=1e0').values == (1.0,)


@pytest.mark.parametrize('text, message', [
    ('eps_ratio=1.0', 'expected NODE.PARAM=VALUE'),
    ('grouping_node.eps_ratio', 'expected NODE.PARAM=VALUE'),
    ('tracker_node.scale=0.5', "unknown node 'tracker_node'"),
    ('grouping_node.eps_ratio=', 'empty value'),
    ('grouping_node.eps_ratio=1.0,,2.0', 'empty value'),
    ('grouping_node.fixed_zone_dividers=[0.6', 'unbalanced ['),
    ('grouping_node.eps_ratio={a: 1}', 'is not a number'),
])
def test_set_errors(text: str, message: str) -> None:
    with pytest.raises(BatchError, match=message.replace('[', r'\[')):
        sweep.parse_set(text)


@pytest.mark.parametrize('text, boxes, message', [
    ('grouping_node.no_such=1', 'gt', 'unknown grouping parameter'),
    ('grouping_node.eps_ratio=1.0,-1.0', 'gt', r'eps_ratio must be in \(0, 1e6\], got -1\.0'),
    ('grouping_node.grid_rows=2.5', 'gt', 'grid_rows must be an integer'),
    ('detector_node.hog_scale=1.1', 'gt', 'need a detector backend'),
    ('detector_node.bogus=1', 'hog', "does not take bogus"),
])
def test_validate_names_the_setting(text: str, boxes: str, message: str) -> None:
    with pytest.raises(BatchError, match=message) as info:
        sweep.validate(sweep.grid([sweep.parse_set(text)]), GroupingParams(), boxes)
    assert str(info.value).startswith('--set ')


def test_grid_and_detector_aliases() -> None:
    axes = [sweep.parse_set('grouping_node.eps_ratio=1.0,2.0'), sweep.parse_set('detector_node.hog_scale=1.05,1.1,1.2')]
    combos = sweep.grid(axes)
    assert len(combos) == 6 and combos[1] == {'grouping_node.eps_ratio': 1.0, 'detector_node.hog_scale': 1.1}
    sweep.validate(combos, GroupingParams(), 'hog')
    assert sweep.split_setting(combos[0]) == ({'eps_ratio': 1.0}, {'scale': 1.05})
    assert sweep.grid([]) == [{}]
    with pytest.raises(BatchError, match='more than once'):
        sweep.grid([axes[0], axes[0]])


# --- inputs, jobs, aggregation, rendering ---------------------------------------------------------------------

def test_detect_kind_and_globs(tmp_path: Path, seqs: list[Path]) -> None:
    assert detect_kind(seqs[0]) == KIND_MOT
    (tmp_path / 'a.mcap').write_bytes(b'x')
    (tmp_path / '0013.txt').write_text('')
    assert detect_kind(tmp_path / 'a.mcap') == KIND_BAG and detect_kind(tmp_path / '0013.txt') == KIND_KITTI
    (tmp_path / 'notes.pdf').touch()
    with pytest.raises(DatasetError, match='no such file or folder'):
        detect_kind(tmp_path / 'missing')
    with pytest.raises(DatasetError, match='unknown input'):
        detect_kind(tmp_path / 'notes.pdf')
    assert expand_inputs([str(seqs[0].parent / 'synth-*')]) == seqs
    with pytest.raises(BatchError, match='no input matches'):
        expand_inputs([str(tmp_path / 'nothing-*')])


def test_jobs_have_unique_keys(tmp_path: Path) -> None:
    paths = [tmp_path / 'a' / 'seq', tmp_path / 'b' / 'seq', tmp_path / 'c']
    jobs = make_jobs(paths, sweep.grid([sweep.parse_set('grouping_node.eps_ratio=1.0,2.0')]))
    assert len(jobs) == 6 and len({j.key for j in jobs}) == 6
    assert [j.name for j in jobs[:4]] == ['seq'] * 4 and jobs[4].key == 'c__grouping_node.eps_ratio=1.0'


def test_spread_and_aggregate() -> None:
    s = spread([1.0, 2.0, 3.0, 4.0])
    assert s == {'mean': 2.5, 'std': round(math.sqrt(1.25), 4), 'min': 1.0, 'max': 4.0, 'n': 4}
    entries = [{'status': 'ok', 'settings': {}, 'methods': {'m': {'ari': 0.5, 'f1_1': None}}},
               {'status': 'ok', 'settings': {}, 'methods': {'m': {'ari': 1.0, 'f1_1': 0.2}}},
               {'status': 'failed', 'settings': {}, 'methods': {}}]
    overall = aggregate(entries)
    assert (overall['inputs'], overall['ok'], overall['failed']) == (3, 2, 1)
    assert overall['methods']['m']['ari']['mean'] == 0.75 and overall['methods']['m']['f1_1']['n'] == 1
    assert 'by_setting' not in overall
    lines = render_batch({'inputs': entries, 'overall': overall, 'run': {}})
    assert any(line.startswith('| m | 2 | 0.750 ± 0.250') for line in lines)


# --- the serial runner end to end -----------------------------------------------------------------------------

def test_corrupt_input_fails_alone(tmp_path: Path, seqs: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / 'corrupt'
    shutil.copytree(seqs[0], bad)
    (bad / 'gt' / 'gt.txt').write_text('1,1,10,10,abc,50,1,1,1\n')
    out = tmp_path / 'out'
    code = main(['batch', *map(str, seqs), str(bad), '--serial', '--methods', METHODS, '--out', str(out),
                 '--no-progress'])
    assert code == 1
    results = _results(out)
    assert [e['status'] for e in results['inputs']] == ['ok', 'ok', 'ok', 'failed']
    assert results['overall']['ok'] == 3 and results['overall']['failed'] == 1
    failed = results['inputs'][3]
    assert failed['name'] == 'corrupt' and 'gt.txt:1' in failed['error']
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith('batch: error:')]
    assert errors == [f'batch: error: corrupt: {failed["error"]}']
    assert set(results['inputs'][0]['methods']) == {'z-dbscan', 'kmeans'}
    assert {'ari', 'f1_half', 'f1_2_3', 'f1_1'} <= set(results['inputs'][0]['methods']['z-dbscan'])
    assert (out / 'results' / 'corrupt.json').is_file()


def test_missing_labels_and_unknown_input_fail(tmp_path: Path, seqs: list[Path]) -> None:
    unlabelled = tmp_path / 'unlabelled'
    shutil.copytree(seqs[1], unlabelled)
    (unlabelled / 'groups.csv').unlink()
    (tmp_path / 'empty').mkdir()
    options = BatchOptions(methods=('z-dbscan',))
    jobs = make_jobs([unlabelled, tmp_path / 'empty'], [{}])
    results = run_batch(jobs, options, tmp_path / 'out', serial=True, progress=False)
    errors = [e['error'] for e in results['inputs']]
    assert 'group labels not found' in errors[0] and 'unknown input' in errors[1]


def test_resume_skips_done_inputs(tmp_path: Path, seqs: list[Path]) -> None:
    out = tmp_path / 'out'
    args = ['batch', *map(str, seqs), '--serial', '--methods', 'z-dbscan', '--out', str(out), '--no-progress']
    assert main(args) == 0
    first = _results(out)
    files = {p.name: p.stat().st_mtime_ns for p in (out / 'results').glob('*.json')}
    (out / 'results' / 'synth-01.json').unlink()
    assert main([*args, '--resume']) == 0
    second = _results(out)
    after = {p.name: p.stat().st_mtime_ns for p in (out / 'results').glob('*.json')}
    assert second['run']['skipped'] == 2
    assert after['synth-00.json'] == files['synth-00.json'] and after['synth-02.json'] == files['synth-02.json']
    assert after['synth-01.json'] != files['synth-01.json']
    assert comparable(first) == comparable(second)
    other = ['batch', *map(str, seqs), '--serial', '--methods', 'kmeans', '--out', str(out), '--resume']
    assert main(other) == 2  # --resume over a run with other options
    assert main([*args, '--resume', '--timeout', '600']) == 0  # a longer --timeout for what timed out is fine
    assert _results(out)['run']['skipped'] == 3


def test_sweep_makes_the_grid(tmp_path: Path, seqs: list[Path]) -> None:
    out = tmp_path / 'out'
    assert main(['batch', *map(str, seqs[:2]), '--serial', '--methods', 'z-dbscan', '--out', str(out),
                 '--set', 'grouping_node.eps_ratio=1.0,2.0', '--no-progress']) == 0
    results = _results(out)
    assert [(e['name'], e['settings']['grouping_node.eps_ratio']) for e in results['inputs']] == [
        ('synth-00', 1.0), ('synth-00', 2.0), ('synth-01', 1.0), ('synth-01', 2.0)]
    blocks = results['overall']['by_setting']
    assert [b['label'] for b in blocks] == ['grouping_node.eps_ratio=1.0', 'grouping_node.eps_ratio=2.0']
    assert all(b['ok'] == 2 for b in blocks)
    assert blocks[0]['methods'] != blocks[1]['methods']
    assert 'setting grouping_node.eps_ratio=1.0: 2 ok' in format_table(results)


def test_bag_scores_like_its_sequence(tmp_path: Path, seqs: list[Path]) -> None:
    from zone_group_ros.bags.convert import convert_sequence
    from zone_group_ros.datasets.groups_csv import read_group_labels
    from zone_group_ros.datasets.mot import open_mot_sequence

    seq = open_mot_sequence(seqs[2])
    convert_sequence(seq, tmp_path / 'bag', labels=read_group_labels(seqs[2] / 'groups.csv'), progress=False)
    convert_sequence(seq, tmp_path / 'nolabels', progress=False)
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(mcap.read_bytes()[:40])
    options = BatchOptions(methods=('z-dbscan', 'temporal'))
    jobs = make_jobs([seqs[2], tmp_path / 'bag', tmp_path / 'nolabels', broken], [{}])
    results = run_batch(jobs, options, tmp_path / 'out', serial=True, progress=False)
    folder, bag, nolabels, corrupt = results['inputs']
    assert bag['kind'] == 'bag' and bag['status'] == 'ok', bag['error']
    assert bag['methods'] == folder['methods']
    assert nolabels['status'] == 'ok' and nolabels['methods']['z-dbscan']['ari'] is None
    assert nolabels['methods']['z-dbscan']['groups_per_frame'] == folder['methods']['z-dbscan']['groups_per_frame']
    assert corrupt['status'] == 'failed' and 'broken.mcap' in corrupt['error']
    # a detector on the bag's JPEGs finds what it finds on the folder's (the same bytes)
    hog = run_batch(jobs[:2], BatchOptions(boxes='hog', methods=('z-dbscan',)), tmp_path / 'hog', serial=True,
                    progress=False)
    assert [e['status'] for e in hog['inputs']] == ['ok', 'ok'], hog['inputs'][1]['error']
    assert hog['inputs'][0]['methods'] == hog['inputs'][1]['methods']


def test_ctrl_c_writes_what_is_done(tmp_path: Path, seqs: list[Path]) -> None:
    calls: list[str] = []

    def interrupted_second(job: Job, options: BatchOptions) -> dict[str, Any]:
        calls.append(job.key)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return run_job(job, options)

    jobs = make_jobs(seqs, [{}])
    results = run_batch(jobs, BatchOptions(methods=('z-dbscan',)), tmp_path / 'out', serial=True, progress=False,
                        work=interrupted_second)
    assert results['run']['interrupted'] is True
    assert [e['name'] for e in results['inputs']] == ['synth-00']
    assert results['run']['pending'] == ['synth-01', 'synth-02']
    assert _results(tmp_path / 'out')['run']['interrupted'] is True


@pytest.mark.parametrize('extra, message', [
    (['--set', 'grouping_node.bogus=1'], 'unknown grouping parameter'),
    (['--methods', 'z-dbscan,nope'], 'unknown method'),
    (['--boxes', 'nodetector'], 'unknown detector backend'),
])
def test_usage_errors_exit_2(tmp_path: Path, seqs: list[Path], extra: list[str], message: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['batch', str(seqs[0]), '--serial', '--out', str(tmp_path / 'o'), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'o' / 'results.json').exists()


@pytest.fixture
def no_ray_address(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.delenv('RAY_ADDRESS', raising=False)
    yield


def test_glob_without_match_exits_2(tmp_path: Path, no_ray_address: None) -> None:
    assert main(['batch', str(tmp_path / 'none-*'), '--out', str(tmp_path / 'o')]) == 2


def test_kitti_label_file_with_groups_beside_it(tmp_path: Path, seqs: list[Path]) -> None:
    from zone_group_ros.datasets.groups_csv import read_group_labels, write_group_labels
    from zone_group_ros.datasets.mot import read_mot_boxes

    labels_dir = tmp_path / 'training' / 'label_02'
    labels_dir.mkdir(parents=True)
    rows = []
    for frame_no, frame in read_mot_boxes(seqs[0] / 'gt' / 'gt.txt').items():  # KITTI frames are 0-based
        for p in frame.pedestrians:
            rows.append(f'{frame_no - 1} {p.id} Pedestrian 0 0 0 {p.box.x:.2f} {p.box.y:.2f} {p.box.x2:.2f} '
                        f'{p.box.y2:.2f} 1.7 0.6 0.8 1 1 10 0')
    (labels_dir / '0001.txt').write_text('\n'.join(rows) + '\n')
    (labels_dir / '0002.txt').write_text('\n'.join(rows) + '\n')
    truth = read_group_labels(seqs[0] / 'groups.csv')
    write_group_labels(labels_dir / '0001.groups.csv', {f - 1: g for f, g in truth.items()})
    jobs = make_jobs([labels_dir / '0001.txt', labels_dir / '0002.txt'], [{}])
    results = run_batch(jobs, BatchOptions(methods=('z-dbscan',)), tmp_path / 'out', serial=True, progress=False)
    ok, unlabelled = results['inputs']
    assert ok['kind'] == 'kitti' and ok['status'] == 'ok', ok['error']
    assert ok['name'] == '0001.txt' and ok['frames'] == 8 and ok['labels'].endswith('0001.groups.csv')
    assert unlabelled['status'] == 'failed' and 'group labels not found' in unlabelled['error']
    hog = run_batch(jobs[:1], BatchOptions(boxes='hog'), tmp_path / 'hog', serial=True, progress=False)
    assert 'needs the KITTI images' in hog['inputs'][0]['error']


@pytest.mark.parametrize('boxes', ['fasterrcnn', 'onnx'])
def test_serial_gpu_batch_without_a_gpu_fails_with_one_line(tmp_path: Path, seqs: list[Path], boxes: str,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    import onnxruntime
    import torch

    if torch.cuda.is_available() or 'CUDAExecutionProvider' in onnxruntime.get_available_providers():
        pytest.skip('this machine has a GPU stack: the check has nothing to refuse')
    code = main(['batch', str(seqs[0]), '--boxes', boxes, '--device', 'cuda', '--serial', '--out',
                 str(tmp_path / 'o'), '--no-progress'])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f'zone-group batch: error: --boxes {boxes} --device cuda: ')
    assert not (tmp_path / 'o' / 'results.json').exists()


def test_progress_bar_counts_the_inputs(tmp_path: Path, seqs: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['batch', *map(str, seqs), '--serial', '--methods', 'z-dbscan', '--out', str(tmp_path / 'o')]) == 0
    err = capsys.readouterr().err
    assert 'batch: 100%' in err and '3/3' in err
    assert main(['batch', *map(str, seqs), '--serial', '--methods', 'z-dbscan', '--out', str(tmp_path / 'o'),
                 '--no-progress']) == 0
    assert '3/3' not in capsys.readouterr().err


def test_timeout_fails_the_slow_input_only(tmp_path: Path, seqs: list[Path], monkeypatch: pytest.MonkeyPatch) -> None:
    import time

    from zone_group_ros.batch import work

    evaluate = work._evaluate

    def slow_second(job: Job, options: BatchOptions) -> dict[str, Any]:
        if job.name == 'synth-01':
            time.sleep(60)
        return evaluate(job, options)

    monkeypatch.setattr(work, '_evaluate', slow_second)
    start = time.perf_counter()
    results = run_batch(make_jobs(seqs, [{}]), BatchOptions(methods=('z-dbscan',), timeout=2.0), tmp_path / 'o',
                        serial=True, progress=False)
    assert time.perf_counter() - start < 40
    assert [e['status'] for e in results['inputs']] == ['ok', 'failed', 'ok']
    assert results['inputs'][1]['error'] == 'timed out after 2 s (--timeout)'


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_signal_writes_what_is_done_and_resume_finishes(tmp_path: Path, sig: str) -> None:
    import signal
    import subprocess
    import sys
    import time

    # the signal, sent once the first result is written, must find work left: the first input also pays the
    # imports, so the others must take longer than this process takes to notice it on a loaded machine (six of
    # 8 frames were all done 1.1 s in on an idle one, six of 40 in 5.1 s under make test)
    n = 16
    seqs = make_sequences(tmp_path / 'seqs', n, 40, (320, 180))
    out = tmp_path / 'out'
    args = ['batch', *map(str, seqs), '--serial', '--boxes', 'hog', '--methods', 'z-dbscan', '--out', str(out),
            '--no-progress']
    # SIGINT at its default in the child, as under a terminal: a test run started as a background job passes it
    # on ignored, and the batch would then rightly not stop
    proc = subprocess.Popen([str(Path(sys.executable).parent / 'zone-group'), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while not any((out / 'results').glob('*.json')) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err[-2000:]
    assert 'batch: interrupted:' in err and 'Traceback' not in err
    first = _results(out)
    done = len(first['inputs'])
    assert first['run']['interrupted'] is True and 1 <= done < n
    assert len(first['run']['pending']) == n - done
    assert main([*args, '--resume']) == 0
    second = _results(out)
    assert second['run']['skipped'] == done and second['overall']['ok'] == n


def test_results_csv_has_a_row_per_input_and_method(tmp_path: Path, seqs: list[Path]) -> None:
    import csv

    bad = tmp_path / 'corrupt'
    shutil.copytree(seqs[0], bad)
    (bad / 'gt' / 'gt.txt').write_text('1,2,not,a,number\n')
    out = tmp_path / 'out'
    assert main(['batch', str(seqs[1]), str(bad), str(seqs[2]), '--serial', '--methods', METHODS, '--out', str(out),
                 '--no-progress']) == 1
    with open(out / 'results.csv', newline='', encoding='utf-8') as handle:
        rows = list(csv.DictReader(handle))
    assert [(r['name'], r['method'], r['status']) for r in rows] == [
        ('synth-01', 'z-dbscan', 'ok'), ('synth-01', 'kmeans', 'ok'), ('corrupt', '', 'failed'),
        ('synth-02', 'z-dbscan', 'ok'), ('synth-02', 'kmeans', 'ok')]
    entries = _results(out)['inputs']
    assert float(rows[1]['ari']) == entries[0]['methods']['kmeans']['ari']
    assert rows[2]['error'] == entries[1]['error'] != ''
    assert rows[0]['setting'] == 'default'
