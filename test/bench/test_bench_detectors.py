"""``zone-group bench detectors`` (zone_group_ros.bench.detectors) and the YOLO11n-shaped stand-in model."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
from yolo_onnx_models import constant_model, yolov8_output

from zone_group_ros.cli.bench import BENCHES
from zone_group_ros.cli.main import main

ROW = re.compile(r'^onnx +cpu +(\d+x\d+) +1 +(\d+\.\d) +(\d+\.\d) +(\d+\.\d) +(\d+\.\d)$')


def test_bench_detectors_prints_one_row_per_size_and_device(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert BENCHES['detectors'][0] == 'zone_group_ros.bench.detectors'
    model = constant_model(tmp_path / 'm.onnx', yolov8_output([(320, 320, 100, 200, {0: 0.9})], 80, 8400))
    args = ['bench', 'detectors', '--backends', 'onnx', '--onnx', str(model), '--frames', '1', '--warmup', '0',
            '--sizes', '96x54,192x108']
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f'bench detectors: onnxruntime {ort.__version__}')
    rows = [ROW.match(line) for line in out if line.startswith('onnx ')]
    assert [m.group(1) for m in rows if m] == ['96x54', '192x108'], out
    if 'CUDAExecutionProvider' not in ort.get_available_providers():
        assert main(args + ['--device', 'cuda']) == 1  # the GPU row says why it cannot run
        out = capsys.readouterr().out
        assert "onnx        cuda       n/a: device 'cuda' needs onnxruntime's CUDAExecutionProvider" in out
    assert main(['bench', 'detectors', '--backends', 'yolo']) == 1
    assert 'bench detectors times fasterrcnn, onnx, hog, zone_hog, not yolo' in capsys.readouterr().err


def test_standin_has_yolo11n_shapes_and_cost(tmp_path: Path) -> None:
    pytest.importorskip('torch')
    from zone_group_ros.bench.yolo_standin import export_standin
    from zone_group_ros.detection.onnx_yolo import OnnxYoloDetector

    path, gflops = export_standin(tmp_path / 's.onnx')
    assert 6.0 < gflops < 7.0  # YOLO11n: 6.5
    det = OnnxYoloDetector(weights_path=path, classes=())
    assert (det.layout, det.num_classes, det.input_w, det.input_h) == ('yolov8', 80, 640, 640)
    out = det.infer(det.preprocess(np.zeros((540, 960, 3), np.uint8))[0])
    assert out.shape == (1, 84, 8400)
    assert (out[0, 4:] >= 0).all() and (out[0, 4:] <= 1).all()  # sigmoid class scores
    assert np.all(out[0, 2:4] > 0)                                # DFL-decoded sizes
