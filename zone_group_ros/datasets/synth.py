"""Synthetic sequences on disk: ``generate_sequence`` writes the MOT17 layout (images, gt, ``groups.csv``,
``seqinfo.ini``) from ``synth_scene`` and ``synth_render``; a HOG recall check of the drawn people.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from zone_group_ros.datasets.groups_csv import write_group_labels
from zone_group_ros.datasets.mot import write_mot_boxes
from zone_group_ros.datasets.synth_render import Renderer
from zone_group_ros.datasets.synth_scene import SynthConfig, SynthScene, simulate
from zone_group_ros.errors import DatasetError
from zone_group_ros.types import Box, Pedestrian

# --------------------------------------------------------------------------------------------------- output

def _write_seqinfo(path: Path, config: SynthConfig) -> None:
    fps = f'{config.fps:g}'
    path.write_text(
        '[Sequence]\n'
        f'name={config.name}\nimDir=img1\nframeRate={fps}\nseqLength={config.frames}\n'
        f'imWidth={config.width}\nimHeight={config.height}\nimExt=.jpg\n',
        encoding='utf-8',
    )


def _write_calib(path: Path, scene: SynthScene) -> None:
    """The camera as a KITTI-format calib file (``P2``: K with no translation), which ``open_mot_sequence`` and
    the bag converter pick up (``/camera/camera_info`` then carries K and P; the eye height is in the config)."""
    c = scene.camera
    p2 = [c.focal, 0.0, c.cx, 0.0, 0.0, c.focal, c.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    path.write_text('P2: ' + ' '.join(f'{v:.12e}' for v in p2) + '\n', encoding='utf-8')


@dataclass(frozen=True, slots=True)
class SynthResult:
    """What ``generate_sequence`` wrote."""

    out_dir: Path
    frames: int
    pedestrians: int
    groups: int
    boxes: int


def iter_frame_images(scene: SynthScene) -> Iterator[tuple[int, NDArray[np.uint8]]]:
    """(1-based frame, image) for every frame; the image buffer is reused between frames."""
    renderer = Renderer(scene)
    for index in range(1, scene.config.frames + 1):
        yield index, renderer.render(index)


def generate_sequence(out_dir: Path, config: SynthConfig,
                      progress: Callable[[int], object] | None = None) -> SynthResult:
    """Simulate, render and write a MOT17-layout sequence plus ``groups.csv`` into ``out_dir``.

    Everything is written into a hidden sibling folder first and moved into place at the end, so a failure
    or an interrupt leaves no half-written sequence behind.

    Raises
    ------
    DatasetError
        If ``out_dir`` exists and is not empty, or a file cannot be written.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise DatasetError(f'output folder {out_dir} exists and is not empty')
    scene = simulate(config)
    tmp = out_dir.with_name(f'.{out_dir.name}.partial-{os.getpid()}')
    try:
        img_dir = tmp / 'img1'
        img_dir.mkdir(parents=True)
        params = [cv2.IMWRITE_JPEG_QUALITY, config.jpeg_quality]
        for index, image in iter_frame_images(scene):
            target = img_dir / f'{index:06d}.jpg'
            if not cv2.imwrite(str(target), image, params):
                raise DatasetError(f'cannot write image {out_dir / "img1" / target.name}')
            if progress is not None:
                progress(1)
        annotations = scene.annotations()
        labels = scene.group_labels()
        write_mot_boxes(tmp / 'gt' / 'gt.txt', annotations)
        write_group_labels(tmp / 'groups.csv', labels)
        _write_seqinfo(tmp / 'seqinfo.ini', config)
        _write_calib(tmp / 'calib.txt', scene)
        tmp.replace(out_dir)  # an empty existing out_dir is replaced too
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise DatasetError(f'cannot write the sequence {out_dir}: {exc}') from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    people = {p.id for f in annotations.values() for p in f.pedestrians}
    groups = {g for f in labels.values() for g in f.values()}
    return SynthResult(out_dir, config.frames, len(people), len(groups),
                       sum(len(f.pedestrians) for f in annotations.values()))


# --------------------------------------------------------------------------------------------------- HOG check

#: Where the person sits in a HOG detection window: fractions of the window's width cut from the left and right
#: and of its height from the top and bottom to turn a detection into a person box. Measured on rendered
#: people (median over matched detections, seeds 0-2): left 0.206, right 0.205, top 0.119, bottom 0.172.
HOG_SHRINK_X = 0.205
HOG_SHRINK_TOP = 0.12
HOG_SHRINK_BOTTOM = 0.17


@dataclass(frozen=True, slots=True)
class HogRecall:
    """How many of the selected ground-truth people HOG found at IoU >= the threshold."""

    considered: int
    found: int
    detections: int

    @property
    def recall(self) -> float:
        """found / considered (0 when nothing was considered)."""
        return self.found / self.considered if self.considered else 0.0


def hog_people(image: NDArray[np.uint8], scale: float = 1.05) -> list[Box]:
    """OpenCV's default HOG people detector on an image, boxes shrunk to the person (no NMS beyond OpenCV's)."""
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), dtype=np.float32))
    rects, _ = hog.detectMultiScale(image, winStride=(8, 8), padding=(8, 8), scale=scale)
    out = []
    for x, y, w, h in np.asarray(rects).reshape(-1, 4):
        dx = HOG_SHRINK_X * w
        out.append(Box(float(x + dx), float(y + HOG_SHRINK_TOP * h), float(w - 2 * dx),
                       float(h * (1.0 - HOG_SHRINK_TOP - HOG_SHRINK_BOTTOM))))
    return out


def recall_at_iou(detections: Sequence[Box], truth: Sequence[Pedestrian], min_height: float = 100.0,
                  min_visibility: float = 0.0, iou: float = 0.5) -> HogRecall:
    """Recall of ``detections`` over the people at least ``min_height`` px tall and ``min_visibility`` visible:
    greedy one-to-one matching, tallest person first, each to its best unused detection with IoU >= ``iou``."""
    wanted = [p for p in truth if p.box.h >= min_height and p.visibility >= min_visibility]
    used: set[int] = set()
    found = 0
    for p in sorted(wanted, key=lambda q: -q.box.h):
        best, best_j = iou, -1
        for j, d in enumerate(detections):
            if j not in used:
                v = p.box.iou(d)
                if v >= best:
                    best, best_j = v, j
        if best_j >= 0:
            used.add(best_j)
            found += 1
    return HogRecall(len(wanted), found, len(detections))
