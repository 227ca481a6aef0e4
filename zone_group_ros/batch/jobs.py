"""Jobs of a batch run (one input x one setting of the sweep) and the options every job shares."""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from zone_group_ros.batch.inputs import input_name
from zone_group_ros.batch.settings import setting_label
from zone_group_ros.grouping.groups import BOX_METHODS

#: Detector backends that run on a GPU when asked (``--device cuda``); a task of theirs then asks Ray for a GPU.
GPU_BACKENDS = ('fasterrcnn', 'onnx')


@dataclass(frozen=True)
class BatchOptions:
    """What every job of a run does (the same in the serial and the Ray runner).

    Attributes
    ----------
    boxes
        ``gt``, ``det`` or a detector backend (``hog``, ``ssdlite``, ``fasterrcnn``, ``onnx``).
    methods
        Grouping methods scored (``zone_group_ros.grouping.groups.BOX_METHODS``).
    config
        Grouping parameter YAML (a ``/grouping_node`` section); ``None``: the defaults.
    detector_params
        Keywords of the detector backend (``--set detector_node.*`` values of a setting override them).
    device
        ``cpu`` or ``cuda[:N]`` for the GPU backends.
    labels_dir, kitti_images
        Where group labels (``<name>.csv``) and KITTI image folders (``<seq>/``) are looked for first.
    frames
        Only frames ``first..last`` (inclusive) of every input; ``None``: all.
    apply_filter
        Filter the boxes (classes, consider flag, far-away) before grouping, as ``evaluate-sequence``.
    single_thread
        One thread each for OpenCV, BLAS and OpenMP in the task (the default, in both runners).
    replay
        Bags through the launched pipeline (``zone-group launch``, one per bag and method) instead of the offline
        core: :mod:`~zone_group_ros.batch.replay`.
    replay_rate, domain_ids, replay_dir
        Replay: the playback rate, the ROS_DOMAIN_IDs the tasks take theirs from (``first, last``, inclusive),
        and where each replay's parameters, recording and node logs are kept (``DIR/replay``).
    timeout
        Seconds an input's work may take before it is ``failed`` (``None``: no limit).
    """

    boxes: str = 'gt'
    methods: tuple[str, ...] = BOX_METHODS
    config: Path | None = None
    detector_params: Mapping[str, Any] = field(default_factory=dict)
    device: str = 'cpu'
    labels_dir: Path | None = None
    kitti_images: Path | None = None
    frames: tuple[int, int] | None = None
    apply_filter: bool = True
    single_thread: bool = True
    replay: bool = False
    replay_rate: float = 1.0
    domain_ids: tuple[int, int] = (215, 232)
    replay_dir: Path | None = None
    timeout: float | None = None

    @property
    def uses_gpu(self) -> bool:
        """True when the detector backend runs on a GPU (a GPU backend and a ``cuda`` / ``tensorrt`` device)."""
        return self.boxes in GPU_BACKENDS and self.device.startswith(('cuda', 'tensorrt'))

    def describe(self) -> dict[str, Any]:
        """The options as JSON-able values (written to ``results.json`` and compared by ``--resume``)."""
        out = asdict(self)
        for key in ('config', 'labels_dir', 'kitti_images', 'replay_dir'):
            out[key] = str(out[key]) if out[key] is not None else None
        out['methods'] = list(self.methods)
        out['frames'] = list(self.frames) if self.frames is not None else None
        out['domain_ids'] = list(self.domain_ids)
        out['detector_params'] = dict(self.detector_params)
        return out


@dataclass(frozen=True)
class Job:
    """One task: an input under one setting of the sweep.

    Attributes
    ----------
    path
        The input (sequence folder, KITTI label file or bag).
    name
        The input's folder or file name (``results.json`` ``name``).
    key
        Unique within the run: the stem of the job's result file ``DIR/results/<key>.json``.
    setting
        ``{'node.param': value}`` of the sweep (empty without ``--set``).
    index
        Position in the run (0, 1, ...): a replay takes its ROS_DOMAIN_ID from it.
    """

    path: Path
    name: str
    key: str
    setting: Mapping[str, Any] = field(default_factory=dict)
    index: int = 0


def make_jobs(paths: Sequence[Path], settings: Sequence[Mapping[str, Any]]) -> list[Job]:
    """The grid of (input x setting) jobs, inputs outermost, with unique result-file keys.

    Two inputs with the same name (``a/seq`` and ``b/seq``) get keys told apart by a hash of their path.
    """
    names = [input_name(p) for p in paths]
    jobs: list[Job] = []
    for path, name in zip(paths, names, strict=True):
        base = _safe(name)
        if names.count(name) > 1:
            base += '-' + hashlib.sha1(str(Path(path).resolve()).encode()).hexdigest()[:8]
        for setting in settings or [{}]:
            key = base if not setting else f'{base}__{_safe(setting_label(setting))}'
            jobs.append(Job(Path(path), name, key, dict(setting), len(jobs)))
    return jobs


def _safe(text: str) -> str:
    """A file-name-safe form of text (letters, digits, ``.-_=,`` kept; others ``_``); long ones end in a hash."""
    safe = re.sub(r'[^A-Za-z0-9._=,-]', '_', text)
    if len(safe) > 120:
        safe = safe[:100] + '-' + hashlib.sha1(text.encode()).hexdigest()[:12]
    return safe


#: Options that do not change an input's figures: ``--resume`` may give other values (a longer ``--timeout`` for
#: the inputs that timed out, other ROS domains).
NOT_DIGESTED = ('timeout', 'domain_ids')


def options_digest(options: BatchOptions) -> str:
    """A short digest of the options that make the results (``--resume`` refuses a folder written with others)."""
    described = {k: v for k, v in options.describe().items() if k not in NOT_DIGESTED}
    return hashlib.sha1(json.dumps(described, sort_keys=True).encode()).hexdigest()[:16]
