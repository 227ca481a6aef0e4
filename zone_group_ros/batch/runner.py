"""Running the jobs of a batch: serially in this process, or as tasks on Ray; the result files either way.

Output folder ``DIR``:

- ``DIR/batch.json``: the options of the run (``--resume`` refuses a folder written with other options);
- ``DIR/results/<key>.json``: one entry per finished job, written as soon as it finishes (atomically), so that
  ``--resume`` skips the inputs that are done and Ctrl-C or a crash of the driver loses no finished work;
- ``DIR/results.json``: ``inputs`` (the entries, in the order of the inputs and settings), ``overall``
  (:func:`~zone_group_ros.batch.aggregate.aggregate`) and ``run`` (mode, wall time, whether it was interrupted
  and which jobs were still pending); ``DIR/results.csv``: the entries flat, one row per input, setting and method.

``--resume`` skips the jobs with an ``ok`` result; failed ones run again (the input may have been fixed since).

Ray: a local Ray is started in-process (``ray.init``, CPUs from the machine or ``num_cpus``, no dashboard, quiet
logs) unless an address is given (``--address`` or ``RAY_ADDRESS``: an existing cluster, whose workers need this
package installed). A Ray that is running already in this process (tests, notebooks) is used as it is and left
running. Each job is one task declaring its CPUs (and a GPU for a GPU backend on ``cuda``); a task lost with its
worker is retried up to ``max_retries`` times, while errors of the work itself are caught inside the task
(:func:`~zone_group_ros.batch.work.run_job`) and never retried. Results are gathered with ``ray.wait`` as they
finish. Ctrl-C cancels the outstanding tasks (``ray.cancel(force=True)``) and shuts the local Ray down.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from zone_group_ros.batch.aggregate import aggregate
from zone_group_ros.batch.jobs import BatchOptions, Job, options_digest
from zone_group_ros.batch.render import write_csv
from zone_group_ros.batch.settings import setting_label
from zone_group_ros.batch.work import THREAD_ENV, check_local_gpu, failed_entry, run_job
from zone_group_ros.errors import BatchError

RESULTS_JSON = 'results.json'
RESULTS_CSV = 'results.csv'
RESULTS_DIR = 'results'
BATCH_JSON = 'batch.json'

#: Environment defaults of a Ray started here. No usage statistics are sent anywhere (Ray would report to its
#: developers' server by default). The raylet waits this long (ms) for its dashboard agent, a Python process, to
#: start: Ray's 30 s default is too short on a loaded 2-core machine (seen here at load 10: 32 s, and the raylet
#: aborts "timed out during startup"). Ray starts its workers at niceness 15 (``worker_niceness``): on a machine
#: shared with other work they then get a small share of the CPUs, far less than the ``--serial`` reference at the
#: user's own niceness (seen here: 2 niced workers at load 15 ran slower than 1 serial process), so a local Ray of
#: this command runs its workers at 0, as the user asked for the work.
RAY_ENV_DEFAULTS = {'RAY_USAGE_STATS_ENABLED': '0', 'RAY_agent_register_timeout_ms': '300000',
                    'RAY_worker_niceness': '0'}

WorkFn = Callable[[Job, BatchOptions], dict[str, Any]]
#: CPUs a replay task declares by default: the launched detector, tracker (2 threads) and grouping nodes, the
#: player and the recorder are busy at once, and a 2-core machine runs one replay at a time with them.
REPLAY_CPUS = 2.0


@dataclass(frozen=True)
class RayConfig:
    """How the Ray runner connects and what each task asks for.

    Attributes
    ----------
    address
        Ray cluster address (``ray://host:10001``, ``host:6379``, ``auto``); ``None``: ``RAY_ADDRESS`` if set,
        else a local Ray started in-process.
    num_cpus
        CPUs of the local Ray (``None``: the machine's).
    max_retries
        Retries of a task whose worker died (not of a failed input).
    cpus_per_task, gpus_per_task
        Resources declared by each task (:meth:`for_options` derives them from the options).
    """

    address: str | None = None
    num_cpus: int | None = None
    max_retries: int = 3
    cpus_per_task: float = 1.0
    gpus_per_task: float = 0.0

    @classmethod
    def for_options(cls, options: BatchOptions, *, cpus_per_task: float | None = None, gpus_per_task: float = 1.0,
                    **kwargs: Any) -> RayConfig:
        """The config whose tasks declare what a job of ``options`` uses: ``cpus_per_task`` CPUs (default 1, and
        :data:`REPLAY_CPUS` for a replay, whose pipeline is several busy processes) and ``gpus_per_task`` GPUs
        for a GPU backend on a GPU device (else none)."""
        cpus = cpus_per_task if cpus_per_task is not None else (REPLAY_CPUS if options.replay else 1.0)
        return cls(cpus_per_task=cpus, gpus_per_task=gpus_per_task if options.uses_gpu else 0.0, **kwargs)

    def resources(self) -> dict[str, float]:
        """What each task asks Ray for (``ray.remote`` options)."""
        return {'num_cpus': self.cpus_per_task, 'num_gpus': self.gpus_per_task}


@dataclass
class Outcome:
    """What a runner finished: the entries by job key, and whether Ctrl-C stopped it."""

    entries: dict[str, dict[str, Any]] = field(default_factory=dict)
    interrupted: bool = False


class ResultStore:
    """The output folder: per-job result files, the options file and ``results.json``.

    Raises
    ------
    BatchError
        With ``resume``, if the folder was written by a run with other options.
    """

    def __init__(self, out: Path, options: BatchOptions, resume: bool = False) -> None:
        self.out = Path(out)
        self.dir = self.out / RESULTS_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        meta = self.out / BATCH_JSON
        digest = options_digest(options)
        if resume and meta.is_file():
            try:
                old = json.loads(meta.read_text(encoding='utf-8')).get('digest')
            except (OSError, ValueError, AttributeError):
                old = None
            if old != digest:
                raise BatchError(f'--resume: {self.out} holds a run with other options (see {meta}); '
                                 'use the same options, or another --out')
        elif not resume:
            for stale in self.dir.glob('*.json'):
                stale.unlink()
        _write_json(meta, {'digest': digest, 'options': options.describe()})

    def path(self, key: str) -> Path:
        """Result file of a job."""
        return self.dir / f'{key}.json'

    def done(self, jobs: Iterable[Job]) -> dict[str, dict[str, Any]]:
        """The ``ok`` entries already written for these jobs (same input path and setting), by key."""
        out: dict[str, dict[str, Any]] = {}
        for job in jobs:
            try:
                entry = json.loads(self.path(job.key).read_text(encoding='utf-8'))
            except (OSError, ValueError):
                continue
            if isinstance(entry, dict) and entry.get('status') == 'ok' and entry.get('path') == str(job.path) \
                    and entry.get('settings') == dict(job.setting):
                out[job.key] = entry
        return out

    def write(self, entry: Mapping[str, Any]) -> None:
        """Write one job's entry (atomically: a killed run leaves no half-written file)."""
        _write_json(self.path(str(entry['key'])), entry)

    def write_summary(self, jobs: Sequence[Job], outcome: Outcome, run: Mapping[str, Any]) -> dict[str, Any]:
        """Write ``results.json`` from the entries at hand and return it."""
        inputs = [outcome.entries[j.key] for j in jobs if j.key in outcome.entries]
        pending = [j.key for j in jobs if j.key not in outcome.entries]
        results = {'inputs': inputs, 'overall': aggregate(inputs),
                   'run': {**run, 'interrupted': outcome.interrupted, 'pending': pending,
                           'settings': list(dict.fromkeys(setting_label(j.setting) for j in jobs))}}
        _write_json(self.out / RESULTS_JSON, results)
        tmp = self.out / f'.{RESULTS_CSV}.{os.getpid()}.tmp'
        write_csv(tmp, inputs)
        os.replace(tmp, self.out / RESULTS_CSV)
        return results


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(data, indent=2) + '\n', encoding='utf-8')
    os.replace(tmp, path)


def run_serial(jobs: Sequence[Job], options: BatchOptions, on_done: Callable[[dict[str, Any]], None],
               work: WorkFn = run_job) -> bool:
    """Run the jobs one after the other in this process; returns True if Ctrl-C stopped it."""
    for job in jobs:
        try:
            on_done(work(job, options))
        except KeyboardInterrupt:  # in the work or while its entry is written (atomically: all or nothing)
            return True
    return False


def ray_init(config: RayConfig) -> bool:
    """Start or join Ray unless it runs in this process already; returns True if this call started it."""
    import ray

    if ray.is_initialized():
        return False
    address = config.address or os.environ.get('RAY_ADDRESS') or None
    # Set before Ray starts its processes (they inherit the environment); a user's own values win.
    for name, value in RAY_ENV_DEFAULTS.items():
        os.environ.setdefault(name, value)
    kwargs: dict[str, Any] = {'include_dashboard': False, 'logging_level': logging.WARNING, 'log_to_driver': False,
                              'runtime_env': {'env_vars': dict(THREAD_ENV)}}
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=config.num_cpus or os.cpu_count() or 1, **kwargs)
    except (ConnectionError, RuntimeError, ValueError, TimeoutError) as exc:
        where = f'the Ray cluster at {address}' if address else 'a local Ray'
        raise BatchError(f'cannot start or reach {where}: {exc} (--serial runs without Ray)') from exc
    return True


def run_ray(jobs: Sequence[Job], options: BatchOptions, on_done: Callable[[dict[str, Any]], None],
            config: RayConfig, work: WorkFn = run_job) -> bool:
    """Run the jobs as Ray tasks, handing each entry to ``on_done`` as it finishes; True if Ctrl-C stopped it."""
    import ray

    started = ray_init(config)
    try:
        check_feasible(ray, config)
        task = ray.remote(work).options(**config.resources(), max_retries=config.max_retries,
                                        retry_exceptions=False)
        options_ref = ray.put(options)
        by_ref = {task.remote(job, options_ref): job for job in jobs}
        pending = list(by_ref)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    on_done(_gather(ray, ref, by_ref[ref]))
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            return True
        return False
    finally:
        if started:
            ray.shutdown()


def check_feasible(ray: Any, config: RayConfig) -> None:
    """Refuse a run whose tasks no Ray node can take (Ray would queue them and wait forever for, say, a GPU).

    Raises
    ------
    BatchError
        One line: what a task asks for and what the largest node has.
    """
    need = {'CPU': config.cpus_per_task, 'GPU': config.gpus_per_task}
    try:
        nodes = [n.get('Resources', {}) for n in ray.nodes() if n.get('Alive')]
    except Exception:  # noqa: BLE001 - a Ray Client without node listing: the cluster's totals instead
        nodes = [ray.cluster_resources()]
    if any(all(node.get(k, 0.0) >= v for k, v in need.items() if v > 0) for node in nodes):
        return
    has = ', '.join(f'{max((n.get(k, 0.0) for n in nodes), default=0.0):g} {k}' for k in need)
    asks = ', '.join(f'{v:g} {k}' for k, v in need.items() if v > 0)
    hint = ('use --device cpu, or a Ray cluster with GPU nodes' if config.gpus_per_task > 0 else
            'lower --cpus-per-task, or raise --num-cpus')
    raise BatchError(f'no Ray node can run a task: each asks for {asks}, the largest node has {has}; {hint} '
                     '(Ray would wait for them forever)')


def _gather(ray: Any, ref: Any, job: Job) -> dict[str, Any]:
    """The entry a task returned, or a ``failed`` one if Ray lost it (its worker died past the retries) or the task
    could not run at all (e.g. this package does not import on a cluster's workers)."""
    try:
        entry: dict[str, Any] = ray.get(ref)
        return entry
    except ray.exceptions.RayError as exc:
        lines = [line for line in str(exc).strip().splitlines() if line.strip()]
        lost = isinstance(exc, ray.exceptions.WorkerCrashedError | ray.exceptions.NodeDiedError |
                          ray.exceptions.ObjectLostError)
        what = 'task lost' if lost else 'task failed in Ray'
        return failed_entry(job, f'{what} ({type(exc).__name__}): {lines[-1] if lines else ""}'.rstrip(': '))


def run_batch(jobs: Sequence[Job], options: BatchOptions, out: Path, *, serial: bool = False, resume: bool = False,
              ray_config: RayConfig | None = None, progress: bool = True, work: WorkFn = run_job) -> dict[str, Any]:
    """Run every job (or, with ``resume``, those without an ok result in ``out``) and write the results.

    Returns
    -------
    dict
        What was written to ``out/results.json`` (``run.interrupted`` is True after Ctrl-C).
    """
    if serial:
        check_local_gpu(options)
    store = ResultStore(out, options, resume)
    outcome = Outcome(entries=store.done(jobs) if resume else {})
    todo = [j for j in jobs if j.key not in outcome.entries]
    config = ray_config or RayConfig()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit='input', desc='batch')

    def on_done(entry: dict[str, Any]) -> None:
        store.write(entry)
        outcome.entries[str(entry['key'])] = entry
        if bar is not None:
            bar.update(1)

    start = time.perf_counter()
    try:
        if serial:
            outcome.interrupted = run_serial(todo, options, on_done, work)
        else:
            outcome.interrupted = run_ray(todo, options, on_done, config, work)
    finally:
        if bar is not None:
            bar.close()
    run = {'mode': 'serial' if serial else 'ray', 'seconds': round(time.perf_counter() - start, 3),
           'skipped': len(jobs) - len(todo), 'address': None if serial else (config.address or
                                                                           os.environ.get('RAY_ADDRESS')),
           'options': options.describe()}
    return store.write_summary(jobs, outcome, run)


def comparable(results: Mapping[str, Any]) -> dict[str, Any]:
    """``results.json`` without its timing parts (``run``, and the timing keys of each entry): what must be equal
    between a serial and a Ray run of the same inputs."""
    from zone_group_ros.batch.work import TIMING_KEYS

    return {'inputs': [{k: v for k, v in e.items() if k not in TIMING_KEYS} for e in results['inputs']],
            'overall': results['overall']}
