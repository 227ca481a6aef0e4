"""Measure where the person sits in OpenCV's HOG people windows on MOT17 (the HOG shrink factors of detection.py).

Runs HOG (no shrink, scale 1.05) on 4 frames of each of 5 MOT17 sequences at 960x540 and matches each window to a
ground-truth person (>= 70 % visible) that lies at least 80 % inside it and is 0.5-1.1 window heights tall; prints
the median fractions of the window's width/height that lie left, right, above and below the person.

    .venv/bin/python tools/measure_hog_shrink.py [../shared/data/mot17]
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from zone_group_ros.datasets.mot import read_mot_boxes

SEQUENCES = ['MOT17-09-FRCNN', 'MOT17-04-FRCNN', 'MOT17-02-FRCNN', 'MOT17-11-FRCNN', 'MOT17-05-FRCNN']


def main() -> int:
    """Measure and print; returns the exit code."""
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / '..' / 'shared' / 'data' / 'mot17'
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(np.asarray(cv2.HOGDescriptor.getDefaultPeopleDetector(), dtype=np.float32))
    rows = []
    for seq in SEQUENCES:
        seq_dir = root / seq
        gt = read_mot_boxes(seq_dir / 'gt' / 'gt.txt')
        images = sorted((seq_dir / 'img1').glob('*.jpg'))
        for path in images[::max(1, len(images) // 4)][:4]:
            image = cv2.imread(str(path))
            if image is None:
                print(f'cannot read {path}', file=sys.stderr)
                return 1
            s = 960 / image.shape[1]
            small = cv2.resize(image, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
            rects, _ = hog.detectMultiScale(small, winStride=(8, 8), padding=(8, 8), scale=1.05)
            people = [p.box for p in gt[int(path.stem)].pedestrians if p.visibility >= 0.7]
            for x, y, w, h in np.asarray(rects, dtype=np.float64).reshape(-1, 4) / s:
                best, match = 0.0, None
                for b in people:
                    inter = (max(0.0, min(x + w, b.x2) - max(x, b.x)) * max(0.0, min(y + h, b.y2) - max(y, b.y)))
                    if inter / (b.w * b.h) > 0.8 and 0.5 * h < b.h < 1.1 * h and inter / (w * h) > best:
                        best, match = inter / (w * h), b
                if match is not None:
                    rows.append(((match.x - x) / w, (x + w - match.x2) / w, (match.y - y) / h, (y + h - match.y2) / h))
    a = np.array(rows)
    left, right, top, bottom = np.median(a, axis=0)
    print(f'{len(a)} windows matched; median cut left {left:.3f} right {right:.3f} top {top:.3f} bottom {bottom:.3f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
