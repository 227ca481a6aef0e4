"""What a dataset sequence is on disk: :class:`ImageSequence` (images, frame numbers, boxes, calibration),
compact frame-range descriptions and ``WxH`` image sizes."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from zone_group_ros.errors import ConfigError
from zone_group_ros.types import Frame


@dataclass(frozen=True)
class ImageSequence:
    """The images of one dataset sequence, as found on disk.

    Attributes
    ----------
    name:
        Sequence name (MOT ``name``, or the KITTI image folder's name).
    frame_rate:
        Frames per second.
    width, height:
        Image size in pixels (from seqinfo.ini, or from the first image for KITTI).
    first_frame:
        Number of the first frame (MOT 1, KITTI 0).
    length:
        Number of frames the sequence should have (MOT ``seqLength``; KITTI: last labelled or imaged frame + 1).
    images:
        Frame number -> image path, only for images that exist.
    missing_frames:
        Frame numbers in ``first_frame .. first_frame + length - 1`` without an image, ascending.
    boxes:
        Ground truth: frame number -> Frame (empty frames are not listed).
    calib_path:
        KITTI calibration file, if given.
    """

    name: str
    frame_rate: float
    width: int
    height: int
    first_frame: int
    length: int
    images: dict[int, Path]
    missing_frames: tuple[int, ...]
    boxes: dict[int, Frame] = field(default_factory=dict)
    calib_path: Path | None = None

    @property
    def frame_numbers(self) -> list[int]:
        """Every frame number of the sequence, ascending, whether or not its image exists."""
        return list(range(self.first_frame, self.first_frame + self.length))

    def stamp(self, frame: int) -> float:
        """Header stamp of a frame in seconds: ``(frame - first_frame) / frame_rate`` (epoch: the first frame)."""
        return (frame - self.first_frame) / self.frame_rate


def frame_ranges(frames: Iterable[int]) -> str:
    """Describe frame numbers compactly, e.g. ``'5-600'`` or ``'3, 7-9'`` (for missing-frame reports)."""
    nums = sorted(set(frames))
    parts: list[str] = []
    i = 0
    while i < len(nums):
        j = i
        while j + 1 < len(nums) and nums[j + 1] == nums[j] + 1:
            j += 1
        parts.append(str(nums[i]) if i == j else f'{nums[i]}-{nums[j]}')
        i = j + 1
    return ', '.join(parts)



def parse_size(text: str | None) -> tuple[int, int] | None:
    """``WxH`` -> (W, H); None for None (the option was not given).

    Raises
    ------
    ConfigError
        ``--image-size must look like 1920x1080, got '1920'`` / ``--image-size must be positive, got '0x375'``.
    """
    if text is None:
        return None
    try:
        w, h = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise ConfigError(f'--image-size must look like 1920x1080, got {text!r}') from None
    if w <= 0 or h <= 0:
        raise ConfigError(f'--image-size must be positive, got {text!r}')
    return (w, h)
