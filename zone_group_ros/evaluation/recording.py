"""A recorded pipeline run (``zone-group demo``, ``bench realtime``, the end-to-end tests): read it back from the
bag, score it against the scene's truth, draw it, and summarise it as the demo's table.

The recording holds ``/pedestrian_groups``, ``/keyframe_groups`` and ``/pedestrians`` (the recorder of
``zone-group launch``); the scores are :func:`zone_group_ros.evaluation.online.score_run`'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from zone_group_ros.errors import ZoneGroupError


def read_recording(record: Path, fps: float, first_frame: int, topic: str = '/pedestrian_groups'
                   ) -> tuple[list[Any], dict[int, Any], list[str]]:
    """Frames of the recorded ``topic`` (/pedestrian_groups, or /keyframe_groups) and /pedestrians, keyed by
    sequence frame number (a stamp's seconds times ``fps`` after ``first_frame``); /keyframe_groups frames are
    marked keyframes."""

    def frame_of(stamp_ns: int) -> int:
        return first_frame + int(round(stamp_ns * 1e-9 * fps))

    return read_frames(record, topic, frame_of, frame_of)


def read_frames(record: Path, topic: str, frame_of: Callable[[int], int | None],
                reference_of: Callable[[int], int | None]) -> tuple[list[Any], dict[int, Any], list[str]]:
    """The recorded ``topic`` frames (``OutputFrame``) and ``/pedestrians`` keyframes (``Frame``) by frame number,
    and the methods the messages name. ``frame_of`` numbers a header stamp (ns; None: the message is left out),
    ``reference_of`` the stamp of the keyframe whose groups a frame carries (its stamp less ``keyframe_age_sec``)."""
    from zone_group_ros.bags.reader import BagReader
    from zone_group_ros.evaluation.online import OutputFrame, OutputGroup
    from zone_group_ros.types import Box, Frame, Pedestrian

    outputs: list[OutputFrame] = []
    detections: dict[int, Frame] = {}
    methods: list[str] = []
    with BagReader(record) as reader:
        for message in reader.messages([topic, '/pedestrians']):
            msg: Any = reader.deserialize(message)
            stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            frame = frame_of(stamp)
            if frame is None:
                continue
            if message.topic == '/pedestrians':
                detections[frame] = Frame(frame, [
                    Pedestrian(int(p.id), Box(p.box.x, p.box.y, p.box.width, p.box.height), float(p.score))
                    for p in msg.pedestrians], int(msg.image_width), int(msg.image_height))
                continue
            if msg.method:
                methods.append(str(msg.method))
            age_ns = float(getattr(msg, 'keyframe_age_sec', 0.0)) * 1e9  # inf where the age is beyond a float's ns
            ref = reference_of(stamp - int(round(age_ns))) if msg.groups and math.isfinite(age_ns) else None
            outputs.append(OutputFrame(frame, bool(msg.keyframe) or topic == '/keyframe_groups', tuple(
                OutputGroup(int(g.id), tuple(int(m) for m in g.member_ids),
                            Box(g.box.x, g.box.y, g.box.width, g.box.height), int(g.zone))
                for g in msg.groups), ref))
    return outputs, detections, methods


def read_ground_tracks(record: Path) -> dict[int, list[tuple[float, float, float]]]:
    """Per group id, (stamp s, lateral m, forward m) of every valid ground point recorded on /pedestrian_groups
    (optical frame: x right, z forward; a base_footprint-style frame: -y, x)."""
    from zone_group_ros.bags.reader import BagReader

    tracks: dict[int, list[tuple[float, float, float]]] = {}
    with BagReader(record) as reader:
        for message in reader.messages(['/pedestrian_groups']):
            msg: Any = reader.deserialize(message)
            optical = not msg.ground_frame_id or msg.ground_frame_id == msg.header.frame_id
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            for g in msg.groups:
                if g.ground.valid:
                    p = g.ground.position
                    lateral, forward = (p.x, p.z) if optical else (-p.y, p.x)
                    tracks.setdefault(int(g.id), []).append((t, float(lateral), float(forward)))
    return tracks


def summarise(seq: Any, labels: dict[int, dict[int, int]], record: Path, stats: dict[str, Any], out: Path, *,
              seed: int, detector: str, method: str | None, horizon_ratio: float = 0.5,
              camera_height: float = 1.5, camera_pitch_deg: float = 0.0) -> dict[str, Any]:
    """Score the recording, write the video, contact sheet and bird's-eye plot into ``out``, return the summary.

    ``seed``, ``detector`` and ``method`` (the one asked for; the recording's own wins) are recorded in it.
    ``horizon_ratio`` (the far filter's) and the camera's mounting place the true pedestrians for the
    ``end_to_end.kept`` and ``end_to_end.within_20m`` blocks (the latter only with the sequence's calib.txt).
    """
    from zone_group_ros.evaluation.online import score_run
    from zone_group_ros.evaluation.velocity import velocity_summary

    outputs, detections, methods = read_recording(record, seq.frame_rate, seq.first_frame)
    scores = score_run(outputs, detections, seq.boxes, labels)
    # The grouping on keyframes is scored on /keyframe_groups: under a latency budget the tracker publishes a
    # keyframe before its groups arrive and folds them in later, so few /pedestrian_groups carry keyframe=true.
    keyframe_outputs, _, _ = read_recording(record, seq.frame_rate, seq.first_frame, '/keyframe_groups')
    keyframe_scores = score_run(keyframe_outputs, detections, seq.boxes, labels)
    ev = keyframe_scores.keyframe_evaluation
    per_frame = [len(o.groups) for o in outputs]
    frames_with_output = {o.frame for o in outputs}
    write_video(seq, outputs, out)
    tracks = read_ground_tracks(record)
    from zone_group_ros.evaluation.plots import birds_eye

    birds_eye(out / 'birds_eye.png', tracks, f'groups on the ground ({sum(map(len, tracks.values()))} positions)')
    truth_groups = [len(set(v.values())) for v in labels.values()]

    def nan_none(x: float) -> float | None:
        return None if math.isnan(x) else round(x, 4)

    tracker_diag = (stats.get('diagnostics') or {}).get('tracker_node: tracking', {})

    def diag_count(key: str) -> int | None:
        value = tracker_diag.get(key)
        return int(value) if value is not None and value.isdigit() else None

    return {
        'scene': {'frames': seq.length, 'size': [seq.width, seq.height], 'fps': seq.frame_rate, 'seed': seed,
                  'pedestrian_boxes': sum(len(f.pedestrians) for f in seq.boxes.values()),
                  'true_groups_per_frame': round(sum(truth_groups) / max(1, len(truth_groups)), 2)},
        'detector': detector,
        'method': methods[0] if methods else method,
        'published_frames': len(outputs),
        # images the tracker counted as skipped (overload, undecodable), from its last /diagnostics; None if unseen
        'skipped_frames': diag_count('skipped_frames'),
        'coasted_frames': diag_count('coasted_frames'),
        'distinct_frames': len(frames_with_output),
        'keyframes': len(detections),
        'detections_per_keyframe': round(sum(len(d.pedestrians) for d in detections.values()) / max(1, len(detections)), 2),
        'groups_per_frame': round(sum(per_frame) / max(1, len(per_frame)), 2),
        'keyframe_ari': nan_none(ev.mean_ari),
        'keyframe_f1_2_3': nan_none(ev.f1_two_thirds.f1),
        'keyframe_f1_1': nan_none(ev.f1_one.f1),
        'pedestrians_compared': ev.pedestrians,
        'end_to_end': {**_end_to_end_summary(keyframe_scores.end_to_end, nan_none),
                       **{name: _end_to_end_summary(e2e, nan_none) for name, e2e in _subset_end_to_end(
                           keyframe_outputs, detections, seq, labels, horizon_ratio,
                           camera_height, camera_pitch_deg).items()}},
        'group_id_switches': scores.id_switches,
        'true_group_frames_covered': scores.true_group_frames,
        'keyframe_box_iou': nan_none(keyframe_scores.keyframe_box_iou),
        'tracked_box_iou': nan_none(scores.tracked_box_iou),
        'latency': {k: stats.get(k) for k in ('detector', 'grouping', 'tracker')},
        'output_fps': stats.get('output_fps'),
        'ground_points': sum(len(v) for v in tracks.values()),
        # /pedestrian_groups frames flagged keyframe against keyframes whose groups the tracker applied
        'keyframe_flagged_frames': sum(1 for o in outputs if o.keyframe),
        'keyframes_applied': diag_count('keyframes_applied'),
        'velocity': velocity_summary(seq, labels, record),
    }


def _subset_end_to_end(keyframe_outputs: list[Any], detections: dict[int, Any], seq: Any,
                       labels: dict[int, dict[int, int]], horizon_ratio: float, camera_height: float,
                       camera_pitch_deg: float) -> dict[str, Any]:
    """End-to-end scores over :data:`~zone_group_ros.evaluation.sequence.SUBSETS` of the keyframes' pedestrians
    (the prediction built as :func:`~zone_group_ros.evaluation.online.score_run` builds it; a false detection
    belongs to a subset by its own box)."""
    from dataclasses import replace

    from zone_group_ros.evaluation.metrics import end_to_end
    from zone_group_ros.evaluation.online import member_to_truth_ids
    from zone_group_ros.evaluation.sequence import sequence_camera, subset_ids

    id_map = member_to_truth_ids(detections, seq.boxes)
    pred_all = {o.frame: {id_map[o.frame].get(m, -1_000_000 - m): g.id for g in o.groups for m in g.member_ids}
                for o in keyframe_outputs if o.keyframe and o.frame in id_map}
    camera = sequence_camera(seq.calib_path, camera_height, camera_pitch_deg, seq.width, seq.height)
    keep: dict[str, dict[int, set[int]]] = {}
    for frame_no, matched in id_map.items():
        truth = seq.boxes.get(frame_no)
        false = [replace(p, id=-1_000_000 - p.id) for p in detections[frame_no].pedestrians if p.id not in matched]
        people = list(truth.pedestrians if truth else []) + false
        for name, ids in subset_ids(people, seq.height, horizon_ratio, camera).items():
            keep.setdefault(name, {})[frame_no] = ids
    keyframe_truth = {f: labels[f] for f in id_map if f in labels}
    return {name: end_to_end(pred_all, keyframe_truth, keep=ids) for name, ids in keep.items()}


def _end_to_end_summary(e2e: Any, nan_none: Any) -> dict[str, Any]:
    """Pedestrian recall and group precision / recall / F1 against all true groups of the keyframes."""
    from zone_group_ros.evaluation.sequence import E2E_NAMES

    out: dict[str, Any] = {'true_pedestrians': e2e.true_pedestrians, 'found_pedestrians': e2e.found_pedestrians,
                           'pedestrian_recall': nan_none(e2e.pedestrian_recall)}
    for score, name in zip(e2e.scores.values(), E2E_NAMES):
        out[name] = {'precision': nan_none(score.precision), 'recall': nan_none(score.recall),
                     'f1': nan_none(score.f1), 'matched': score.true_positives, 'predicted': score.predicted,
                     'true': score.truth}
    return out


def write_video(seq: Any, outputs: list[Any], out: Path, sheet_tiles: int = 8) -> None:
    """demo.mp4 with the published groups drawn on every frame, and an 8-frame contact sheet."""
    import cv2
    import numpy as np

    from zone_group_ros.sensors.images import read_bgr
    from zone_group_ros.tracking.draw import draw_groups
    from zone_group_ros.types import Group

    by_frame = {o.frame: o for o in outputs}
    writer = cv2.VideoWriter(str(out / 'demo.mp4'), cv2.VideoWriter.fourcc(*'mp4v'), seq.frame_rate,
                             (seq.width, seq.height))
    if not writer.isOpened():
        raise ZoneGroupError('OpenCV cannot write MP4 (mp4v) here')
    picks = set(np.linspace(seq.first_frame, seq.first_frame + seq.length - 1, sheet_tiles).round().astype(int))
    tiles = []
    try:
        for frame_no, path in sorted(seq.images.items()):
            image = read_bgr(path)
            if image is None:
                raise ZoneGroupError(f'cannot read image {path}')
            o = by_frame.get(frame_no)
            groups = [Group(g.id, g.box, g.member_ids, g.zone) for g in o.groups] if o else []
            kind = 'keyframe' if o and o.keyframe else ('tracked' if o else 'no output')
            drawn = draw_groups(image, groups, horizon_ratio=0.5, caption=f'frame {frame_no}  {kind}')
            writer.write(drawn)
            if frame_no in picks:
                tiles.append(cv2.resize(drawn, (seq.width // 2, seq.height // 2), interpolation=cv2.INTER_AREA))
    finally:
        writer.release()
    if tiles:
        while len(tiles) % 2:
            tiles.append(np.zeros_like(tiles[0]))
        rows = [np.hstack(tiles[i:i + 2]) for i in range(0, len(tiles), 2)]
        cv2.imwrite(str(out / 'contact_sheet.png'), np.vstack(rows))


def _or_dash(value: Any) -> str:
    return '-' if value is None else str(value)


def format_summary(s: dict[str, Any]) -> str:
    """The printed table."""
    lat = s['latency']
    e2e = s['end_to_end']

    def ms(stage: str) -> str:
        v = lat.get(stage) or {}
        return f'{v["median_ms"]:.1f} / {v["p95_ms"]:.1f}' if 'median_ms' in v else '-'

    rows = [
        ('frames (scene / published / skipped)',
         f'{s["scene"]["frames"]} / {s["published_frames"]} / {_or_dash(s.get("skipped_frames"))}'),
        ('frames coasted under overload', _or_dash(s.get('coasted_frames'))),
        ('pedestrian boxes (truth)', s['scene']['pedestrian_boxes']),
        ('keyframes, detections per keyframe', f'{s["keyframes"]}, {s["detections_per_keyframe"]}'),
        ('groups per frame (published / truth)', f'{s["groups_per_frame"]} / {s["scene"]["true_groups_per_frame"]}'),
        (f'ARI on keyframes, detected pedestrians only ({s["method"]}, {s["detector"]})', s['keyframe_ari']),
        ('F1@2/3, F1@1 on keyframes, detected pedestrians only', f'{s["keyframe_f1_2_3"]}, {s["keyframe_f1_1"]}'),
        ('pedestrian recall on keyframes (found / true)',
         f'{e2e["pedestrian_recall"]} ({e2e["found_pedestrians"]} / {e2e["true_pedestrians"]})'),
        ('end to end, all true groups: F1 half, 2/3, exact',
         ', '.join(f'{e2e[n]["f1"]}' for n in ('half', '2_3', '1'))),
        ('   precision / recall at 2/3', f'{e2e["2_3"]["precision"]} / {e2e["2_3"]["recall"]}'),
        *((f'   {name}: pedestrian recall; F1 half, 2/3, exact',
           f'{e2e[name]["pedestrian_recall"]}; ' + ', '.join(f'{e2e[name][n]["f1"]}' for n in ('half', '2_3', '1')))
          for name in ('kept', 'within_20m') if name in e2e),
        ('group id switches', f'{s["group_id_switches"]} in {s["true_group_frames_covered"]} group-frames'),
        ('group box IoU (keyframes / tracked)', f'{s["keyframe_box_iou"]} / {s["tracked_box_iou"]}'),
        ('latency ms median / p95: detector', ms('detector')),
        ('                         grouping', ms('grouping')),
        ('                         image -> /pedestrian_groups', ms('tracker')),
        ('output fps', s['output_fps']),
        ('group ground positions (birds_eye.png)', s.get('ground_points', 0)),
        ('keyframe-flagged frames / keyframes applied',
         f'{_or_dash(s.get("keyframe_flagged_frames"))} / {_or_dash(s.get("keyframes_applied"))}'),
        ('ground velocity: max valid m/s, within 0.5 m/s, valid',
         ', '.join(_or_dash((s.get('velocity') or {}).get(k)) for k in ('max_valid_mps', 'frac_within_0_5_mps',
                                                                          'frac_valid'))),
        ('   median error m/s across / along the line of sight',
         ' / '.join(_or_dash((s.get('velocity') or {}).get(f'median_error_{k}_mps')) for k in ('lateral', 'range'))),
    ]
    width = max(len(k) for k, _ in rows)
    return '\n'.join(f'{k:<{width}}  {v}' for k, v in rows)
