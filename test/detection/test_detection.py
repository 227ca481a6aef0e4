"""Tests of zone_group_ros.detection.base: helpers, the three backends, the factory and its errors."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import shared_data

from zone_group_ros.datasets.synth_render import draw_person
from zone_group_ros.datasets.synth_scene import WIDTH_RATIO, Look, PersonState
from zone_group_ros.detection import fasterrcnn
from zone_group_ros.detection.base import (
    BACKENDS,
    DEFAULT_SCORE_THRESHOLDS,
    Detector,
    check_image,
    nms,
    tile_windows,
    to_pedestrians,
    touches_inner_edge,
)
from zone_group_ros.detection.factory import backend_parameters, make_detector
from zone_group_ros.detection.hog import HOGDetector, shrink_box
from zone_group_ros.detection.ssdlite import SSDLiteDetector, default_ssdlite_model
from zone_group_ros.errors import ConfigError, DetectorError
from zone_group_ros.evaluation.detection import (
    DetectionCounts,
    evaluate_detector,
    match_detections,
    mot_truth_and_ignore,
)
from zone_group_ros.types import Box

MOT17_09 = 'MOT17-09-FRCNN'


def rendered_people() -> tuple[np.ndarray, list[Box]]:
    """A 960x540 street-like image with three drawn walkers 260-320 px tall, and their boxes."""
    img = np.full((540, 960, 3), 150, np.uint8)
    img[300:] = (110, 120, 120)
    boxes = []
    for i, (x, h, side_view) in enumerate([(150, 300, False), (450, 260, True), (700, 320, False)]):
        box = Box(x, 480 - h, h * WIDTH_RATIO, h)
        look = Look(skin=(140, 170, 210), hair=(30, 30, 40), shirt=(40 + 60 * i, 60, 160), pants=(60, 50, 40),
                    shoes=(20, 20, 20), phase0=0.3 * i, build=1.0)
        draw_person(img, PersonState(i, 0, 0.0, 5.0, 1.7, side_view, 1, 0.5 * i, look, box, box, 1.0))
        boxes.append(box)
    return img, boxes


def mot_frame(index: int = 1) -> tuple[np.ndarray, list[Box]]:
    """A real MOT17-09 frame and its ground-truth people at least 50 % visible (skips when the data is absent)."""
    from zone_group_ros.datasets.mot import read_mot_boxes

    seq = shared_data('mot17', MOT17_09)
    image = cv2.imread(str(seq / 'img1' / f'{index:06d}.jpg'))
    gt = read_mot_boxes(seq / 'gt' / 'gt.txt')[index]
    return image, [p.box for p in gt.pedestrians if p.visibility >= 0.5]


# --------------------------------------------------------------------------------------------------- helpers

def test_backends() -> None:
    assert BACKENDS == ('fasterrcnn', 'hog', 'onnx', 'ssdlite', 'zone_hog')
    assert DEFAULT_SCORE_THRESHOLDS == {'ssdlite': 0.3, 'hog': 0.3, 'fasterrcnn': 0.5, 'onnx': 0.25, 'zone_hog': 0.3}


def test_nms_keeps_best_of_overlapping() -> None:
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [50, 50, 60, 60], [0, 0, 10, 9]], dtype=np.float64)
    scores = np.array([0.5, 0.9, 0.3, 0.4])
    assert nms(boxes, scores, 0.5).tolist() == [1, 2]
    assert nms(boxes, scores, 0.95).tolist() == [1, 0, 3, 2]
    assert nms(np.zeros((0, 4)), np.zeros(0), 0.5).tolist() == []


def test_nms_negative_scores_keep_order() -> None:
    boxes = np.array([[0, 0, 10, 10], [30, 0, 40, 10]], dtype=np.float64)
    assert nms(boxes, np.array([-0.5, -0.2]), 0.5).tolist() == [1, 0]


def test_tile_windows_exact() -> None:
    assert tile_windows(100, 60, (2, 2), 0.25) == [(0, 0, 57, 34), (43, 0, 100, 34), (0, 26, 57, 60),
                                                   (43, 26, 100, 60)]
    assert tile_windows(1920, 1080, (3, 1), 0.0) == [(0, 0, 640, 1080), (640, 0, 1280, 1080), (1280, 0, 1920, 1080)]


def test_tile_windows_errors() -> None:
    with pytest.raises(ConfigError, match=r'^tile grid must be at least 1x1, got 0x2$'):
        tile_windows(100, 100, (0, 2))
    with pytest.raises(ConfigError, match=r'^tile_overlap must be in \[0, 1\), got 1.0$'):
        tile_windows(100, 100, (2, 2), 1.0)


def test_touches_inner_edge() -> None:
    window = (43, 0, 100, 34)  # top-right tile of a 100x60 image: its left and bottom edges are inner edges
    boxes = np.array([[43.5, 5, 60, 20], [60, 5, 99.9, 20], [60, 10, 80, 33.5], [60, 0, 80, 20]], dtype=np.float64)
    assert touches_inner_edge(boxes, window, 100, 60, margin=1.0).tolist() == [True, False, True, False]


def test_to_pedestrians_filters_sorts_clips_and_numbers() -> None:
    boxes = np.array([[-5, 10, 20, 50], [0, 0, 10, 10], [30, 30, 30, 40], [5, 5, 15, 15], [40, 40, 120, 90]],
                     dtype=np.float64)
    scores = np.array([0.6, 0.2, 0.9, 0.8, 0.7])
    names = ['person', 'person', 'person', 'car', 'person']
    peds = to_pedestrians(boxes, scores, names, 100, 80, 0.3, ('person',), 10)
    # 0.9 is empty (w = 0), 0.8 is a car, 0.2 is below the threshold
    assert [(p.id, p.box, p.score) for p in peds] == [(0, Box(40.0, 40.0, 60.0, 40.0), 0.7),
                                                      (1, Box(0.0, 10.0, 20.0, 40.0), 0.6)]
    everything = to_pedestrians(boxes, scores, names, 100, 80, 0.0, (), 2)
    assert [(p.id, p.class_name, p.score) for p in everything] == [(0, 'car', 0.8), (1, 'person', 0.7)]


def test_shrink_box_exact() -> None:
    assert shrink_box(100.0, 200.0, 64.0, 128.0) == pytest.approx((114.08, 216.0, 35.84, 94.08))
    assert shrink_box(0.0, 0.0, 64.0, 128.0, 0.25, 0.125, 0.125) == (16.0, 16.0, 32.0, 96.0)


def test_check_image() -> None:
    assert check_image(np.zeros((4, 6, 3), np.uint8)) == (6, 4)
    with pytest.raises(DetectorError, match=r'^expected an \(H, W, 3\) uint8 BGR image, got shape \(4, 6\) '
                                            r'dtype uint8$'):
        check_image(np.zeros((4, 6), np.uint8))
    with pytest.raises(DetectorError, match=r'got shape \(4, 6, 3\) dtype float32$'):
        check_image(np.zeros((4, 6, 3), np.float32))


# --------------------------------------------------------------------------------------------------- factory

def test_make_detector_unknown_backend() -> None:
    with pytest.raises(ConfigError, match=r"^unknown detector backend 'yolo' \(known: fasterrcnn, hog, onnx, ssdlite, zone_hog\)$"):
        make_detector('yolo')


def test_make_detector_unknown_parameter() -> None:
    with pytest.raises(ConfigError, match=r"^detector backend 'hog' does not take device, tiling \(it takes: "
                                          r'score_threshold, classes, max_detections, '):
        make_detector('hog', tiling=True, device='cpu')


def test_make_detector_default_threshold() -> None:
    hog = make_detector('hog', score_threshold=None)
    assert isinstance(hog, HOGDetector) and isinstance(hog, Detector)
    assert hog.score_threshold == 0.3
    assert 'tiling' in backend_parameters('ssdlite')


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'score_threshold': float('nan')}, r'^score_threshold must be finite, got nan$'),
    ({'max_detections': 0}, r'^max_detections must be an integer >= 1, got 0$'),
    ({'classes': 'person'}, r"^classes must be a list of class names, got the string 'person'$"),
    ({'scale': 1.0}, r'^scale must be > 1, got 1.0$'),
    ({'upscale': 0.0}, r'^upscale must be > 0, got 0.0$'),
    ({'nms_iou': 0.0}, r'^nms_iou must be in \(0, 1\], got 0.0$'),
    ({'shrink_side': 0.5}, r'^need 0 <= shrink_side < 0.5 and shrink_top, shrink_bottom >= 0 with '
                           r'shrink_top \+ shrink_bottom < 1, got 0.5, 0.125, 0.14$'),
])
def test_hog_parameter_errors(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        make_detector('hog', **kwargs)


# --------------------------------------------------------------------------------------------------- HOG

def test_hog_finds_rendered_walkers() -> None:
    image, truth = rendered_people()
    peds = make_detector('hog').detect(image)
    assert [p.id for p in peds] == list(range(len(peds)))
    assert [p.score for p in peds] == sorted((p.score for p in peds), reverse=True)
    matched = [max(p.box.iou(t) for t in truth) for p in peds]
    # the three walkers are the three best detections, each at IoU >= 0.7 with its drawn box
    assert len(peds) >= 3 and min(matched[:3]) >= 0.7
    feet = sorted(p.box.y2 for p in peds[:3])
    assert feet == pytest.approx([480.0, 480.0, 480.0], abs=20.0)


def test_hog_shrink_moves_the_foot_line() -> None:
    image, _ = rendered_people()
    padded = make_detector('hog', shrink_side=0.0, shrink_top=0.0, shrink_bottom=0.0).detect(image)
    shrunk = make_detector('hog').detect(image)
    assert len(padded) == len(shrunk)
    for a, b in zip(padded, shrunk):
        assert b.box.h == pytest.approx(a.box.h * 0.735)
        assert b.box.w == pytest.approx(a.box.w * 0.56)
        assert b.box.y2 == pytest.approx(a.box.y2 - 0.14 * a.box.h)


def test_hog_small_or_blank_image() -> None:
    hog = make_detector('hog')
    assert hog.detect(np.zeros((100, 50, 3), np.uint8)) == []
    assert hog.detect(np.full((240, 320, 3), 128, np.uint8)) == []


def test_hog_class_filter_and_max() -> None:
    image, _ = rendered_people()
    assert make_detector('hog', classes=('car',)).detect(image) == []
    assert len(make_detector('hog', max_detections=2).detect(image)) == 2


# --------------------------------------------------------------------------------------------------- SSDLite

def test_ssdlite_model_is_shipped() -> None:
    path = default_ssdlite_model()
    assert path.name == 'ssdlite_mobilenet_v2_person.onnx'
    assert path.is_file() and path.stat().st_size == 12300665
    assert (path.parent / 'LICENSE-ssdlite').is_file()


def test_ssdlite_missing_model(tmp_path: Path) -> None:
    with pytest.raises(DetectorError, match=r'^SSDLite model file .*nope\.onnx does not exist$'):
        SSDLiteDetector(model_path=tmp_path / 'nope.onnx')


def test_ssdlite_broken_model(tmp_path: Path) -> None:
    bad = tmp_path / 'bad.onnx'
    bad.write_bytes(b'not an onnx model')
    with pytest.raises(DetectorError, match=r'^cannot load SSDLite model .*bad\.onnx: '):
        SSDLiteDetector(model_path=bad)


def test_ssdlite_blank_image_finds_nothing() -> None:
    assert make_detector('ssdlite').detect(np.full((540, 960, 3), 128, np.uint8)) == []


def test_ssdlite_real_frame() -> None:
    image, truth = mot_frame(1)
    peds = make_detector('ssdlite').detect(image)
    assert peds, 'no detection on MOT17-09 frame 1'
    assert [p.id for p in peds] == list(range(len(peds)))
    assert all(p.class_name == 'person' and p.score >= 0.3 for p in peds)
    # the nearest walker (right edge, ~340 px tall) is found confidently
    assert peds[0].score > 0.7
    assert max(peds[0].box.iou(t) for t in truth) > 0.6


def test_ssdlite_tiling_finds_more_on_a_real_frame() -> None:
    image, truth = mot_frame(1)
    plain = make_detector('ssdlite').detect(image)
    tiled = make_detector('ssdlite', tiling=True).detect(image)

    def hits(peds: list) -> int:
        return sum(1 for t in truth if any(t.iou(p.box) >= 0.5 for p in peds))

    assert hits(tiled) > hits(plain)
    for i, a in enumerate(tiled):  # merged by NMS: no two kept boxes overlap more than nms_iou
        assert all(a.box.iou(b.box) <= 0.5 for b in tiled[i + 1:])


def test_ssdlite_tile_merge(monkeypatch: pytest.MonkeyPatch) -> None:
    """Full frame + 2x2 tiles of a 200x100 image; the model's outputs are made up per window."""
    det = SSDLiteDetector(tiling=True, tile_grid=(2, 2), tile_overlap=0.5)
    windows = [(0, 0, 200, 100)] + tile_windows(200, 100, (2, 2), 0.5)
    assert windows[1:] == [(0, 0, 133, 67), (67, 0, 200, 67), (0, 33, 133, 100), (67, 33, 200, 100)]

    def window_box(k: int, x1: float, y1: float, x2: float, y2: float) -> list[float]:
        """An image-pixel box as the normalised y1, x1, y2, x2 the model outputs for window k."""
        wx0, wy0, wx1, wy1 = windows[k]
        w, h = wx1 - wx0, wy1 - wy0
        return [(y1 - wy0) / h, (x1 - wx0) / w, (y2 - wy0) / h, (x2 - wx0) / w]

    outputs = {
        0: [(window_box(0, 10, 10, 30, 60), 0.6)],              # a person the full frame finds
        1: [(window_box(1, 11, 11, 31, 61), 0.8),               # the same person, better score: NMS keeps this
            (window_box(1, 100, 10, 133, 50), 0.9)],            # cut by the tile's inner right edge: dropped
        2: [(window_box(2, 150, 5, 170, 40), 0.7)],             # a small person only this tile finds
        3: [], 4: [],
    }

    def fake_infer(crops: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        assert [c.shape[:2] for c in crops] == [(wy1 - wy0, wx1 - wx0) for wx0, wy0, wx1, wy1 in windows]
        out = []
        for k in range(len(crops)):
            rows = outputs[k]
            out.append((np.array([r[0] for r in rows], dtype=np.float64).reshape(-1, 4),
                        np.array([r[1] for r in rows], dtype=np.float64), np.ones(len(rows), dtype=np.int64)))
        return out

    monkeypatch.setattr(det, '_infer', fake_infer)
    peds = det.detect(np.zeros((100, 200, 3), np.uint8))
    assert [(p.id, p.score) for p in peds] == [(0, 0.8), (1, 0.7)]
    assert peds[0].box == pytest.approx(Box(11.0, 11.0, 20.0, 50.0))
    assert peds[1].box.x == pytest.approx(150.0) and peds[1].box.y2 == pytest.approx(40.0)


def test_ssdlite_rejects_grey_image() -> None:
    with pytest.raises(DetectorError, match=r'^expected an \(H, W, 3\) uint8 BGR image'):
        make_detector('ssdlite').detect(np.zeros((50, 50), np.uint8))


# --------------------------------------------------------------------------------------------------- Faster R-CNN

def test_fasterrcnn_missing_torch_names_the_pip_command(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, 'torch', None)  # makes `import torch` raise ImportError
    with pytest.raises(DetectorError, match=r'^the fasterrcnn backend needs torch and torchvision, which are not '
                                            r'installed \(torch\): pip install torch==2.14.1 torchvision==0.29.1$'):
        make_detector('fasterrcnn', weights_path='none')


def test_fasterrcnn_bad_device() -> None:
    with pytest.raises(ConfigError, match=r"^device must be 'cpu', 'cuda' or 'cuda:<index>', got 'gpu'$"):
        make_detector('fasterrcnn', device='gpu')


def test_fasterrcnn_cuda_unavailable() -> None:
    torch = pytest.importorskip('torch')
    if torch.cuda.is_available():
        pytest.skip('a CUDA device is present')
    with pytest.raises(DetectorError, match=r"^device 'cuda' requested but torch.cuda.is_available\(\) is False$"):
        make_detector('fasterrcnn', weights_path='none', device='cuda')


def test_fasterrcnn_missing_weights_file(tmp_path: Path) -> None:
    pytest.importorskip('torchvision')
    with pytest.raises(DetectorError, match=r'^weights file .*missing\.pth does not exist$'):
        make_detector('fasterrcnn', weights_path=str(tmp_path / 'missing.pth'))


def test_fasterrcnn_wrong_state_dict(tmp_path: Path) -> None:
    torch = pytest.importorskip('torch')
    wrong = tmp_path / 'wrong.pth'
    torch.save({'backbone.body.conv1.weight': torch.zeros(1)}, wrong)
    with pytest.raises(DetectorError, match=r'^weights file .*wrong\.pth does not fit fasterrcnn_resnet50_fpn: '
                                            r'size mismatch for backbone.body.conv1.weight: '):
        make_detector('fasterrcnn', weights_path=str(wrong))
    partial = tmp_path / 'partial.pth'
    torch.save({'not.a.key': torch.zeros(1)}, partial)
    with pytest.raises(DetectorError, match=r'^weights file .*partial\.pth does not fit fasterrcnn_resnet50_fpn: '
                                            r'\d+ missing keys, 1 unexpected keys \(first: backbone\.'):
        make_detector('fasterrcnn', weights_path=str(partial))
    garbage = tmp_path / 'garbage.pth'
    garbage.write_bytes(b'\x00' * 16)
    with pytest.raises(DetectorError, match=r'^cannot read weights file .*garbage\.pth: '):
        make_detector('fasterrcnn', weights_path=str(garbage))
    listed = tmp_path / 'list.pth'
    torch.save([1, 2], listed)
    with pytest.raises(DetectorError, match=r'^weights file .*list\.pth holds a list, not a state_dict$'):
        make_detector('fasterrcnn', weights_path=str(listed))


def test_fasterrcnn_loads_a_state_dict_and_runs_on_a_frame(tmp_path: Path) -> None:
    torch = pytest.importorskip('torch')
    from torchvision.models.detection import fasterrcnn_resnet50_fpn

    torch.manual_seed(0)
    source = fasterrcnn_resnet50_fpn(weights=None, weights_backbone=None)
    weights = tmp_path / 'frcnn.pth'
    torch.save(source.state_dict(), weights)  # ~160 MB, in tmp_path only
    det = make_detector('fasterrcnn', weights_path=str(weights), score_threshold=0.0, classes=(), min_size=320,
                        max_size=544, num_threads=0)
    assert det.name == 'fasterrcnn' and det.weights == str(weights)
    assert det.category_names[1] == 'person' and len(det.category_names) == 91
    loaded = det._model.state_dict()
    key = 'roi_heads.box_predictor.cls_score.weight'
    assert torch.equal(loaded[key], source.state_dict()[key])
    try:
        image, _ = mot_frame(1)
        image = cv2.resize(image, (544, 306), interpolation=cv2.INTER_AREA)
    except pytest.skip.Exception:
        image, _ = rendered_people()
        image = cv2.resize(image, (544, 306))
    peds = det.detect(image)  # untrained weights: any boxes, but well formed
    assert [p.id for p in peds] == list(range(len(peds)))
    assert len(peds) <= 100
    for p in peds:
        assert p.box.x >= 0.0 and p.box.x2 <= 544.0 and p.box.y >= 0.0 and p.box.y2 <= 306.0
        assert p.box.w > 0 and p.box.h > 0 and 0.0 <= p.score <= 1.0
    assert [p.score for p in peds] == sorted((p.score for p in peds), reverse=True)
    assert fasterrcnn.FasterRCNNDetector.name == 'fasterrcnn'


# --------------------------------------------------------------------------------------------------- evaluation

def test_match_detections_optimal_and_ignored() -> None:
    truth = [Box(0, 0, 10, 20), Box(8, 0, 10, 20)]
    # one-to-one: det 0 goes to truth 1 (IoU 0.54), det 1 to truth 0 (0.9); det 2 lies on an ignore box
    dets = [Box(5, 0, 10, 20), Box(0, 0, 9, 20), Box(100, 0, 10, 20), Box(200, 0, 10, 20)]
    counts = match_detections(dets, truth, ignore=[Box(100, 1, 10, 20)])
    assert counts == DetectionCounts(tp=2, fp=1, fn=0, ignored=1)
    assert counts.recall == 1.0 and counts.precision == pytest.approx(2 / 3)
    assert match_detections([], truth) == DetectionCounts(tp=0, fp=0, fn=2, ignored=0)
    assert (DetectionCounts(1, 2, 3, 4) + DetectionCounts(1, 1, 1, 1)) == DetectionCounts(2, 3, 4, 5)
    assert DetectionCounts().recall == 0.0 and DetectionCounts().precision == 0.0


def test_mot_truth_and_ignore() -> None:
    from zone_group_ros.types import Pedestrian

    rows = [Pedestrian(1, Box(0, 0, 1, 1), 1.0, '1'), Pedestrian(2, Box(0, 0, 2, 2), 0.0, '1'),
            Pedestrian(3, Box(0, 0, 3, 3), 1.0, '7'), Pedestrian(4, Box(0, 0, 4, 4), 1.0, '3'),
            Pedestrian(5, Box(0, 0, 5, 5), 0.0, '8')]
    truth, ignore = mot_truth_and_ignore(rows)
    assert truth == [Box(0, 0, 1, 1)]
    assert ignore == [Box(0, 0, 2, 2), Box(0, 0, 3, 3), Box(0, 0, 5, 5)]


def test_evaluate_detector_scales_boxes_back() -> None:
    image, truth = rendered_people()
    run = evaluate_detector(make_detector('hog'), [(image, truth, [])], scale=0.5)
    assert run.frames == 1 and len(run.milliseconds) == 1 and run.mean_ms > 0
    assert run.counts.tp == 3 and run.counts.fn == 0
