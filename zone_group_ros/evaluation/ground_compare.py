"""ground-dbscan (metres) against Z-DBSCAN (pixels) on data whose ground positions are known or computable
(docs/results.md, "Metric grouping"):

* the synthetic scene: positions from the boxes with the generator's exact camera (``calib.txt``, 1.5 m, level);
* KITTI-0013: positions from the labels' boxes with the calib's P2 and the 1.65 m mounting (zone_group_ros.geometry);
* ETH/UCY: positions from the scenes' own homographies (foot point -> ground plane), as the annotators' metres.

Both methods see the same boxes, filter and labels; the score is the mean per-frame ARI and the group F1s.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from zone_group_ros.evaluation.metrics import Evaluation, evaluate
from zone_group_ros.grouping.groups import GroupingParams, group_frame
from zone_group_ros.types import Frame

Locator = Callable[[Frame], NDArray[np.float64]]


@dataclass(frozen=True)
class Comparison:
    """One data set: the two methods' evaluations and how many boxes got a ground position."""

    name: str
    ground: Evaluation
    image: Evaluation
    placed: int
    boxes: int


def compare(name: str, frames: Mapping[int, Frame], truth: Mapping[int, Mapping[int, int]], locate: Locator,
            params: GroupingParams, width: int = 0, height: int = 0) -> Comparison:
    """Group every labelled frame with ground-dbscan (positions from ``locate``) and z-dbscan; score both."""
    ground_labels: dict[int, dict[int, int]] = {}
    image_labels: dict[int, dict[int, int]] = {}
    placed = boxes = 0
    for n, frame in sorted(frames.items()):
        if n not in truth:
            continue
        sized = replace(frame, image_width=frame.image_width or width, image_height=frame.image_height or height)
        pos = locate(sized)
        boxes += len(pos)
        placed += int(np.isfinite(pos).all(axis=1).sum()) if len(pos) else 0
        ground_labels[n] = group_frame(sized, params, method='ground-dbscan', ground=pos).label_map()
        image_labels[n] = group_frame(sized, params, method='z-dbscan').label_map()
    return Comparison(name, evaluate(ground_labels, truth), evaluate(image_labels, truth), placed, boxes)


def camera_locator(camera: object, cues: object = None) -> Locator:
    """Positions (x, z) from boxes through a :class:`~zone_group_ros.geometry.camera.CameraModel`; NaN = none."""
    from zone_group_ros.geometry.ground import locate_boxes

    def locate(frame: Frame) -> NDArray[np.float64]:
        est = locate_boxes(camera, frame.boxes_xywh(), cues)  # type: ignore[arg-type]
        return np.where(est.valid[:, None], est.position[:, [0, 2]], np.nan)

    return locate


def homography_locator(world_to_image: NDArray[np.float64]) -> Locator:
    """Positions (metres, the scene's ground plane) of the foot points through an image -> world homography."""
    image_to_world = np.linalg.inv(world_to_image)

    def locate(frame: Frame) -> NDArray[np.float64]:
        b = frame.boxes_xywh()
        if not len(b):
            return np.zeros((0, 2))
        foot = np.c_[b[:, 0] + b[:, 2] / 2.0, b[:, 1] + b[:, 3], np.ones(len(b))]
        w = foot @ image_to_world.T
        return w[:, :2] / w[:, 2:3]

    return locate


def run_all(data: Path, synth_dir: Path | None, kitti_labels: Path | None, cfg: Path) -> list[Comparison]:
    """Every comparison whose data is at hand (synthetic sequence folder, KITTI labels csv, ETH/UCY folder)."""
    from zone_group_ros.datasets import ethucy, groups_csv, kitti, mot
    from zone_group_ros.evaluation.locate import KITTI_PERSON_HEIGHT
    from zone_group_ros.geometry.calibrate import calibrate_person_height
    from zone_group_ros.geometry.camera import CameraModel, Mounting, camera_from_kitti
    from zone_group_ros.geometry.ground import CueModel

    out: list[Comparison] = []
    if synth_dir is not None and (synth_dir / 'calib.txt').is_file():
        seq = mot.open_mot_sequence(synth_dir)
        cam = camera_from_kitti(kitti.read_kitti_calib(synth_dir / 'calib.txt').p2, Mounting(1.5))
        out.append(compare('synthetic (seed 0)', seq.boxes, groups_csv.read_group_labels(synth_dir / 'groups.csv'),
                           camera_locator(cam, CueModel(use_height=False)),
                           GroupingParams.from_yaml(cfg / 'synthetic.yaml'), seq.width, seq.height))
    kitti_root = data / 'kitti-tracking' / 'training'
    if kitti_labels is not None and kitti_labels.is_file():
        frames = kitti.read_kitti_boxes(kitti_root / 'label_02' / '0013.txt', 1242, 375)
        cam = camera_from_kitti(kitti.read_kitti_calib(kitti_root / 'calib' / '0013.txt').p2, Mounting(1.65))
        peds = np.array([[p.box.x, p.box.y, p.box.w, p.box.h] for f in frames.values() for p in f.pedestrians
                         if p.class_name == 'Pedestrian']).reshape(-1, 4)
        cues = CueModel(person_height=calibrate_person_height(peds, cam,
                                                              CueModel(person_height=KITTI_PERSON_HEIGHT)).height)
        out.append(compare('KITTI-0013', frames, groups_csv.read_group_labels(kitti_labels), camera_locator(cam, cues),
                           GroupingParams.from_yaml(cfg / 'kitti.yaml'), 1242, 375))
    eth = data / 'eth-ucy-groups'
    for scene in sorted(p.parent for p in eth.glob('**/obsmat.txt')) if eth.is_dir() else []:
        conv = ethucy.convert_scene(scene)
        out.append(compare(f'ETH/UCY {conv.name}', conv.frames, conv.labels, homography_locator(conv.world_to_image),
                           GroupingParams.from_yaml(cfg / 'ethucy.yaml'), conv.width, conv.height))
    _ = CameraModel
    return out


def render(rows: list[Comparison], eps: float) -> list[str]:
    """The Markdown section."""
    def f(v: float) -> str:
        return '-' if v != v else f'{v:.3f}'

    out = ['## Metric grouping: ground-dbscan against Z-DBSCAN', '',
           f'ground-dbscan = DBSCAN (MinPts 1) on ground positions with epsilon {eps:g} m; Z-DBSCAN = the paper\'s '
           'method on the image foot points. Same boxes, filter and labels; positions: synthetic from its exact '
           'camera (foot line), KITTI-0013 from P2 and the 1.65 m mounting (foot line + box height), ETH/UCY from '
           'the scenes\' homographies.', '',
           '| data | ARI ground-dbscan | ARI z-dbscan | F1@2/3 ground / z | F1@1 ground / z | boxes placed |',
           '|---|---|---|---|---|---|']
    for r in rows:
        g, z = r.ground, r.image
        out.append(f'| {r.name} | {f(g.mean_ari)} | {f(z.mean_ari)} | {f(g.f1_two_thirds.f1)} / '
                   f'{f(z.f1_two_thirds.f1)} | {f(g.f1_one.f1)} / {f(z.f1_one.f1)} | {r.placed}/{r.boxes} |')
    return out + ['']
