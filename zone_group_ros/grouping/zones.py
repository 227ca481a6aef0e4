"""Zone detection (Section IV.A, Algorithm 4 lines 2-5): horizontal zones from gaps between sorted foot lines.

Rule, as implemented:

1. Sort the pedestrians by foot line (box bottom, y2).
2. For each pair of neighbours in that order, a *divider* is placed where the gap between their foot lines exceeds
   ``gap_ratio`` (paper: one half) times the mean width of the two boxes. The paper does not say where inside the
   gap the divider lies; we put it at the midpoint, so no foot line ever lies on a detected divider.
3. When fewer than ``min_dividers`` (paper: 2) dividers are found, the paper falls back to "three fixed values"
   without giving them. We replace the detected dividers by ``fixed_dividers``, given as fractions of the image
   height (default 0.6, 0.7 and 0.85 of the height: zones that grow towards the camera, below the default
   horizon at 0.5). When the image height is unknown, the lowest foot line of the frame stands in for it.
4. Zone labels count upwards from the bottom of the image: zone 0 is the nearest zone (lowest in the image), as
   in ``zone_group_msgs/Group.zone``. A foot line exactly on a fixed divider belongs to the zone below it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The paper's gap threshold: half the mean width of the two neighbouring boxes.
DEFAULT_GAP_RATIO = 0.5
#: The paper's fallback trigger: fewer than two detected dividers.
DEFAULT_MIN_DIVIDERS = 2
#: Our fallback dividers (the paper uses three fixed values but does not give them), as fractions of image height.
DEFAULT_FIXED_DIVIDERS: tuple[float, ...] = (0.6, 0.7, 0.85)


def detect_dividers(foot_lines: ArrayLike, widths: ArrayLike, gap_ratio: float = DEFAULT_GAP_RATIO) -> NDArray[np.float64]:
    """Dividers between neighbouring foot lines whose gap exceeds ``gap_ratio`` x their mean box width.

    Parameters
    ----------
    foot_lines
        Foot line (y2) of each pedestrian, any order.
    widths
        Box width of each pedestrian, same order.
    gap_ratio
        Fraction of the mean width of the two neighbours that the gap must exceed (strictly).

    Returns
    -------
    numpy.ndarray
        Divider y positions (midpoints of the large gaps), ascending.
    """
    y = np.asarray(foot_lines, dtype=np.float64).reshape(-1)
    w = np.asarray(widths, dtype=np.float64).reshape(-1)
    if y.shape != w.shape:
        raise ValueError(f'foot_lines and widths differ in length: {y.size} and {w.size}')
    if y.size < 2:
        return np.zeros(0, dtype=np.float64)
    order = np.argsort(y, kind='stable')
    ys, ws = y[order], w[order]
    gaps = np.diff(ys)
    thresholds = gap_ratio * (ws[:-1] + ws[1:]) / 2.0
    big = gaps > thresholds
    return (ys[:-1][big] + ys[1:][big]) / 2.0


def zone_dividers(foot_lines: ArrayLike, widths: ArrayLike, image_height: float = 0.0, *,
                  gap_ratio: float = DEFAULT_GAP_RATIO, min_dividers: int = DEFAULT_MIN_DIVIDERS,
                  fixed_dividers: Sequence[float] = DEFAULT_FIXED_DIVIDERS) -> NDArray[np.float64]:
    """The zone dividers of one frame: detected ones, or the fixed fallback when too few are found.

    Parameters
    ----------
    foot_lines, widths
        Foot line and box width of each pedestrian.
    image_height
        Image height in pixels for the fixed fallback; 0 or less: the lowest foot line is used instead.
    gap_ratio
        See :func:`detect_dividers`.
    min_dividers
        Use the fixed dividers when fewer than this many are detected (0: never).
    fixed_dividers
        Fallback divider positions as fractions of the image height.

    Returns
    -------
    numpy.ndarray
        Divider y positions, ascending.
    """
    y = np.asarray(foot_lines, dtype=np.float64).reshape(-1)
    detected = detect_dividers(y, widths, gap_ratio)
    if detected.size >= min_dividers or y.size == 0:
        return detected
    height = float(image_height) if image_height > 0 else float(y.max())
    return np.sort(np.asarray(fixed_dividers, dtype=np.float64) * height)


def assign_zones(foot_lines: ArrayLike, dividers: ArrayLike) -> NDArray[np.int64]:
    """Zone label of each foot line: the number of dividers below it in the image (0 = nearest zone).

    Parameters
    ----------
    foot_lines
        Foot line of each pedestrian.
    dividers
        Divider y positions (any order).

    Returns
    -------
    numpy.ndarray
        Integer zone label per pedestrian, same order as ``foot_lines``.
    """
    y = np.asarray(foot_lines, dtype=np.float64).reshape(-1)
    d = np.sort(np.asarray(dividers, dtype=np.float64).reshape(-1))
    # Dividers strictly greater than y lie below the foot in the image (y grows downwards).
    return (d.size - np.searchsorted(d, y, side='right')).astype(np.int64)
