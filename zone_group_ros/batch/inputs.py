"""The inputs of a batch run: what kind each one is, glob expansion, and loading boxes and group labels.

An input is one of

- ``mot``: a sequence folder with ``seqinfo.ini`` (MOT17/16/15, and what ``zone-group synth`` and
  ``zone-group ethucy`` write), group labels in ``SEQ/groups.csv`` (or ``LABELS_DIR/<name>.csv``);
- ``kitti``: a KITTI tracking label file ``label_02/<seq>.txt``, group labels in ``LABELS_DIR/<seq>.csv`` or
  beside the file as ``<seq>.groups.csv`` / ``<seq>-groups.csv``; images (for detector boxes) in
  ``IMAGES/<seq>/`` or, in the KITTI layout, ``label_02/../image_02/<seq>/``;
- ``bag``: a rosbag2 bag written by ``zone-group convert`` (a folder with ``metadata.yaml`` or ``.mcap``
  files, or one ``.mcap`` / ``.db3`` file); read by :mod:`zone_group_ros.batch.bag_input`.

This is the only module of the batch package that imports a dataset reader (the group labels of
:mod:`zone_group_ros.datasets.groups_csv`); the sequences themselves are read by ``evaluation.sequence.load_boxes``.
"""

from __future__ import annotations

import glob
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.errors import BatchError, DatasetError
from zone_group_ros.evaluation.sequence import SequenceBoxes, load_boxes

KIND_MOT = 'mot'
KIND_KITTI = 'kitti'
KIND_BAG = 'bag'
KINDS = (KIND_MOT, KIND_KITTI, KIND_BAG)
#: Characters that make an INPUT argument a glob pattern (expanded by the command itself, for quoted patterns).
GLOB_CHARS = frozenset('*?[')


@dataclass(frozen=True)
class InputData:
    """One input's boxes and its group labels (``None`` when the input carries none, as a bag may)."""

    kind: str
    boxes: SequenceBoxes
    labels: dict[int, dict[int, int]] | None
    labels_source: str


def expand_inputs(patterns: Iterable[str]) -> list[Path]:
    """The input paths: each argument as given, or the sorted matches of a glob pattern (``'runs/*'``).

    A plain path that does not exist is kept (its job fails with a clear error, the others run); duplicates
    are dropped, first occurrence kept.

    Raises
    ------
    BatchError
        If a glob pattern matches nothing, or no input is given.
    """
    out: list[Path] = []
    seen: set[Path] = set()
    for pattern in patterns:
        if GLOB_CHARS & set(pattern):
            matches = sorted(glob.glob(pattern))
            if not matches:
                raise BatchError(f'no input matches {pattern!r}')
            paths = [Path(m) for m in matches]
        else:
            paths = [Path(pattern)]
        for path in paths:
            resolved = path.resolve()
            if resolved not in seen:
                seen.add(resolved)
                out.append(path)
    if not out:
        raise BatchError('no input given')
    return out


def input_name(path: Path) -> str:
    """The name of an input in the results: its folder or file name (``MOT17-02``, ``0013.txt``, ``run.mcap``)."""
    return Path(path).resolve().name or str(path)


def detect_kind(path: Path) -> str:
    """The kind of an input (:data:`KINDS`) from what is on disk.

    Raises
    ------
    DatasetError
        If the path does not exist or is none of the known kinds (the message says what was looked for).
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(f'{path}: no such file or folder')
    if path.is_dir():
        if (path / 'seqinfo.ini').is_file():
            return KIND_MOT
        if (path / 'metadata.yaml').is_file() or any(path.glob('*.mcap')):
            return KIND_BAG
        raise DatasetError(f'{path}: unknown input: a folder with neither seqinfo.ini (a MOT/ETH-UCY/synthetic '
                           'sequence) nor metadata.yaml or .mcap files (a bag)')
    if path.suffix in ('.mcap', '.db3'):
        return KIND_BAG
    if path.suffix == '.txt':
        return KIND_KITTI
    raise DatasetError(f'{path}: unknown input: expected a sequence folder, a KITTI label .txt file or a bag '
                       '(.mcap / .db3 file or rosbag2 folder)')


def load_input(path: Path, boxes: str, *, labels_dir: Path | None = None, kitti_images: Path | None = None,
               detector_params: Mapping[str, Any] | None = None) -> InputData:
    """Detect the kind of an input and read its boxes (``gt``, ``det`` or a detector's) and group labels.

    Raises
    ------
    DatasetError, BagError, ConfigError, DetectorError
        If the input is unknown or does not parse, its group labels are missing (sequences and KITTI files;
        a bag without labels is scored as groups found only) or the detector cannot run.
    """
    kind = detect_kind(path)
    params = dict(detector_params or {})
    if kind == KIND_BAG:
        from zone_group_ros.batch.bag_input import load_bag

        seq_boxes, labels, source = load_bag(path, boxes, params)
        return InputData(kind, seq_boxes, labels, source)
    if kind == KIND_MOT:
        labels_path = _mot_labels(path, labels_dir)
        seq_boxes = load_boxes('mot17', path, boxes, detector_params=params, progress=False)
    else:
        labels_path = _kitti_labels(path, labels_dir)
        images = _kitti_images(path, kitti_images)
        if boxes not in ('gt', 'det') and images is None:
            raise DatasetError(f'{path}: --boxes {boxes} needs the KITTI images: no image_02/{path.stem}/ beside '
                               'label_02/ (pass --kitti-images DIR)')
        seq_boxes = load_boxes('kitti', path, boxes, images=images, detector_params=params, progress=False)
    return InputData(kind, seq_boxes, read_group_labels(labels_path), str(labels_path))


def _mot_labels(seq: Path, labels_dir: Path | None) -> Path:
    candidates = [seq / 'groups.csv']
    if labels_dir is not None:
        candidates.insert(0, labels_dir / f'{input_name(seq)}.csv')
    return _first_file(seq, candidates)


def _kitti_labels(label_file: Path, labels_dir: Path | None) -> Path:
    stem = label_file.stem
    candidates = [label_file.with_name(f'{stem}.groups.csv'), label_file.with_name(f'{stem}-groups.csv')]
    if labels_dir is not None:
        candidates.insert(0, labels_dir / f'{stem}.csv')
    return _first_file(label_file, candidates)


def _first_file(path: Path, candidates: list[Path]) -> Path:
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise DatasetError(f'{path}: group labels not found (looked for {", ".join(str(c) for c in candidates)}; '
                       'zone-group label-groups proposes them)')


def _kitti_images(label_file: Path, root: Path | None) -> Path | None:
    candidates = [root / label_file.stem] if root is not None else []
    candidates.append(label_file.resolve().parent.parent / 'image_02' / label_file.stem)
    return next((c for c in candidates if c.is_dir()), None)
