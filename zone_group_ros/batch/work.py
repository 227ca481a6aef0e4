"""The work of one job: read the input, detect (when asked), group with each method, score against the labels.

:func:`run_job` is what both runners call, in the driver (``--serial``) or in a Ray worker. It never raises for a
bad input: every error (a file that does not parse, missing labels, a detector that cannot be built, and any
unexpected exception) becomes a ``failed`` entry with its message, so that one bad input never stops the others.
Only ``KeyboardInterrupt`` / ``SystemExit`` pass through.

The numbers come from the library's own evaluation (:func:`~zone_group_ros.evaluation.sequence.evaluate_sequence`
and :func:`~zone_group_ros.evaluation.sequence.summary_rows`), so that a batch entry equals what
``zone-group evaluate-sequence`` prints for the same input.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import replace
from typing import Any

from zone_group_ros.batch.jobs import BatchOptions, Job
from zone_group_ros.batch.settings import grouping_params, split_setting
from zone_group_ros.errors import BatchError, ZoneGroupError

#: Keys of an entry that depend on the machine and the moment, not on the work: left out when runs are compared.
TIMING_KEYS = ('seconds', 'worker')
#: Environment of a single-threaded task (set in the Ray workers' runtime env; the serial run sets the limits
#: through threadpoolctl, as its libraries are loaded already).
THREAD_ENV = dict.fromkeys(('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'NUMEXPR_NUM_THREADS', 'VECLIB_MAXIMUM_THREADS'), '1')
#: summary_rows key -> entry figure. ``ari`` and the ``f1_*`` are what the batch interface promises: mean ARI (over
#: the matched pedestrians, the paper's measure) and the end-to-end group F1 at the half, 2/3 and exact criteria.
FIGURES = {
    'mean_ari': 'ari', 'e2e_f1_half': 'f1_half', 'e2e_f1_2_3': 'f1_2_3', 'e2e_f1_1': 'f1_1',
    'f1_2_3': 'matched_f1_2_3', 'f1_1': 'matched_f1_1', 'e2e_pedestrian_recall': 'pedestrian_recall',
    'group_count_error': 'group_count_error', 'frames': 'frames', 'pedestrians': 'pedestrians',
}


@contextlib.contextmanager
def single_threaded(enabled: bool = True) -> Iterator[None]:
    """One thread for OpenCV and for the BLAS / OpenMP pools (threadpoolctl) inside the block."""
    if not enabled:
        yield
        return
    import cv2
    from threadpoolctl import threadpool_limits

    previous = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with threadpool_limits(limits=1):
            yield
    finally:
        cv2.setNumThreads(previous)


class TaskTimeout(BatchError):
    """An input's work ran past ``--timeout``."""


@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`TaskTimeout` in the block once it has run ``seconds`` (``None``: no limit).

    A SIGALRM timer, so only in the main thread (where ``--serial`` and Ray's workers run the tasks; elsewhere
    the block runs unlimited). Python code is interrupted at once, a native call (a detector's forward pass)
    when it returns.
    """
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_alarm(signum: int, frame: Any) -> None:
        raise TaskTimeout(f'timed out after {seconds:g} s (--timeout)')

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def base_entry(job: Job) -> dict[str, Any]:
    """The keys every entry has, before the work (status ``failed`` until it succeeds)."""
    return {'name': job.name, 'key': job.key, 'path': str(job.path), 'kind': '', 'settings': dict(job.setting),
            'status': 'failed', 'error': '', 'boxes': '', 'labels': '', 'frames': 0, 'methods': {}}


def failed_entry(job: Job, error: str) -> dict[str, Any]:
    """A ``failed`` entry for a job whose task did not return one (lost worker, cancelled)."""
    entry = base_entry(job)
    entry['error'] = error
    return entry


def run_job(job: Job, options: BatchOptions) -> dict[str, Any]:
    """Run one job; always returns its entry (``status`` ``ok`` or ``failed`` with ``error``)."""
    start = time.perf_counter()
    entry = base_entry(job)
    try:
        with time_limit(options.timeout), single_threaded(options.single_thread):
            entry.update(_replay(job, options) if options.replay else _evaluate(job, options))
        entry['status'] = 'ok'
    except ZoneGroupError as exc:
        entry['error'] = str(exc)
    except Exception as exc:  # noqa: BLE001 - deliberately broad: an unexpected error fails this input only, never the run
        entry['error'] = f'{type(exc).__name__}: {exc}'.rstrip(': ')
    entry['seconds'] = round(time.perf_counter() - start, 3)
    entry['worker'] = os.getpid()
    return entry


def check_local_gpu(options: BatchOptions) -> None:
    """A ``--serial`` run on a GPU device: refuse it at once when this machine's libraries see no GPU, rather than
    failing every input with the same error after loading it.

    Raises
    ------
    BatchError
        One line: what was asked and what is missing.
    """
    if not options.uses_gpu:
        return
    if options.boxes == 'fasterrcnn':
        import torch

        if not torch.cuda.is_available():
            raise BatchError(f'--boxes fasterrcnn --device {options.device}: torch sees no CUDA GPU on this machine '
                             '(torch.cuda.is_available() is False); use --device cpu')
        return
    from zone_group_ros.detection.onnx_yolo import execution_providers

    try:
        execution_providers(options.device)
    except ZoneGroupError as exc:
        raise BatchError(f'--boxes onnx --device {options.device}: {exc}') from None


def detector_params(options: BatchOptions, setting: Mapping[str, Any]) -> dict[str, Any]:
    """The detector keywords of a job: the options', the setting's, one thread and the device where taken."""
    if options.boxes in ('gt', 'det'):
        return {}
    from zone_group_ros.detection.factory import backend_parameters

    accepted = backend_parameters(options.boxes)
    params = dict(options.detector_params)
    params.update(split_setting(setting)[1])
    if options.single_thread and 'num_threads' in accepted:
        params.setdefault('num_threads', 1)
    if 'device' in accepted:
        params.setdefault('device', options.device)
    return params


def _replay(job: Job, options: BatchOptions) -> dict[str, Any]:
    from zone_group_ros.batch.replay import replay_job

    return replay_job(job, options)


def _evaluate(job: Job, options: BatchOptions) -> dict[str, Any]:
    from zone_group_ros.batch.inputs import load_input
    from zone_group_ros.evaluation.sequence import evaluate_sequence, summary_rows
    from zone_group_ros.grouping.groups import GroupingParams

    base = GroupingParams.from_yaml(options.config) if options.config is not None else GroupingParams()
    params = grouping_params(base, job.setting)
    data = load_input(job.path, options.boxes, labels_dir=options.labels_dir, kitti_images=options.kitti_images,
                      detector_params=detector_params(options, job.setting))
    boxes = data.boxes
    if options.frames is not None:
        lo, hi = options.frames
        boxes = replace(boxes, frames={f: fr for f, fr in boxes.frames.items() if lo <= f <= hi})
    results = evaluate_sequence(boxes, data.labels or {}, list(options.methods), params,
                                apply_filter=options.apply_filter)
    methods: dict[str, dict[str, Any]] = {}
    for row in summary_rows(results):
        res = results[row['method']]
        counts = [len(set(labels.values())) for labels in res.labels.values()]
        figures: dict[str, Any] = {}
        if data.labels is not None:
            figures = {out: row.get(key) for key, out in FIGURES.items()}
        else:  # no labels (a bag without /ground_truth/groups): what was found, nothing scored
            figures = dict.fromkeys(('ari', 'f1_half', 'f1_2_3', 'f1_1'))
        figures['groups_per_frame'] = round(sum(counts) / len(counts), 4) if counts else None
        methods[row['method']] = figures
    return {'kind': data.kind, 'boxes': boxes.source, 'labels': data.labels_source or 'none (groups found only)',
            'frames': len(boxes.frames), 'methods': methods}
