"""Scores of a recorded pipeline run against a labelled sequence: grouping quality and group-id stability.

Inputs are what the pipeline published (per frame: the groups with their ids, member ids and boxes; per
keyframe: the detections whose indices the member ids refer to) and the sequence's ground truth (boxes with
track ids, and group labels). Detections are matched to ground-truth boxes by IoU (see
:func:`zone_group_ros.evaluation.sequence.match_to_truth`), which turns member ids into ground-truth ids.

- Grouping: ARI and F1 on the keyframes (``zone_group_ros.evaluation.metrics.evaluate``), over the detected
  pedestrians only; and end to end (``zone_group_ros.evaluation.metrics.end_to_end``): pedestrian recall
  against the truth and group precision / recall / F1 against all true groups of the keyframes at the half,
  2/3 and exact criteria, where detections that match no true pedestrian count as wrong members and a true
  group whose members were not detected counts as missed.
- Member ids are the detection indices of the keyframe whose groups a message carries: the message's stamp minus
  its ``keyframe_age_sec`` (:attr:`OutputFrame.ref_frame`); scoring them against the latest detections instead
  made every late keyframe of a live run look like id switches and misplaced boxes.
- Group-id switches (MOT's IDSW, applied to groups): every frame, each true group is assigned the predicted
  group holding most of its members; a switch is counted when that predicted id changes between two frames in
  which the true group is assigned.
- Box quality: mean IoU between each predicted group box and the union of the ground-truth boxes of its
  majority true group, on keyframes and on tracked frames separately.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from zone_group_ros.evaluation.metrics import EndToEnd, Evaluation, end_to_end, evaluate
from zone_group_ros.types import Box, Frame


@dataclass(frozen=True)
class OutputGroup:
    """One group of one published frame."""

    id: int
    member_ids: tuple[int, ...]
    box: Box
    zone: int = -1


@dataclass(frozen=True)
class OutputFrame:
    """One published /pedestrian_groups message, located in the sequence."""

    frame: int
    keyframe: bool
    groups: tuple[OutputGroup, ...]
    #: the keyframe whose detections the member ids refer to (the message's stamp minus its
    #: ``keyframe_age_sec``); None: the latest keyframe at or before ``frame`` (a replay that holds keyframes back)
    ref_frame: int | None = None


@dataclass(frozen=True)
class OnlineScores:
    """What :func:`score_run` measured."""

    keyframe_evaluation: Evaluation
    id_switches: int
    true_group_frames: int
    keyframe_box_iou: float
    tracked_box_iou: float
    end_to_end: EndToEnd


def member_to_truth_ids(detections: Mapping[int, Frame], truth: Mapping[int, Frame],
                        min_iou: float = 0.5) -> dict[int, dict[int, int]]:
    """Per keyframe: detection id -> ground-truth id (only for matched detections)."""
    from zone_group_ros.evaluation.sequence import match_to_truth

    out: dict[int, dict[int, int]] = {}
    for frame_no, det in detections.items():
        matched = match_to_truth(det, truth.get(frame_no), min_iou)
        out[frame_no] = {d.id: m.id for d, m in zip(det.pedestrians, matched.pedestrians) if m.id >= 0}
    return out


def score_run(outputs: Sequence[OutputFrame], detections: Mapping[int, Frame], truth: Mapping[int, Frame],
              labels: Mapping[int, Mapping[int, int]]) -> OnlineScores:
    """Score a run; ``detections`` are the keyframes' published pedestrians keyed by frame number."""
    id_map = member_to_truth_ids(detections, truth)
    keyframes = sorted(id_map)
    pred_labels: dict[int, dict[int, int]] = {}
    pred_all: dict[int, dict[int, int]] = {}   # every grouped detection; unmatched ones get ids below any truth id
    assigned: dict[int, int] = {}   # true group -> predicted id at its last assigned frame
    switches = 0
    covered = 0
    iou_key: list[float] = []
    iou_track: list[float] = []
    for out in sorted(outputs, key=lambda o: o.frame):
        # Member ids refer to the detections of the keyframe whose groups these are: live, a keyframe's groups come
        # after several later frames went out (and the next keyframe's detections), so the message says which
        # (ref_frame); else the latest keyframe at or before this frame.
        ref = (out.ref_frame if out.ref_frame is not None and out.ref_frame in id_map
               else max((k for k in keyframes if k <= out.frame), default=None))
        if ref is None:
            continue
        mapping = id_map[ref]
        frame_labels = labels.get(out.frame, {})
        if out.keyframe and out.frame in id_map:
            pred_labels[out.frame] = {mapping[m]: g.id for g in out.groups for m in g.member_ids if m in mapping}
            pred_all[out.frame] = {mapping.get(m, -1_000_000 - m): g.id for g in out.groups for m in g.member_ids}
        votes: dict[int, Counter[int]] = {}
        for g in out.groups:
            truth_groups = [frame_labels[mapping[m]] for m in g.member_ids if m in mapping and mapping[m] in frame_labels]
            if not truth_groups:
                continue
            majority = Counter(truth_groups).most_common(1)[0][0]
            votes.setdefault(majority, Counter())[g.id] += truth_groups.count(majority)
            members = [p.box for p in truth.get(out.frame, Frame(out.frame)).pedestrians
                       if frame_labels.get(p.id) == majority]
            if members:
                (iou_key if out.keyframe else iou_track).append(g.box.iou(Box.union(members)))
        for true_group, counter in votes.items():
            best = counter.most_common(1)[0][0]
            covered += 1
            if true_group in assigned and assigned[true_group] != best:
                switches += 1
            assigned[true_group] = best
    evaluation = evaluate(pred_labels, labels)
    keyframe_truth = {f: labels[f] for f in keyframes if f in labels}
    return OnlineScores(evaluation, switches, covered, _mean(iou_key), _mean(iou_track),
                        end_to_end(pred_all, keyframe_truth))


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else float('nan')
