"""Offline evaluation of the grouping methods on a dataset sequence (no ROS; the same core as the nodes).

``evaluate_sequence`` groups every frame of a sequence with each method and compares the labels with group
labels (``frame,id,group``): the per-frame Adjusted Rand Index (the paper's measure, Section V.C) and its mean,
and group F1 at the GCFF thresholds 2/3 and 1 (``zone_group_ros.evaluation.metrics``).

Boxes come from the ground truth (``gt``), the sequence's public detections (``det``) or a detector run on the
sequence's images. Detections carry no ground-truth id, so each frame's detections are matched to the ground-truth
boxes (IoU >= 0.5, optimal assignment); matched detections take the ground-truth id, unmatched ones keep a
negative id that no label names. The ARI and F1 of :func:`~zone_group_ros.evaluation.metrics.evaluate` run over
the correctly detected pedestrians only (a detector that finds 10 of 68 people can score ARI 1.0 there), so every
method is also scored end to end (:func:`~zone_group_ros.evaluation.metrics.end_to_end`): pedestrian recall
against the truth, and group precision / recall / F1 against all true groups at the half, 2/3 and exact criteria,
where a true group whose members were not detected counts as missed.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from zone_group_ros.errors import ConfigError, DatasetError
from zone_group_ros.evaluation.metrics import END_TO_END_THRESHOLDS, EndToEnd, Evaluation, end_to_end, evaluate
from zone_group_ros.grouping.groups import (
    BOX_METHODS,
    METHODS,
    TEMPORAL,
    GroupingParams,
    GroupingResult,
    group_frame,
)
from zone_group_ros.types import Frame, Pedestrian

DATASETS = ('mot17', 'kitti', 'ethucy')
#: KITTI tracking images are 1242 x 375 (a few sequences 1224 x 370); used when no image is at hand.
KITTI_IMAGE_SIZE = (1242, 375)
#: The paper's headline Z-DBSCAN ARI (abstract, Section VI).
PAPER_ZDBSCAN_ARI = {'mot17': 0.635, 'kitti': 0.781}


@dataclass(frozen=True)
class SequenceBoxes:
    """The boxes of a sequence to group, with the image size and where they came from."""

    name: str
    frames: dict[int, Frame]
    width: int
    height: int
    source: str
    frame_rate: float = 0.0
    #: the ground-truth boxes per frame (for the kept / within_20m subsets); empty: the boxes are the truth
    truth: dict[int, Frame] = field(default_factory=dict)
    #: the sequence's calib.txt, when it has one (distances for within_20m)
    calib_path: Path | None = None


@dataclass(frozen=True)
class MethodResult:
    """One method's grouping of a sequence and its scores against the labels."""

    method: str
    labels: dict[int, dict[int, int]]
    results: dict[int, GroupingResult]
    evaluation: Evaluation
    end_to_end: EndToEnd
    #: end-to-end scores over :data:`SUBSETS` (``within_20m`` only where distances are known)
    subsets: dict[str, EndToEnd] = field(default_factory=dict)


def match_to_truth(detected: Frame, truth: Frame | None, min_iou: float = 0.5) -> Frame:
    """Give each detection the id of the ground-truth box it overlaps best (IoU >= min_iou, one-to-one).

    Unmatched detections get ids -1, -2, ... (never a ground-truth id).
    """
    from scipy.optimize import linear_sum_assignment

    peds = list(detected.pedestrians)
    new_ids = [-(i + 1) for i in range(len(peds))]
    if truth is not None and truth.pedestrians and peds:
        iou = np.array([[d.box.iou(t.box) for t in truth.pedestrians] for d in peds])
        rows, cols = linear_sum_assignment(-iou)
        for r, c in zip(rows, cols):
            if iou[r, c] >= min_iou:
                new_ids[r] = truth.pedestrians[c].id
    return replace(detected, pedestrians=[replace(p, id=i) for p, i in zip(peds, new_ids)])


def load_boxes(dataset: str, seq: Path, boxes: str = 'gt', image_size: tuple[int, int] | None = None,
               images: Path | None = None, detector_params: Mapping[str, Any] | None = None,
               progress: bool = True) -> SequenceBoxes:
    """Read a sequence's boxes for evaluation.

    Parameters
    ----------
    dataset
        ``mot17`` (MOTChallenge folder; also MOT16/15), ``kitti`` (a label_02 file) or ``ethucy`` (a folder
        written by ``zone-group ethucy``, MOT layout).
    seq
        The sequence folder (mot17, ethucy) or label file (kitti).
    boxes
        ``gt``, ``det`` (MOT ``det/det.txt``, or the only ``det/*.txt``) or a detector backend name (run on the sequence's images).
    image_size
        (width, height) when the sequence does not say.
    images
        KITTI image folder (``image_02/<seq>``) for detector boxes.
    """
    from zone_group_ros.datasets import kitti, mot

    if dataset not in DATASETS:
        raise DatasetError(f"dataset '{dataset}' is not one of {', '.join(DATASETS)}")
    if dataset == 'kitti':
        width, height = image_size or KITTI_IMAGE_SIZE
        seq_images = kitti.open_kitti_sequence(images, seq) if images is not None else None
        if seq_images is not None and seq_images.width:
            width, height = seq_images.width, seq_images.height
        truth = kitti.read_kitti_boxes(seq, width, height)
        image_paths = seq_images.images if seq_images is not None else {}
        calib_path = None
        name = seq.stem
        frame_rate = seq_images.frame_rate if seq_images is not None else kitti.KITTI_FRAME_RATE
    else:
        sequence = mot.open_mot_sequence(seq)
        width, height = sequence.width, sequence.height
        if image_size is not None:
            width, height = image_size
        truth = {f: replace(fr, image_width=width, image_height=height) for f, fr in sequence.boxes.items()}
        image_paths = sequence.images
        name = sequence.name
        frame_rate = sequence.frame_rate
        calib_path = sequence.calib_path
    if boxes == 'gt':
        return SequenceBoxes(name, truth, width, height, 'ground truth', frame_rate, calib_path=calib_path)
    if boxes == 'det':
        if dataset == 'kitti':
            raise DatasetError('KITTI tracking has no public detection file; use --boxes gt or a detector name')
        det_path = seq / 'det' / 'det.txt'
        others = sorted((seq / 'det').glob('*.txt')) if (seq / 'det').is_dir() else []
        if not det_path.is_file() and len(others) == 1:
            det_path = others[0]  # e.g. a non-official detection file that is the folder's only one
        if not det_path.is_file():
            raise DatasetError(f'no public detections: {det_path} does not exist')
        detected = mot.read_mot_boxes(det_path, width, height)
        frames = {f: match_to_truth(_as_person(d), truth.get(f)) for f, d in detected.items()}
        return SequenceBoxes(name, frames, width, height, f'public detections ({det_path.name})', frame_rate,
                             truth, calib_path)
    return replace(_detector_boxes(name, boxes, image_paths, truth, width, height, detector_params or {}, progress),
                   frame_rate=frame_rate, truth=truth, calib_path=calib_path)


def _as_person(frame: Frame) -> Frame:
    """Public MOT detections have class -1: they are all person detections."""
    return replace(frame, pedestrians=[replace(p, class_name='person') for p in frame.pedestrians])


def _detector_boxes(name: str, backend: str, image_paths: Mapping[int, Path], truth: Mapping[int, Frame],
                    width: int, height: int, params: Mapping[str, Any], progress: bool) -> SequenceBoxes:
    from zone_group_ros.detection.factory import make_detector
    from zone_group_ros.sensors.images import read_bgr

    if not image_paths:
        raise DatasetError(f'--boxes {backend} needs the sequence images, and none were found')
    detector = make_detector(backend, **dict(params))
    frames: dict[int, Frame] = {}
    items = sorted(image_paths.items())
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc=f'detect ({backend})', unit='frame')  # type: ignore[assignment]
    for frame_no, path in items:
        image = read_bgr(path)
        if image is None:
            raise DatasetError(f'cannot read image {path}')
        peds: list[Pedestrian] = list(detector.detect(image))
        detected = Frame(frame_no, peds, image.shape[1], image.shape[0])
        frames[frame_no] = match_to_truth(detected, truth.get(frame_no))
    return SequenceBoxes(name, frames, width, height, f'detector {backend} on {len(frames)} image(s)')


def subset_keep(boxes: SequenceBoxes, horizon_ratio: float, camera: Any = None) -> dict[str, dict[int, set[int]]]:
    """Per subset of :data:`SUBSETS`, per frame, the ids scored: the true pedestrians in it (by their true boxes)
    and the false detections (negative ids) in it by their own boxes."""
    keep: dict[str, dict[int, set[int]]] = {}
    for frame_no, frame in boxes.frames.items():
        truth = boxes.truth.get(frame_no, frame) if boxes.truth else frame
        people = list(truth.pedestrians) + [p for p in frame.pedestrians if p.id < 0]
        for name, ids in subset_ids(people, boxes.height, horizon_ratio, camera).items():
            keep.setdefault(name, {})[frame_no] = ids
    return keep


def evaluate_sequence(boxes: SequenceBoxes, truth_labels: Mapping[int, Mapping[int, int]],
                      methods: Sequence[str] = METHODS, params: GroupingParams | None = None,
                      apply_filter: bool = True, camera: Any = None) -> dict[str, MethodResult]:
    """Group every frame with each method and score it against the labels (``camera``: see
    :func:`sequence_camera`, for the ``within_20m`` subset)."""
    params = params or GroupingParams()
    keep = subset_keep(boxes, params.horizon_ratio, camera)
    out: dict[str, MethodResult] = {}
    sized = {n: replace(frame, image_width=frame.image_width or boxes.width,
                        image_height=frame.image_height or boxes.height) for n, frame in boxes.frames.items()}
    # end to end: every labelled frame of the boxes at hand (a frame without detections misses its groups)
    scored_truth = {f: truth_labels[f] for f in boxes.frames if f in truth_labels}
    for method in methods:
        labels: dict[int, dict[int, int]] = {}
        results: dict[int, GroupingResult] = {}
        if method == TEMPORAL:
            from zone_group_ros.grouping.temporal import group_sequence

            temporal = group_sequence(sized, params, boxes.frame_rate or 1.0, apply_filter=apply_filter)
            results = {n: r.grouping for n, r in temporal.items()}
            labels = {n: r.label_map() for n, r in results.items()}
        else:
            for frame_no, frame in sorted(sized.items()):
                result = group_frame(frame, params, method=method, apply_filter=apply_filter)
                results[frame_no] = result
                labels[frame_no] = result.label_map()
        out[method] = MethodResult(method, labels, results, evaluate(labels, truth_labels),
                                   end_to_end(labels, scored_truth),
                                   {name: end_to_end(labels, scored_truth, keep=ids) for name, ids in keep.items()})
    return out


def summary_rows(results: Mapping[str, MethodResult]) -> list[dict[str, Any]]:
    """One row per method: frames compared, mean ARI, F1 at 2/3 and 1, mean group-count error (all over the
    detected pedestrians), and the end-to-end scores (``e2e_*``: pedestrian recall; group precision, recall, F1
    against all true groups at ``half``, ``2_3`` and ``1``)."""
    rows = []
    for method, res in results.items():
        ev = res.evaluation
        e2e = res.end_to_end
        row: dict[str, Any] = {
            'method': method, 'frames': ev.frames, 'pedestrians': ev.pedestrians,
            'mean_ari': _round(ev.mean_ari), 'f1_2_3': _round(ev.f1_two_thirds.f1), 'f1_1': _round(ev.f1_one.f1),
            'group_count_error': _round(ev.mean_group_count_error),
            'e2e_true_pedestrians': e2e.true_pedestrians, 'e2e_found_pedestrians': e2e.found_pedestrians,
            'e2e_pedestrian_recall': _round(e2e.pedestrian_recall),
        }
        for t, name in zip(END_TO_END_THRESHOLDS, E2E_NAMES):
            score = e2e.scores[t]
            row[f'e2e_precision_{name}'] = _round(score.precision)
            row[f'e2e_recall_{name}'] = _round(score.recall)
            row[f'e2e_f1_{name}'] = _round(score.f1)
        for subset, sub in res.subsets.items():
            row[f'e2e_{subset}_pedestrian_recall'] = _round(sub.pedestrian_recall)
            for t, name in zip(END_TO_END_THRESHOLDS, E2E_NAMES):
                row[f'e2e_{subset}_f1_{name}'] = _round(sub.scores[t].f1)
        rows.append(row)
    return rows


#: Names of END_TO_END_THRESHOLDS in the summary keys.
E2E_NAMES = ('half', '2_3', '1')
#: The subsets a planner cares about, scored beside all pedestrians: those the far filter keeps (foot line at or
#: below ``horizon_ratio`` x height) and those whose foot point lies within WITHIN_M metres ahead of the camera.
SUBSETS = ('kept', 'within_20m')
WITHIN_M = 20.0


def sequence_camera(calib_path: Path | None, camera_height: float, camera_pitch_deg: float = 0.0,
                    width: int = 0, height: int = 0) -> Any:
    """The camera of a sequence with a KITTI-format ``calib.txt`` (``zone-group synth`` writes one) mounted at
    ``camera_height`` metres, or None without a calib file: then no distance is known and ``within_20m`` is
    not scored."""
    if calib_path is None:
        return None
    from zone_group_ros.datasets.kitti import read_kitti_calib
    from zone_group_ros.geometry.camera import camera_from_kitti, mounting_from_degrees

    return camera_from_kitti(read_kitti_calib(calib_path).p2, mounting_from_degrees(camera_height, camera_pitch_deg),
                             width, height)


def subset_ids(pedestrians: Sequence[Pedestrian], image_height: int, horizon_ratio: float,
               camera: Any = None) -> dict[str, set[int]]:
    """The ids of ``pedestrians`` in each of :data:`SUBSETS` (``within_20m`` only with a ``camera``): the truth's
    boxes give the true positions; a false detection is placed by its own box."""
    out: dict[str, set[int]] = {'kept': {p.id for p in pedestrians
                                         if p.box.y + p.box.h >= horizon_ratio * image_height}}
    if camera is not None:
        from zone_group_ros.geometry.ground import CueModel, locate_boxes

        est = locate_boxes(camera, np.array([[p.box.x, p.box.y, p.box.w, p.box.h] for p in pedestrians],
                                            dtype=np.float64).reshape(-1, 4), CueModel(use_height=False))
        out['within_20m'] = {p.id for p, ok, d in zip(pedestrians, est.valid, est.depth_foot)
                             if ok and d <= WITHIN_M}
    return out


def _round(value: float) -> float | None:
    return None if math.isnan(value) else round(float(value), 4)


def write_outputs(out_dir: Path, boxes: SequenceBoxes, truth_labels: Mapping[int, Mapping[int, int]],
                  results: Mapping[str, MethodResult], dataset: str, plot_frame: int | None = None) -> dict[str, Any]:
    """Write per_frame.csv, summary.json and the plots; returns the summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / 'per_frame.csv', 'w', newline='', encoding='utf-8') as fh:
        writer = csv.writer(fh)
        writer.writerow(['method', 'frame', 'ari', 'predicted_groups', 'true_groups'])
        for method, res in results.items():
            ev = res.evaluation
            for frame_no, ari in sorted(ev.ari_per_frame.items()):
                writer.writerow([method, frame_no, f'{ari:.6f}', ev.predicted_groups_per_frame[frame_no],
                                 ev.true_groups_per_frame[frame_no]])
    rows = summary_rows(results)
    summary = {'dataset': dataset, 'sequence': boxes.name, 'boxes': boxes.source, 'image_size': [boxes.width, boxes.height],
               'methods': rows, 'paper_zdbscan_ari': PAPER_ZDBSCAN_ARI.get(dataset)}
    from zone_group_ros.evaluation import plots

    plots.method_bars(out_dir / 'methods.png', rows, f'{boxes.name} ({boxes.source})')
    plots.ari_per_frame(out_dir / 'ari_per_frame.png', {m: r.evaluation.ari_per_frame for m, r in results.items()},
                        boxes.name)
    if plot_frame is None:
        compared = {f for r in results.values() for f in r.evaluation.ari_per_frame}
        plot_frame = max(compared, key=lambda f: len(boxes.frames[f].pedestrians), default=None)
    if plot_frame is not None and plot_frame in boxes.frames:
        plots.foot_point_scatter(out_dir / f'scatter_frame_{plot_frame}.png', plot_frame,
                                 {m: r.results[plot_frame] for m, r in results.items() if plot_frame in r.results},
                                 truth_labels.get(plot_frame, {}), boxes.width, boxes.height)
        summary['scatter_frame'] = plot_frame
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2), encoding='utf-8')
    return summary


def evaluate_to_folder(dataset: str, seq: Path, labels: Path | None, out: Path, config: Path | None = None,
                       methods: Sequence[str] = BOX_METHODS, boxes: str = 'gt',
                       image_size: tuple[int, int] | None = None, images: Path | None = None,
                       frames: tuple[int, int] | None = None, apply_filter: bool = True,
                       plot_frame: int | None = None) -> tuple[SequenceBoxes, dict[str, Any]]:
    """``zone-group evaluate-sequence`` without the printing: score ``methods`` on one sequence against the
    group labels in ``labels``, write ``out`` (:func:`write_outputs`), return the boxes and the summary.

    Parameters
    ----------
    dataset, seq, boxes, image_size, images
        As :func:`load_boxes`.
    labels
        Group labels CSV (``frame,id,group``); None is an error, as a missing file.
    config
        Grouping parameters YAML (a ``/grouping_node`` section); None: the defaults.
    frames
        Only frames ``first`` to ``last`` (inclusive); None: all.

    Raises
    ------
    ConfigError
        An unknown method, or no labels file.
    """
    from zone_group_ros.datasets.groups_csv import read_group_labels

    unknown = [m for m in methods if m not in BOX_METHODS]
    if unknown:
        raise ConfigError(f"unknown method(s) {', '.join(unknown)}; choose from {', '.join(BOX_METHODS)}")
    if labels is None or not labels.is_file():
        raise ConfigError(f'group labels not found: {labels} (pass --labels; zone-group label-groups proposes them)')
    params = GroupingParams.from_yaml(config) if config else GroupingParams()
    loaded = load_boxes(dataset, seq, boxes, image_size, images)
    camera = sequence_camera(loaded.calib_path, _camera_height(config), 0.0, loaded.width, loaded.height)
    if frames is not None:
        lo, hi = frames
        loaded = replace(loaded, frames={f: fr for f, fr in loaded.frames.items() if lo <= f <= hi})
    truth = read_group_labels(labels)
    results = evaluate_sequence(loaded, truth, list(methods), params, apply_filter=apply_filter, camera=camera)
    return loaded, write_outputs(out, loaded, truth, results, dataset, plot_frame)


def _camera_height(config: Path | None) -> float:
    """The camera height (m) of a grouping YAML's ``/grouping_node`` section, else 1.5 (``zone-group synth``'s)."""
    import yaml

    data = (yaml.safe_load(config.read_text()) or {}) if config else {}
    return float(data.get('/grouping_node', {}).get('ros__parameters', {}).get('camera_height', 1.5))


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary rows as an aligned text table, with a note saying over which pedestrians each column runs."""
    head = (f'{"method":<10} {"frames":>6} {"peds":>6} {"ARI*":>7} {"F1@2/3*":>7} {"F1@1*":>7} {"|dK|*":>6} '
            f'{"ped rec":>7} {"F1 1/2":>7} {"F1 2/3":>7} {"F1 1":>7} {"kept rec":>8} {"F1 2/3":>7} {"20m rec":>7} '
            f'{"F1 2/3":>7}')
    lines = [head, '-' * len(head)]
    for r in rows:
        lines.append(f'{r["method"]:<10} {r["frames"]:>6} {r["pedestrians"]:>6} {_fmt(r["mean_ari"]):>7} '
                     f'{_fmt(r["f1_2_3"]):>7} {_fmt(r["f1_1"]):>7} {_fmt(r["group_count_error"], 2):>6} '
                     f'{_fmt(r.get("e2e_pedestrian_recall")):>7} {_fmt(r.get("e2e_f1_half")):>7} '
                     f'{_fmt(r.get("e2e_f1_2_3")):>7} {_fmt(r.get("e2e_f1_1")):>7} '
                     f'{_fmt(r.get("e2e_kept_pedestrian_recall")):>8} {_fmt(r.get("e2e_kept_f1_2_3")):>7} '
                     f'{_fmt(r.get("e2e_within_20m_pedestrian_recall")):>7} {_fmt(r.get("e2e_within_20m_f1_2_3")):>7}')
    lines.append('* over the detected (matched) pedestrians only; ped rec and F1 1/2, 2/3, 1: end to end, against '
                 'all true pedestrians and groups (undetected members and groups count as missed); kept: the same '
                 'over the pedestrians the far filter keeps, 20m: over those within 20 m (sequences with calib.txt)')
    return '\n'.join(lines)


def _fmt(value: float | None, digits: int = 3) -> str:
    return '-' if value is None else f'{value:.{digits}f}'
