"""The default ssdlite backend on the real MOT17 frames of ../shared/data/mot17, against the ground truth.

Counted: class 1 pedestrians with the consider flag, at IoU 0.5 (one-to-one optimal matching); detections on
static people, people on vehicles, distractors and reflections are ignored. The floors are the figures measured
on the 39 frames shipped in ../shared/data (score threshold 0.3): full frame recall 0.103, precision 0.712;
frame + 2x2 tiles recall 0.219, precision 0.704. SSDLite at 300x300 misses the many small people of MOT17; the
test guards against regressions (resize, colour order, box order), it does not claim a good detector.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest
from conftest import shared_data

from zone_group_ros.datasets.mot import open_mot_sequence
from zone_group_ros.detection.factory import make_detector
from zone_group_ros.evaluation.detection import (
    DetectionRun,
    evaluate_detector,
    mot_truth_and_ignore,
)


def mot17_samples() -> list[tuple]:
    root = shared_data('mot17')
    sequences = sorted(p for p in Path(root).glob('MOT17-*') if (p / 'img1').is_dir())
    if not sequences:
        pytest.skip(f'no MOT17 sequences with images under {root}')
    samples = []
    for seq_dir in sequences:
        seq = open_mot_sequence(seq_dir)
        for n in sorted(seq.images):
            frame = seq.boxes.get(n)
            truth, ignore = mot_truth_and_ignore(frame.pedestrians if frame else [])
            samples.append((cv2.imread(str(seq.images[n])), truth, ignore))
    return samples


@pytest.fixture(scope='module')
def samples() -> list[tuple]:
    return mot17_samples()


def report(name: str, run: DetectionRun) -> None:
    c = run.counts
    print(f'\n{name}: {run.frames} frames, tp {c.tp} fp {c.fp} fn {c.fn} ignored {c.ignored}, '
          f'recall {c.recall:.3f} precision {c.precision:.3f}, {run.mean_ms:.1f} ms/frame')


def test_ssdlite_full_frame_on_mot17(samples: list[tuple]) -> None:
    run = evaluate_detector(make_detector('ssdlite'), samples)
    report('ssdlite full frame', run)
    assert run.frames == len(samples)
    assert run.counts.recall >= 0.09
    assert run.counts.precision >= 0.65


def test_ssdlite_tiled_on_mot17(samples: list[tuple]) -> None:
    run = evaluate_detector(make_detector('ssdlite', tiling=True), samples)
    report('ssdlite frame + 2x2 tiles', run)
    assert run.counts.recall >= 0.20
    assert run.counts.precision >= 0.65

