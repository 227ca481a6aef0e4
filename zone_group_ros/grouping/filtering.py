"""Input validation and the paper's object filtering (Section III.B): pedestrians only, then the far-away filter.

The far-away filter works on the *foot line* (box bottom, y2), which the paper uses as a proxy for the distance to
the camera. The paper says the threshold "was set to half the length of the picture, and any detected pedestrians
whose lower edges exceeded it were removed". Read literally in image coordinates (y down) that would remove the
*near* pedestrians, which contradicts the purpose stated in the same paragraph (removing far-away pedestrians the
detector misses). We therefore implement: a pedestrian is dropped when its foot line lies **above** the horizon
line, i.e. ``y2 < horizon_ratio * image_height``; ``horizon_ratio`` defaults to the paper's 0.5 and 0 disables
the filter.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from zone_group_ros.errors import InvalidBoxError, MissingImageSizeError
from zone_group_ros.types import MAX_COORDINATE, Frame, Pedestrian

#: Class names accepted as pedestrians by default: COCO ``person`` (detectors), KITTI ``Pedestrian``, MOT
#: ground-truth class ``1`` and ``-1`` (class absent, as in MOT det.txt, whose rows are all pedestrians).
#: Names are compared exactly: KITTI's ``Person`` (a sitting person) must not pass as COCO's ``person``.
DEFAULT_PEDESTRIAN_CLASSES: tuple[str, ...] = ('person', 'Pedestrian', '1', '-1')


def box_problem(pedestrian: Pedestrian) -> str | None:
    """Say what is wrong with a pedestrian's box, or None when it is valid.

    The check is :meth:`~zone_group_ros.types.Box.problem`: finite, positive size, fields, edges and foot point
    within +-:data:`~zone_group_ros.types.MAX_COORDINATE` px.

    Parameters
    ----------
    pedestrian
        The pedestrian to check.
    """
    return pedestrian.box.problem()


def validate_frame(frame: Frame) -> None:
    """Raise on the first pedestrian whose box is not finite or has a non-positive size.

    Parameters
    ----------
    frame
        The frame to check.

    Raises
    ------
    InvalidBoxError
        Naming the frame, the row (position in the frame) and the pedestrian id, e.g.
        ``frame 3, row 2 (id 17): width 0.0 is not positive``.
    """
    if _all_valid(frame.pedestrians):
        return
    for row, pedestrian in enumerate(frame.pedestrians):
        problem = box_problem(pedestrian)
        if problem is not None:
            raise InvalidBoxError(f'frame {frame.index}, row {row} (id {pedestrian.id}): {problem}')


def _all_valid(pedestrians: Sequence[Pedestrian]) -> bool:
    """Whether every box passes :meth:`~zone_group_ros.types.Box.problem`, tested on arrays (one Python call
    per box cost about 1.5 ms a 1000-person frame). The same float64 sums as the method's, so True exactly when
    it finds nothing; False also when the fields do not convert (the caller then asks each box, for the
    message)."""
    try:
        boxes = np.array([(p.box.x, p.box.y, p.box.w, p.box.h) for p in pedestrians], dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        return False
    if boxes.size == 0:
        return True
    x, y, w, h = boxes.T
    if not (np.isfinite(boxes).all() and (w > 0).all() and (h > 0).all()):
        return False
    with np.errstate(over='ignore'):   # a sum past float64's range is inf, which the limit catches
        limits = np.stack([x, y, w, h, x + w, y + h, x + w / 2.0])
    return bool((np.abs(limits) <= MAX_COORDINATE).all())


def split_valid(frame: Frame) -> tuple[Frame, list[str]]:
    """Separate the valid pedestrians from the malformed ones (for streams, where a bad row must not stop work).

    Parameters
    ----------
    frame
        The frame to check.

    Returns
    -------
    tuple of Frame and list of str
        A copy of the frame with the valid pedestrians only, and one message per dropped row in the format of
        :func:`validate_frame`.
    """
    kept: list[Pedestrian] = []
    problems: list[str] = []
    for row, pedestrian in enumerate(frame.pedestrians):
        problem = box_problem(pedestrian)
        if problem is None:
            kept.append(pedestrian)
        else:
            problems.append(f'frame {frame.index}, row {row} (id {pedestrian.id}): {problem}')
    return Frame(frame.index, kept, frame.image_width, frame.image_height), problems


@dataclass(frozen=True, slots=True)
class FilterRules:
    """The object-filtering rules (Section III.B).

    Attributes
    ----------
    pedestrian_classes
        Class names kept, compared exactly (case matters). Empty: keep every class.
    require_consider
        Drop pedestrians whose score is exactly 0: MOT ground truth stores its *consider* flag (0/1) in the
        confidence column, and 0 marks boxes the benchmark ignores.
    min_visibility
        Drop pedestrians whose known visibility (>= 0) is below this; unknown visibility (-1) is kept.
    horizon_ratio
        Drop pedestrians whose foot line is above ``horizon_ratio * image_height``; 0 disables the filter.
    """

    pedestrian_classes: tuple[str, ...] = DEFAULT_PEDESTRIAN_CLASSES
    require_consider: bool = True
    min_visibility: float = 0.0
    horizon_ratio: float = 0.5


def keep_mask(pedestrians: Sequence[Pedestrian], rules: FilterRules, image_height: int) -> list[bool]:
    """Which pedestrians survive the filtering rules.

    Parameters
    ----------
    pedestrians
        The (valid) pedestrians of one frame.
    rules
        The filtering rules.
    image_height
        Image height in pixels, needed when ``rules.horizon_ratio > 0``.

    Returns
    -------
    list of bool
        True for each pedestrian kept, in input order.

    Raises
    ------
    MissingImageSizeError
        When the far-away filter is enabled, there are pedestrians, and ``image_height`` is not positive.
    """
    classes: Collection[str] = set(rules.pedestrian_classes)
    if pedestrians and rules.horizon_ratio > 0 and image_height <= 0:
        raise MissingImageSizeError(
            f'the far-away filter (horizon_ratio {rules.horizon_ratio}) needs the image height, which is unknown; '
            'give the image size or set horizon_ratio to 0')
    horizon = rules.horizon_ratio * image_height
    mask: list[bool] = []
    for p in pedestrians:
        keep = (not classes or p.class_name in classes)
        keep = keep and not (rules.require_consider and p.score == 0)
        keep = keep and not (p.visibility >= 0 and p.visibility < rules.min_visibility)
        keep = keep and not (rules.horizon_ratio > 0 and p.box.y2 < horizon)
        mask.append(keep)
    return mask


def filter_frame(frame: Frame, rules: FilterRules, image_height: int | None = None) -> Frame:
    """Apply the filtering rules to a frame.

    Parameters
    ----------
    frame
        The frame (validated or not; invalid boxes are not checked here).
    rules
        The filtering rules.
    image_height
        Image height to use; defaults to ``frame.image_height``.

    Returns
    -------
    Frame
        A copy of the frame holding the kept pedestrians, in input order.
    """
    height = frame.image_height if image_height is None else image_height
    mask = keep_mask(frame.pedestrians, rules, height)
    kept = [p for p, keep in zip(frame.pedestrians, mask) if keep]
    return Frame(frame.index, kept, frame.image_width, frame.image_height)
