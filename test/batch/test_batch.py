"""``zone-group batch`` on a local Ray with 2 workers: the same results as the serial run, a corrupt input fails
alone, a task whose worker dies is retried, Ctrl-C cancels the outstanding tasks.

Ray is started once for the module (``num_cpus=2``, through the runner's own ``ray_init``); the runner uses a Ray
that is running already and leaves it running. The sequences are tiny synthetic ones (``--boxes gt``; one HOG
run on 4 small frames).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import ray

from zone_group_ros.batch.jobs import BatchOptions, Job, make_jobs
from zone_group_ros.batch.runner import RayConfig, WorkFn, comparable, ray_init, run_batch, run_ray
from zone_group_ros.batch.work import run_job
from zone_group_ros.bench.batch import make_sequences
from zone_group_ros.cli.main import main


@pytest.fixture(scope='module', autouse=True)
def local_ray() -> Iterator[None]:
    """One local Ray with 2 CPUs for the module; this module's functions are sent to the workers by value."""
    address = os.environ.pop('RAY_ADDRESS', None)  # a local Ray, whatever the environment says
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    assert ray_init(RayConfig(num_cpus=2))
    yield
    ray.shutdown()
    if address is not None:
        os.environ['RAY_ADDRESS'] = address


@pytest.fixture(scope='module')
def seqs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Three synthetic sequences (seeds 0-2, 8 frames, 320x180) with groups.csv."""
    return make_sequences(tmp_path_factory.mktemp('seqs'), 3, 8, (320, 180))


def test_ray_equals_serial(tmp_path: Path, seqs: list[Path]) -> None:
    jobs = make_jobs(seqs, [{}])
    options = BatchOptions()
    serial = run_batch(jobs, options, tmp_path / 'serial', serial=True, progress=False)
    on_ray = run_batch(jobs, options, tmp_path / 'ray', progress=False)
    assert on_ray['run']['mode'] == 'ray' and serial['run']['mode'] == 'serial'
    assert [e['status'] for e in on_ray['inputs']] == ['ok'] * 3
    assert comparable(on_ray) == comparable(serial)
    assert on_ray['inputs'][0]['worker'] != os.getpid()  # it did run in a worker


def test_ray_equals_serial_with_hog(tmp_path_factory: pytest.TempPathFactory, tmp_path: Path) -> None:
    seqs = make_sequences(tmp_path_factory.mktemp('hog'), 2, 4, (480, 270))
    jobs = make_jobs(seqs, [{}])
    options = BatchOptions(boxes='hog', methods=('z-dbscan', 'temporal'))
    serial = run_batch(jobs, options, tmp_path / 'serial', serial=True, progress=False)
    on_ray = run_batch(jobs, options, tmp_path / 'ray', progress=False)
    assert [e['status'] for e in serial['inputs']] == ['ok', 'ok'], serial['inputs'][0]['error']
    assert serial['inputs'][0]['boxes'].startswith('detector hog')
    assert comparable(on_ray) == comparable(serial)


def test_corrupt_input_on_ray(tmp_path: Path, seqs: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / 'corrupt'
    shutil.copytree(seqs[0], bad)
    (bad / 'gt' / 'gt.txt').write_bytes(b'\xff\xfe garbage\n')
    out = tmp_path / 'out'
    code = main(['batch', str(seqs[1]), str(bad), str(seqs[2]), '--methods', 'z-dbscan', '--out', str(out),
                 '--no-progress'])
    assert code == 1
    results = json.loads((out / 'results.json').read_text(encoding='utf-8'))
    assert [e['status'] for e in results['inputs']] == ['ok', 'failed', 'ok']
    assert 'not UTF-8' in results['inputs'][1]['error']
    err = capsys.readouterr().err
    assert sum(line.startswith('batch: error: corrupt: ') for line in err.splitlines()) == 1


def crash_once(marker: Path) -> WorkFn:
    """The work, except that the first attempt at ``synth-01`` kills its worker process (pid in ``marker``)."""
    def work(job: Job, options: BatchOptions) -> dict[str, Any]:
        if job.name == 'synth-01' and not marker.exists():
            marker.write_text(str(os.getpid()))
            os._exit(1)
        return run_job(job, options)

    return work


def test_lost_worker_is_retried(tmp_path: Path, seqs: list[Path]) -> None:
    marker = tmp_path / 'crashed'
    results = run_batch(make_jobs(seqs, [{}]), BatchOptions(methods=('z-dbscan',)), tmp_path / 'out',
                        ray_config=RayConfig(max_retries=2), progress=False, work=crash_once(marker))
    assert marker.is_file()
    assert [e['status'] for e in results['inputs']] == ['ok'] * 3
    assert results['inputs'][1]['worker'] != int(marker.read_text())


def test_lost_worker_without_retries_fails_that_input(tmp_path: Path, seqs: list[Path]) -> None:
    results = run_batch(make_jobs(seqs, [{}]), BatchOptions(methods=('z-dbscan',)), tmp_path / 'out',
                        ray_config=RayConfig(max_retries=0), progress=False, work=crash_once(tmp_path / 'crashed'))
    assert [e['status'] for e in results['inputs']] == ['ok', 'failed', 'ok']
    assert results['inputs'][1]['error'].startswith('task lost')


def _slow_unless_first(job: Job, options: BatchOptions) -> dict[str, Any]:
    if job.name != 'synth-00':
        time.sleep(120)
    return run_job(job, options)


def test_ctrl_c_cancels_outstanding_tasks(seqs: list[Path]) -> None:
    done: list[dict[str, Any]] = []

    def on_done(entry: dict[str, Any]) -> None:
        done.append(entry)
        raise KeyboardInterrupt  # as if Ctrl-C came while the first result was being written

    start = time.perf_counter()
    interrupted = run_ray(make_jobs(seqs, [{}]), BatchOptions(methods=('z-dbscan',)), on_done, RayConfig(),
                          work=_slow_unless_first)
    assert interrupted is True and [e['name'] for e in done] == ['synth-00']
    assert time.perf_counter() - start < 90  # the sleeping tasks were cancelled, not waited for
    # the cancelled tasks' workers are gone: a new task gets a CPU again
    assert ray.get(ray.remote(lambda: 42).remote(), timeout=60) == 42


def _with_assigned_resources(job: Job, options: BatchOptions) -> dict[str, Any]:
    entry = run_job(job, options)
    entry['assigned'] = ray.get_runtime_context().get_assigned_resources()
    return entry


@pytest.mark.parametrize('options, cpus_per_task, expected', [
    (BatchOptions(methods=('z-dbscan',)), None, {'CPU': 1.0}),
    (BatchOptions(methods=('z-dbscan',), replay=True), None, {'CPU': 2.0}),  # a replay: the pipeline's processes
    (BatchOptions(methods=('z-dbscan',)), 2.0, {'CPU': 2.0}),
])
def test_tasks_get_the_resources_they_declare(tmp_path: Path, seqs: list[Path], options: BatchOptions,
                                              cpus_per_task: float | None, expected: dict[str, float]) -> None:
    config = RayConfig.for_options(options, cpus_per_task=cpus_per_task)
    results = run_batch(make_jobs(seqs[:1], [{}]), options, tmp_path / 'out', ray_config=config, progress=False,
                        work=_with_assigned_resources)
    assert results['inputs'][0]['assigned'] == expected  # what Ray reserved for the running task


@pytest.mark.parametrize('boxes, device, gpus, expected', [
    ('fasterrcnn', 'cuda', 1.0, {'num_cpus': 1.0, 'num_gpus': 1.0}),
    ('onnx', 'cuda:1', 0.5, {'num_cpus': 1.0, 'num_gpus': 0.5}),
    ('onnx', 'tensorrt', 1.0, {'num_cpus': 1.0, 'num_gpus': 1.0}),
    ('fasterrcnn', 'cpu', 1.0, {'num_cpus': 1.0, 'num_gpus': 0.0}),
    ('hog', 'cuda', 1.0, {'num_cpus': 1.0, 'num_gpus': 0.0}),  # HOG runs on the CPU whatever --device says
])
def test_gpu_backends_declare_gpus(boxes: str, device: str, gpus: float, expected: dict[str, float]) -> None:
    options = BatchOptions(boxes=boxes, device=device)
    assert RayConfig.for_options(options, gpus_per_task=gpus).resources() == expected


def test_gpu_batch_without_a_gpu_fails_with_one_line(tmp_path: Path, seqs: list[Path],
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    if ray.cluster_resources().get('GPU'):
        pytest.skip('this machine has a GPU: the check has nothing to refuse')
    start = time.perf_counter()
    code = main(['batch', str(seqs[0]), '--boxes', 'fasterrcnn', '--device', 'cuda', '--out', str(tmp_path / 'o'),
                 '--no-progress'])
    assert code == 2
    assert time.perf_counter() - start < 60  # refused at once, not queued for a GPU that never comes
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith('zone-group batch: error: no Ray node can run a task: each asks for 1 CPU, 1 GPU, '
                             'the largest node has 2 CPU, 0 GPU; use --device cpu')
    too_big = main(['batch', str(seqs[0]), '--cpus-per-task', '3', '--out', str(tmp_path / 'o'), '--no-progress'])
    assert too_big == 2 and 'each asks for 3 CPU' in capsys.readouterr().err


def _sleep_under_time_limit(job: Job, options: BatchOptions) -> dict[str, Any]:
    from zone_group_ros.batch.work import TaskTimeout, failed_entry, time_limit

    entry = failed_entry(job, 'the time limit did not fire')
    try:
        with time_limit(options.timeout):
            time.sleep(60)
    except TaskTimeout as exc:
        entry['error'] = str(exc)
    return entry


def test_timeout_fires_in_a_ray_task(tmp_path: Path, seqs: list[Path]) -> None:
    start = time.perf_counter()
    results = run_batch(make_jobs(seqs[:1], [{}]), BatchOptions(timeout=2.0), tmp_path / 'o', progress=False,
                        work=_sleep_under_time_limit)
    assert results['inputs'][0]['error'] == 'timed out after 2 s (--timeout)'  # Ray runs tasks in the main thread
    assert time.perf_counter() - start < 40
