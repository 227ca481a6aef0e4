"""Group labels to score against where no human ones exist: proposed from a box file's ground-truth trajectories
(``zone-group label-groups``, the report's MOT17 and KITTI rows).

The proposer itself is :mod:`zone_group_ros.datasets.label_groups`; this module reads the box file, keeps the
pedestrians (MOT class 1 with the consider flag set, KITTI ``Pedestrian``; no far-away filter, so the labels
cover every pedestrian) and runs it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from zone_group_ros.datasets import kitti, label_groups, mot
from zone_group_ros.errors import ConfigError
from zone_group_ros.grouping import filtering

#: Frame rate used when none is given and no seqinfo.ini is found (MOT17 sequences are mostly 30 fps).
MOT_DEFAULT_FRAME_RATE = 30.0


@dataclass(frozen=True)
class ProposedLabels:
    """``{frame: {pedestrian id: group id}}`` and the frame rate (Hz) and parameters they were proposed with."""

    labels: dict[int, dict[int, int]]
    frame_rate: float
    params: label_groups.ProposerParams


def propose_file_labels(fmt: str, boxes: Path, image_size: tuple[int, int] | None = None, frame_rate: float = 0.0,
                        classes: Sequence[str] = (),
                        params: label_groups.ProposerParams = label_groups.DEFAULT_PARAMS) -> ProposedLabels:
    """Propose group labels for the pedestrians of a MOT ``gt.txt`` (``fmt='mot'``) or KITTI label file.

    Parameters
    ----------
    image_size
        (width, height) in pixels, only recorded; MOT reads ``seqinfo.ini`` beside ``gt/`` when it is None.
    frame_rate
        Frames per second; 0: MOT's seqinfo.ini, else :data:`MOT_DEFAULT_FRAME_RATE`; KITTI 10.
    classes
        Class names to label; empty: the filter's pedestrian classes.

    Raises
    ------
    ConfigError
        A negative frame rate or invalid proposer parameters.
    DatasetError
        An unreadable box file.
    """
    width, height = image_size or (0, 0)
    frame_rate = float(frame_rate)
    if frame_rate < 0:
        raise ConfigError(f'--frame-rate must be positive, got {frame_rate}')
    if fmt == 'mot':
        seqinfo = boxes.parent.parent / 'seqinfo.ini'
        if seqinfo.is_file():
            info = mot.read_seqinfo(seqinfo)
            width, height = (width, height) if image_size else (info.width, info.height)
            frame_rate = frame_rate or info.frame_rate
        frame_rate = frame_rate or MOT_DEFAULT_FRAME_RATE
        frames = mot.read_mot_boxes(boxes, width, height)
    else:
        frame_rate = frame_rate or kitti.KITTI_FRAME_RATE
        frames = kitti.read_kitti_boxes(boxes, width, height)
    rules = filtering.FilterRules(pedestrian_classes=tuple(classes) or filtering.DEFAULT_PEDESTRIAN_CLASSES,
                                  require_consider=True, min_visibility=0.0, horizon_ratio=0.0)
    kept = {n: filtering.filter_frame(f, rules) for n, f in frames.items()}
    kept = {n: f for n, f in kept.items() if f.pedestrians}
    params.validate()
    return ProposedLabels(label_groups.propose_group_labels(kept, frame_rate, params), frame_rate, params)
