"""Annotate an image with groups: boxes, stable ids, zone index, member count, source, and the foot line.

Used by the tracker node's debug image and by the demo video. Pure OpenCV drawing, no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.errors import ConfigError
from zone_group_ros.tracking.group_tracker import GroupSource, TrackedGroup
from zone_group_ros.types import Group, Pedestrian

# Colours (BGR) for group ids, cycled: well separated, readable on street scenes.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (0, 200, 255), (255, 120, 0), (60, 220, 60), (200, 60, 255), (0, 90, 255),
    (255, 220, 0), (180, 180, 40), (120, 60, 200), (40, 160, 255), (255, 60, 140),
)
FOOT_LINE_COLOR: tuple[int, int, int] = (0, 0, 255)
PEDESTRIAN_COLOR: tuple[int, int, int] = (200, 200, 200)


def color_for(group_id: int) -> tuple[int, int, int]:
    """The palette colour of a group id."""
    return PALETTE[int(group_id) % len(PALETTE)]


def group_label(group: Group, source: GroupSource | None = None) -> str:
    """Label text: ``#id z<zone> n<members>`` and ``D`` (detected) or ``T`` (tracked) when known."""
    text = f'#{group.id} z{group.zone} n{len(group.member_ids)}'
    if source is not None:
        text += ' D' if source == GroupSource.DETECTED else ' T'
    return text


def foot_line_y(height: int, horizon_ratio: float) -> int:
    """Row of the far-away foot line: pedestrians whose feet are above it are filtered as too far."""
    if not 0.0 <= horizon_ratio <= 1.0:
        raise ConfigError(f'horizon_ratio must be in [0, 1], got {horizon_ratio}')
    return int(round(horizon_ratio * height))


def draw_groups(image: NDArray[np.uint8], groups: Sequence[Group | TrackedGroup], *,
                horizon_ratio: float | None = None, pedestrians: Sequence[Pedestrian] = (),
                lost_ids: Sequence[int] = (), caption: str = '', thickness: int = 2) -> NDArray[np.uint8]:
    """Return a copy of ``image`` (H, W, 3 uint8 BGR) with the groups drawn on it.

    Parameters
    ----------
    image : ndarray
        The frame; it is not modified.
    groups : sequence of Group or TrackedGroup
        Groups to draw; a ``TrackedGroup`` also shows its source (D/T).
    horizon_ratio : float, optional
        Draw the far-away foot line at ``horizon_ratio * height``.
    pedestrians : sequence of Pedestrian
        Member boxes, drawn thin under the group boxes.
    lost_ids : sequence of int
        Ids whose tracker failed on this frame, listed in the caption line.
    caption : str
        Text at the top-left (e.g. the method and frame number).
    thickness : int
        Line thickness of the group boxes.

    Raises
    ------
    ConfigError
        When the image is not (H, W, 3) uint8 or horizon_ratio is outside [0, 1].
    """
    if not (isinstance(image, np.ndarray) and image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8):
        raise ConfigError(f'expected an (H, W, 3) uint8 image, got shape {getattr(image, "shape", None)}')
    out = image.copy()
    height = out.shape[0]
    font = cv2.FONT_HERSHEY_SIMPLEX
    if horizon_ratio is not None:
        y = foot_line_y(height, horizon_ratio)
        cv2.line(out, (0, y), (out.shape[1] - 1, y), FOOT_LINE_COLOR, 1, cv2.LINE_8)
        cv2.putText(out, 'far-away foot line', (4, max(12, y - 4)), font, 0.4, FOOT_LINE_COLOR, 1, cv2.LINE_AA)
    for p in pedestrians:
        b = p.box
        cv2.rectangle(out, (int(round(b.x)), int(round(b.y))), (int(round(b.x2)), int(round(b.y2))),
                      PEDESTRIAN_COLOR, 1)
    for item in groups:
        group, source = (item.group, item.source) if isinstance(item, TrackedGroup) else (item, None)
        color = color_for(group.id)
        b = group.box
        p1, p2 = (int(round(b.x)), int(round(b.y))), (int(round(b.x2)), int(round(b.y2)))
        cv2.rectangle(out, p1, p2, color, thickness)
        label = group_label(group, source)
        (tw, th), base = cv2.getTextSize(label, font, 0.5, 1)
        ty = p1[1] - 4 if p1[1] - th - base - 4 >= 0 else p2[1] + th + 4
        cv2.rectangle(out, (p1[0], ty - th - base), (p1[0] + tw + 2, ty + base), color, cv2.FILLED)
        cv2.putText(out, label, (p1[0] + 1, ty), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    text = caption
    if lost_ids:
        text = (text + '  ' if text else '') + 'lost: ' + ','.join(str(i) for i in lost_ids)
    if text:
        cv2.putText(out, text, (6, 18), font, 0.55, (255, 255, 255), 2, cv2.LINE_AA)
        cv2.putText(out, text, (6, 18), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    return out
