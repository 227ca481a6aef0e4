"""Tests of ``zone-group detect`` (zone_group_ros.cli.detect) on a tiny MOT-layout sequence written to tmp_path."""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import pytest
from test_detection import rendered_people

from zone_group_ros.cli.main import main


def write_sequence(root: Path, frames: int = 2) -> Path:
    image, boxes = rendered_people()
    seq = root / 'SEQ-01'
    (seq / 'img1').mkdir(parents=True)
    (seq / 'gt').mkdir()
    (seq / 'seqinfo.ini').write_text('[Sequence]\nname=SEQ-01\nimDir=img1\nframeRate=10\n'
                                     f'seqLength={frames}\nimWidth=960\nimHeight=540\nimExt=.jpg\n')
    rows = []
    for n in range(1, frames + 1):
        cv2.imwrite(str(seq / 'img1' / f'{n:06d}.jpg'), image, [cv2.IMWRITE_JPEG_QUALITY, 95])
        rows += [f'{n},{k + 1},{b.x},{b.y},{b.w},{b.h},1,1,1.0' for k, b in enumerate(boxes)]
        rows.append(f'{n},9,600,100,40,100,1,7,1.0')  # a static person: detections on it are ignored
    (seq / 'gt' / 'gt.txt').write_text('\n'.join(rows) + '\n')
    return seq


def test_detect_on_a_sequence_prints_recall_and_precision(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    seq = write_sequence(tmp_path)
    assert main(['detect', '--backend', 'hog', '--size', '480x270', str(seq)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2
    assert re.match(r'^SEQ-01 +hog@1.05 +480x270 +frames +2 +ms/frame mean +\d+\.\d median +\d+\.\d +dets/frame +\d+\.\d '
                    r'+recall 1\.000 +precision \d\.\d{3}$', out[0]), out[0]
    assert re.match(r'^total: frames 2 +ms/frame mean \d+\.\d median \d+\.\d +tp 6 fp \d+ fn 0 ignored \d+ +'
                    r'recall 1\.000 +precision \d\.\d{3}$', out[1]), out[1]


def test_detect_on_an_image_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image, _ = rendered_people()
    path = tmp_path / 'people.png'
    cv2.imwrite(str(path), image)
    assert main(['detect', '--backend', 'hog', '--warmup', '0', str(path)]) == 0
    out = capsys.readouterr().out.strip()
    assert re.match(rf'^{re.escape(str(path))}: 960x540 \d+\.\d ms, [3-9] detections$', out), out


def test_detect_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['detect', '--backend', 'yolo', str(tmp_path)]) == 1
    assert "unknown detector backend 'yolo' (known: fasterrcnn, hog, onnx, ssdlite)" in capsys.readouterr().err
    missing = tmp_path / 'nope.jpg'
    assert main(['detect', '--backend', 'hog', str(missing)]) == 1
    assert f'{missing}: cannot read image' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(['detect', '--size', '960by540', str(missing)])
    assert "size must look like 960x540, got '960by540'" in capsys.readouterr().err
