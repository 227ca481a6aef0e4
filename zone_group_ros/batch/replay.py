"""``--replay``: a bag through the launched pipeline (``zone-group launch``), scored like the offline figures.

Per bag and method, one ``zone-group launch`` child process (the console script, so that this layer stays
ROS-free: the launcher, its nodes, the player and the recorder are all processes of their own) plays the bag into
detector -> grouping -> tracker with ``grouping_node.method`` set to the method, records ``/pedestrian_groups``,
``/keyframe_groups`` and ``/pedestrians``, and stops. The recording is then scored against the bag's ground truth
(``/ground_truth/pedestrians``, ``/ground_truth/groups``) with
:func:`~zone_group_ros.evaluation.online.score_run`, the scorer of ``zone-group demo``: ARI and F1 on the
keyframes (``/keyframe_groups``) and the end-to-end F1s, plus the group-id switches of ``/pedestrian_groups``.
The figures are keyed by the method the pipeline reports in its messages.

Isolation: every task takes its own ROS_DOMAIN_ID from ``domain_ids`` (``job.index`` modulo the range, the next
free one when that one is taken on this machine: a lock file per id in the temporary folder), so that replays
running side by side (Ray tasks, or two batch runs) never see each other's topics. Between machines only the
index keeps them apart: give a cluster run a range at least as large as the tasks that run at once.

The launch is started with ``PR_SET_PDEATHSIG`` (Linux): when its task's worker dies (Ctrl-C's
``ray.cancel(force=True)``, a lost node) the launch gets SIGINT and stops its nodes, leaving no orphans.
"""

from __future__ import annotations

import bisect
import contextlib
import fcntl
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from zone_group_ros.batch.inputs import KIND_BAG, detect_kind
from zone_group_ros.batch.jobs import BatchOptions, Job
from zone_group_ros.batch.settings import split_setting
from zone_group_ros.errors import BatchError, DatasetError

#: ``--boxes`` -> the detector node's ``backend`` (the two that republish the bag's own pedestrians).
NODE_BACKENDS = {'gt': 'ground_truth', 'det': 'recorded'}
#: Highest ROS_DOMAIN_ID ROS 2 supports on Linux (232: the DDS ports stay below 65535).
MAX_DOMAIN_ID = 232
#: Seconds a launch may take beyond the bag's own duration at the playback rate (start, drain, stop).
LAUNCH_OVERHEAD_S = 300.0


def parse_domain_ids(text: str) -> tuple[int, int]:
    """``A:B`` (or ``A``) -> ``(A, B)``, within ``0..232``.

    Raises
    ------
    BatchError
        If it is not two whole numbers ``0 <= A <= B <= 232``.
    """
    first, _, last = text.partition(':')
    try:
        lo, hi = int(first), int(last or first)
    except ValueError:
        raise BatchError(f'--domain-ids must look like A:B, got {text!r}') from None
    if not 0 <= lo <= hi <= MAX_DOMAIN_ID:
        raise BatchError(f'--domain-ids {text!r}: need 0 <= A <= B <= {MAX_DOMAIN_ID}')
    return lo, hi


@contextlib.contextmanager
def domain_id(index: int, ids: tuple[int, int], lock_dir: Path | None = None) -> Iterator[int]:
    """Hold a ROS_DOMAIN_ID for a task: ``ids[0] + index % count``, or the next one not held on this machine.

    Raises
    ------
    BatchError
        If every id of the range is held by other tasks here.
    """
    lo, hi = ids
    count = hi - lo + 1
    folder = lock_dir or Path(tempfile.gettempdir())
    for step in range(count):
        candidate = lo + (index + step) % count
        handle = open(folder / f'zone_group_batch_domain_{candidate}.lock', 'w')  # noqa: SIM115 - held while yielded
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield candidate
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    raise BatchError(f'every ROS_DOMAIN_ID {lo}-{hi} is held by another replay on this machine '
                     '(widen --domain-ids)')


def node_overrides(options: BatchOptions, setting: Mapping[str, Any], method: str) -> dict[str, dict[str, Any]]:
    """Per-node parameters of one replay: the detector backend of ``--boxes``, the method, the ``--set`` values."""
    grouping, _ = split_setting(setting)
    detector = {name.partition('.')[2]: value for name, value in setting.items()
                if name.startswith('detector_node.')}  # the node's own names (hog_scale), not the backend's
    backend = NODE_BACKENDS.get(options.boxes, options.boxes)
    return {'detector_node': {'backend': backend, **detector}, 'grouping_node': {**grouping, 'method': method}}


def _launch_env(domain: int) -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
                PATH=f'{bin_dir}{os.pathsep}{os.environ.get("PATH", "")}')


def _die_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the launch child get SIGINT when the task's process dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``) and heed it: SIGINT back to its default, since a batch started as a background
    job (``&`` in a script, ``nohup``) passes SIGINT on ignored, and the launch would then outlive its task.
    None where there is no prctl. The functions are looked up here, in the parent: the child of a threaded
    process (a Ray worker) must not import or take locks before it executes (and Python's ``signal.signal``
    works in the main thread only)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        prctl, c_signal = libc.prctl, libc.signal
    except (OSError, AttributeError):
        return None
    c_signal.argtypes, c_signal.restype = [ctypes.c_int, ctypes.c_void_p], ctypes.c_void_p
    sigint = int(signal.SIGINT)
    default = ctypes.c_void_p(int(signal.SIG_DFL))

    def preexec() -> None:
        c_signal(sigint, default)
        prctl(1, sigint)  # 1 = PR_SET_PDEATHSIG

    return preexec


def launch_command(bag: Path, params: Path, folder: Path, rate: float) -> list[str]:
    """The ``zone-group launch`` command line of one replay (the console script beside this interpreter)."""
    exe = Path(sys.executable).parent / 'zone-group'
    script = str(exe) if exe.exists() else (shutil.which('zone-group') or 'zone-group')
    return [script, 'launch', '--config', str(params), '--bag', str(bag), '--record', str(folder / 'record'),
            '--rate', str(rate), '--stats', str(folder / 'stats.json'), '--log-dir', str(folder / 'logs'),
            '--no-progress', '--drain-timeout', '60']


def run_launch(bag: Path, params: Path, folder: Path, rate: float, domain: int, timeout: float) -> None:
    """Run one replay to its end.

    Raises
    ------
    BatchError
        If the launch exits non-zero or runs past ``timeout`` seconds (its last error line, and where the logs are).
    """
    shutil.rmtree(folder / 'record', ignore_errors=True)
    command = launch_command(bag, params, folder, rate)
    proc = subprocess.Popen(command, env=_launch_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, preexec_fn=_die_with_parent())
    try:
        _, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_launch(proc)
        raise BatchError(f'zone-group launch ran past {timeout:.0f} s (ROS_DOMAIN_ID {domain}); node logs in '
                         f'{folder / "logs"}') from None
    except BaseException:  # Ctrl-C, SIGTERM, --timeout: the launch stops its nodes before this task gives up
        stop_launch(proc)
        raise
    (folder / 'launch.log').write_text(stderr, encoding='utf-8')
    if proc.returncode != 0:
        errors = [line for line in stderr.splitlines() if 'error' in line.lower()]
        last = (errors or stderr.strip().splitlines() or [''])[-1].strip()
        raise BatchError(f'zone-group launch exited with {proc.returncode} (ROS_DOMAIN_ID {domain}): {last} '
                         f'(logs in {folder})')


def stop_launch(proc: subprocess.Popen[str], grace: float = 40.0) -> None:
    """SIGINT the launch (it stops its nodes, which run in sessions of their own), SIGKILL it after ``grace`` s."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def read_replay(record: Path, numbers: Mapping[int, int], topic: str) -> tuple[list[Any], dict[int, Any], list[str]]:
    """The recorded ``topic`` frames and ``/pedestrians`` keyframes, numbered by the bag's frame numbers (a message
    is matched to the bag frame of its header stamp; one with a stamp the bag lacks is left out)."""
    from zone_group_ros.evaluation.recording import read_frames

    stamps = sorted(numbers)
    return read_frames(record, topic, numbers.get, lambda stamp: _nearest_frame(numbers, stamps, stamp))


def _nearest_frame(numbers: Mapping[int, int], stamps: list[int], stamp: int, tolerance: int = 1_000_000) -> int | None:
    """The bag frame whose stamp (ns; ``stamps`` sorted) is within ``tolerance`` ns of ``stamp``, else None."""
    i = bisect.bisect_left(stamps, stamp)
    near = [s for s in stamps[max(0, i - 1):i + 1] if abs(s - stamp) <= tolerance]
    return numbers[min(near, key=lambda s: abs(s - stamp))] if near else None


def score_replay(record: Path, numbers: Mapping[int, int], truth: Mapping[int, Any],
                 labels: Mapping[int, Mapping[int, int]] | None) -> tuple[dict[str, Any], str]:
    """The figures of one recorded replay (the offline entry's keys, plus ``id_switches``, ``published_frames``
    and ``keyframes``) and the method the pipeline reported ('' when it published nothing)."""
    from zone_group_ros.evaluation.metrics import END_TO_END_THRESHOLDS
    from zone_group_ros.evaluation.online import score_run

    outputs, detections, methods = read_replay(record, numbers, '/pedestrian_groups')
    keyframe_outputs, _, _ = read_replay(record, numbers, '/keyframe_groups')
    counts = [len(o.groups) for o in outputs]
    figures: dict[str, Any] = dict.fromkeys(('ari', 'f1_half', 'f1_2_3', 'f1_1'))
    if labels is not None:
        ev = score_run(keyframe_outputs, detections, truth, labels)
        run = score_run(outputs, detections, truth, labels)
        e2e = ev.end_to_end
        f1s = [_num(e2e.scores[t].f1) for t in END_TO_END_THRESHOLDS]
        k = ev.keyframe_evaluation
        figures = {'ari': _num(k.mean_ari), 'f1_half': f1s[0], 'f1_2_3': f1s[1], 'f1_1': f1s[2],
                   'matched_f1_2_3': _num(k.f1_two_thirds.f1), 'matched_f1_1': _num(k.f1_one.f1),
                   'pedestrian_recall': _num(e2e.pedestrian_recall),
                   'group_count_error': _num(k.mean_group_count_error), 'frames': k.frames,
                   'pedestrians': k.pedestrians, 'id_switches': run.id_switches}
    figures['groups_per_frame'] = round(sum(counts) / len(counts), 4) if counts else None
    figures['published_frames'] = len(outputs)
    figures['keyframes'] = len(detections)
    return figures, (methods[0] if methods else '')


def _num(value: float) -> float | None:
    return None if value != value else round(float(value), 4)  # NaN (undefined) -> None


def replay_job(job: Job, options: BatchOptions) -> dict[str, Any]:
    """Replay one bag once per method and score each recording; the entry's work keys (as ``work._evaluate``).

    Raises
    ------
    DatasetError, BagError
        If the input is no bag or cannot be read.
    BatchError
        If a launch fails or times out, or no ROS_DOMAIN_ID is free.
    """
    from zone_group_ros.batch.bag_input import read_bag
    from zone_group_ros.settings.files import config_or_default, write_params

    kind = detect_kind(job.path)
    if kind != KIND_BAG:
        raise DatasetError(f'{job.path}: --replay plays bags, this is a {kind} input (zone-group convert makes a bag)')
    data = read_bag(job.path, 'gt', {})
    base = config_or_default(options.config)
    root = (options.replay_dir or Path(tempfile.gettempdir()) / 'zone_group_batch_replay') / job.key
    duration = len(data.numbers) / max(data.boxes.frame_rate, 1e-3) / options.replay_rate
    methods: dict[str, dict[str, Any]] = {}
    with domain_id(job.index, options.domain_ids) as domain:
        for method in options.methods:
            folder = root / method
            folder.mkdir(parents=True, exist_ok=True)
            params = write_params(base, folder / 'params.yaml', node_overrides(options, job.setting, method))
            run_launch(job.path, params, folder, options.replay_rate, domain, duration + LAUNCH_OVERHEAD_S)
            figures, ran = score_replay(folder / 'record', data.numbers, data.boxes.frames, data.labels)
            methods[ran or method] = figures
    source = f'{options.boxes} through the launched pipeline (detector_node backend ' \
             f'{NODE_BACKENDS.get(options.boxes, options.boxes)})'
    return {'kind': kind, 'boxes': source, 'labels': data.labels_source or 'none (groups found only)',
            'frames': len(data.numbers), 'methods': methods,
            'replay': {'domain_id': domain, 'dir': str(root), 'rate': options.replay_rate}}
