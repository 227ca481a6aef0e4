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
                    r'+recall 1\.000 +precision \d\.\d{3} +kept: recall 1\.000 precision \d\.\d{3}$', out[0]), out[0]
    assert re.match(r'^total: frames 2 +ms/frame mean \d+\.\d median \d+\.\d +tp 6 fp \d+ fn 0 ignored \d+ +'
                    r'recall 1\.000 +precision \d\.\d{3} +kept \(feet below 0\.5 x height\): tp 6 fp \d+ fn 0 +'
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
    assert "unknown detector backend 'yolo' (known: fasterrcnn, hog, onnx, ssdlite, zone_hog)" in capsys.readouterr().err
    missing = tmp_path / 'nope.jpg'
    assert main(['detect', '--backend', 'hog', str(missing)]) == 1
    assert f'{missing}: cannot read image' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(['detect', '--size', '960by540', str(missing)])
    assert "size must look like 960x540, got '960by540'" in capsys.readouterr().err


# --------------------------------------------------------------------------------- --out (MOT det format)

def _onnx_model(tmp_path: Path) -> Path:
    from yolo_onnx_models import constant_model, end2end_output

    # 960x540 into 640x640: gain 2/3, 140 px bars; model box (100, 160)-(200, 260) is (150, 30)-(300, 180)
    return constant_model(tmp_path / 'm.onnx', end2end_output([(100, 160, 200, 260, 0.8, 0)]))


@pytest.mark.parametrize('size', [None, '480x270'])
def test_detect_out_writes_mot_det_rows_in_stored_pixels(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         size: str | None) -> None:
    from zone_group_ros.datasets.mot import read_mot_boxes

    seq = write_sequence(tmp_path, frames=3)
    out = tmp_path / 'dets' / 'SEQ-01.txt'
    args = ['detect', '--backend', 'onnx', '--weights-path', str(_onnx_model(tmp_path)), '--out', str(out), str(seq)]
    assert main(args + (['--size', size] if size else [])) == 0
    assert f'wrote 3 detections to {out}' in capsys.readouterr().out
    lines = out.read_text().splitlines()
    assert lines == [f'{n},-1,150.00,30.00,150.00,150.00,0.8,-1,-1,-1' for n in (1, 2, 3)]
    frames = read_mot_boxes(out)  # and it reads back as a det file (zone-group convert --detections)
    assert sorted(frames) == [1, 2, 3] and frames[2].pedestrians[0].score == pytest.approx(0.8)


def test_detect_out_for_images_and_several_sequences(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image, _ = rendered_people()
    model = str(_onnx_model(tmp_path))
    numbered = [tmp_path / '000003.png', tmp_path / '000007.png']
    named = [tmp_path / 'b.png', tmp_path / 'a.png']
    for path in numbered + named:
        cv2.imwrite(str(path), image)
    base = ['detect', '--backend', 'onnx', '--weights-path', model, '--warmup', '0']
    assert main(base + ['--out', str(tmp_path / 'n.txt')] + [str(p) for p in numbered]) == 0
    assert [line.split(',')[0] for line in (tmp_path / 'n.txt').read_text().splitlines()] == ['3', '7']
    assert main(base + ['--out', str(tmp_path / 'a.txt'), '--size', '480x270'] + [str(p) for p in named]) == 0
    assert (tmp_path / 'a.txt').read_text().splitlines() == [
        f'{n},-1,150.00,30.00,150.00,150.00,0.8,-1,-1,-1' for n in (1, 2)]
    one, two = write_sequence(tmp_path / 's1'), write_sequence(tmp_path / 's2')
    (two / 'seqinfo.ini').write_text((two / 'seqinfo.ini').read_text().replace('name=SEQ-01', 'name=SEQ-02'))
    assert main(base + ['--out', str(tmp_path / 'res'), str(one), str(two)]) == 0
    assert sorted(p.name for p in (tmp_path / 'res').iterdir()) == ['SEQ-01.txt', 'SEQ-02.txt']
    capsys.readouterr()
    assert main(base + ['--out', str(tmp_path / 'x.txt'), str(one), str(numbered[0])]) == 1
    assert '--out takes sequences or image files, not both' in capsys.readouterr().err
    assert main(base + ['--out', str(tmp_path / 'n.txt'), str(one), str(two)]) == 1
    assert 'must be a folder with several sequences' in capsys.readouterr().err
