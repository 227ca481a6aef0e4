"""The ``onnx`` backend (zone_group_ros.detection.onnx_yolo) on tiny ONNX models built in the tests.

The expected image boxes of the letterbox tests are worked out by hand from Ultralytics' letterbox (gain
``min(in_h / h, in_w / w)``, resized size rounded, padding ``round(pad / 2 - 0.1)`` before and the rest after),
not computed with the module's own functions.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from onnx import TensorProto, helper, numpy_helper
from yolo_onnx_models import (
    box_finder_model,
    coco_names_metadata,
    constant_model,
    end2end_output,
    yolov8_output,
)

from zone_group_ros.detection.factory import make_detector
from zone_group_ros.detection.onnx_yolo import COCO80, OnnxYoloDetector, letterbox
from zone_group_ros.errors import ConfigError, DetectorError

# (image w, image h, model input w, model input h, model-space x1 y1 x2 y2, image-space x1 y1 x2 y2)
LETTERBOX_CASES = [
    (1280, 720, 640, 640, (100, 190, 200, 290), (200, 100, 400, 300)),    # gain 0.5, 140 px bars top and bottom
    (720, 1280, 640, 640, (190, 100, 290, 200), (100, 200, 300, 400)),    # portrait: 140 px bars left and right
    (640, 640, 640, 640, (10, 20, 110, 220), (10, 20, 110, 220)),         # no resize, no padding
    (320, 240, 640, 640, (100, 180, 300, 380), (50, 50, 150, 150)),       # upscaled x2, 80 px bars
    (640, 637, 640, 640, (10, 11, 110, 211), (10, 10, 110, 210)),         # 3 px of padding: 1 on top, 2 below
    (640, 639, 640, 640, (10, 10, 110, 210), (10, 10, 110, 210)),         # 1 px of padding: all below
    (1920, 1080, 640, 640, (100, 160, 200, 260), (300, 60, 600, 360)),    # gain 1/3
    (1920, 1080, 640, 384, (100, 22, 200, 122), (300, 30, 600, 330)),     # rectangular 640x384 export: 12 px bars
]


def image(width: int, height: int) -> np.ndarray:
    return np.zeros((height, width, 3), np.uint8)


def boxes_of(peds: list) -> list[tuple[float, float, float, float]]:
    return [(p.box.x, p.box.y, p.box.x + p.box.w, p.box.y + p.box.h) for p in peds]


@pytest.mark.parametrize('case', LETTERBOX_CASES, ids=lambda c: f'{c[0]}x{c[1]}-in{c[2]}x{c[3]}')
def test_yolov8_boxes_are_mapped_back_through_the_letterbox(tmp_path: Path, case: tuple) -> None:
    w, h, in_w, in_h, (mx1, my1, mx2, my2), expected = case
    out = yolov8_output([((mx1 + mx2) / 2, (my1 + my2) / 2, mx2 - mx1, my2 - my1, {0: 0.9})], 80, 8400)
    det = OnnxYoloDetector(weights_path=constant_model(tmp_path / 'm.onnx', out, (in_w, in_h)))
    assert (det.layout, det.num_classes, det.input_w, det.input_h) == ('yolov8', 80, in_w, in_h)
    peds = det.detect(image(w, h))
    assert boxes_of(peds) == [pytest.approx(expected, abs=1e-3)]
    assert peds[0].class_name == 'person' and peds[0].score == pytest.approx(0.9)


@pytest.mark.parametrize('case', LETTERBOX_CASES, ids=lambda c: f'{c[0]}x{c[1]}-in{c[2]}x{c[3]}')
def test_end2end_boxes_are_mapped_back_through_the_letterbox(tmp_path: Path, case: tuple) -> None:
    w, h, in_w, in_h, model_box, expected = case
    out = end2end_output([(*model_box, 0.8, 0)])
    det = OnnxYoloDetector(weights_path=constant_model(tmp_path / 'm.onnx', out, (in_w, in_h)))
    assert det.layout == 'end2end'
    assert boxes_of(det.detect(image(w, h))) == [pytest.approx(expected, abs=1e-3)]


def test_letterbox_pads_with_grey_114_centred() -> None:
    img = np.full((720, 1280, 3), 7, np.uint8)
    padded, gain, left, top = letterbox(img, 640, 640)
    assert padded.shape == (640, 640, 3) and (gain, left, top) == (0.5, 0, 140)
    assert (padded[:140] == 114).all() and (padded[500:] == 114).all() and (padded[140:500] == 7).all()


@pytest.fixture(scope='module')
def finders(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, bool], Path]:
    root = tmp_path_factory.mktemp('finders')
    return {(layout, dynamic): box_finder_model(root / f'{layout}-{dynamic}.onnx', layout,
                                                None if dynamic else (640, 640))
            for layout in ('yolov8', 'end2end') for dynamic in (False, True)}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(width=st.integers(60, 2200), height=st.integers(60, 2200), fx=st.floats(0.0, 0.8), fy=st.floats(0.0, 0.8),
       fw=st.floats(0.1, 1.0), fh=st.floats(0.1, 1.0), layout=st.sampled_from(['yolov8', 'end2end']),
       dynamic_size=st.sampled_from([0, 320, 640, 960]))
def test_the_red_rectangle_is_found_where_it_was_drawn(finders: dict, width: int, height: int, fx: float, fy: float,
                                                       fw: float, fh: float, layout: str, dynamic_size: int) -> None:
    """The model sees the preprocessed image: the box it finds comes back onto the drawn rectangle, within the
    blur of one model pixel on each edge (1 / gain image pixels), for any image size and aspect ratio. Without
    BGR -> RGB the blue corner would count as red; without 0-1 scaling the red would be out of range and the
    box the whole frame; a wrong letterbox would shift or stretch it."""
    size = dynamic_size or 640
    gain = min(size / width, size / height)
    min_side = int(np.ceil(6 / gain)) + 2  # at least 6 model pixels, or the resize may blur it away
    x1, y1 = int(fx * (width - min_side)), int(fy * (height - min_side))
    x2 = min(width, x1 + max(min_side, int(fw * (width - x1))))
    y2 = min(height, y1 + max(min_side, int(fh * (height - y1))))
    img = np.full((height, width, 3), 40, np.uint8)
    img[y1:y2, x1:x2] = (0, 0, 255)  # red in BGR
    img[:y1, :x1] = (255, 0, 0)      # blue: "red" only for a backend that forgets BGR -> RGB
    det = OnnxYoloDetector(weights_path=finders[(layout, bool(dynamic_size))], input_size=dynamic_size)
    assert (det.input_w, det.input_h) == (size, size)
    found = boxes_of(det.detect(img))
    assert len(found) == 1
    tol = 1.5 / gain + 0.5
    assert found[0] == pytest.approx((x1, y1, x2, y2), abs=tol)


def test_nms_class_filter_best_class_and_threshold(tmp_path: Path) -> None:
    cands = [
        (200, 300, 100, 200, {0: 0.9}),             # A person
        (210, 300, 100, 200, {0: 0.85}),            # B person, IoU 0.82 with A: suppressed at 0.7
        (500, 300, 100, 200, {0: 0.8}),             # C person, apart
        (200, 300, 100, 200, {1: 0.95}),            # D bicycle on A: NMS is per class
        (400, 100, 40, 80, {0: 0.5, 1: 0.6}),       # E a bicycle by its best class (person second)
        (100, 500, 40, 80, {0: 0.2}),               # F person under the default threshold 0.25
    ]
    path = constant_model(tmp_path / 'm.onnx', yolov8_output(cands, 80, 1000))
    a, b, c, d, e, f = [(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2) for cx, cy, w, h, _ in cands]
    det = make_detector('onnx', weights_path=str(path), score_threshold=None)
    assert det.score_threshold == 0.25
    assert boxes_of(det.detect(image(640, 640))) == [a, c]
    every = OnnxYoloDetector(weights_path=path, classes=())
    found = every.detect(image(640, 640))
    assert [(p.class_name, box) for p, box in zip(found, boxes_of(found))] == [
        ('bicycle', d), ('person', a), ('person', c), ('bicycle', e)]
    assert boxes_of(OnnxYoloDetector(weights_path=path, nms_iou=0.9).detect(image(640, 640))) == [a, b, c]
    assert boxes_of(OnnxYoloDetector(weights_path=path, score_threshold=0.1).detect(image(640, 640))) == [a, c, f]
    assert boxes_of(OnnxYoloDetector(weights_path=path, score_threshold=0.85).detect(image(640, 640))) == [a]
    assert boxes_of(OnnxYoloDetector(weights_path=path, max_detections=1).detect(image(640, 640))) == [a]
    assert boxes_of(OnnxYoloDetector(weights_path=path, classes=('bicycle',)).detect(image(640, 640))) == [d, e]


def test_end2end_keeps_overlaps_and_filters(tmp_path: Path) -> None:
    rows = [(100, 100, 200, 300, 0.9, 0), (105, 100, 205, 300, 0.8, 0), (300, 100, 400, 300, 0.7, 2),
            (450, 100, 500, 200, 0.1, 0)]
    path = constant_model(tmp_path / 'm.onnx', end2end_output(rows))
    det = OnnxYoloDetector(weights_path=path)
    assert boxes_of(det.detect(image(640, 640))) == [(100, 100, 200, 300), (105, 100, 205, 300)]  # NMS-free
    found = OnnxYoloDetector(weights_path=path, classes=(), score_threshold=0.05).detect(image(640, 640))
    assert [p.class_name for p in found] == ['person', 'person', 'car', 'person']


def test_class_names_from_metadata_and_parameter(tmp_path: Path) -> None:
    out = yolov8_output([(200, 300, 100, 200, {1: 0.9}), (400, 300, 100, 200, {0: 0.8})], 2, 100)
    path = constant_model(tmp_path / 'm.onnx', out, metadata=coco_names_metadata(['car', 'pedestrian']))
    det = OnnxYoloDetector(weights_path=path, classes=('pedestrian',))
    assert det.class_names == ('car', 'pedestrian')
    assert boxes_of(det.detect(image(640, 640))) == [(150, 200, 250, 400)]
    with pytest.raises(ConfigError, match=r"^classes person are not classes of m.onnx \(its 2 classes: car, "
                                          r"pedestrian\)$"):
        OnnxYoloDetector(weights_path=path)
    named = OnnxYoloDetector(weights_path=path, class_names=('person', 'bike'), classes=('person',))
    assert boxes_of(named.detect(image(640, 640))) == [(350, 200, 450, 400)]
    with pytest.raises(ConfigError, match=r'^class_names has 3 names; m.onnx has 2 classes$'):
        OnnxYoloDetector(weights_path=path, class_names=('a', 'b', 'c'))
    plain = constant_model(tmp_path / 'p.onnx', out)
    assert OnnxYoloDetector(weights_path=plain, classes=()).class_names == ('class_0', 'class_1')
    assert OnnxYoloDetector(weights_path=constant_model(tmp_path / 'c.onnx', yolov8_output([], 80, 100)),
                            ).class_names == COCO80


def test_half_precision_input(tmp_path: Path) -> None:
    out = end2end_output([(100, 190, 200, 290, 0.9, 0)])
    det = OnnxYoloDetector(weights_path=constant_model(tmp_path / 'h.onnx', out, elem_type=TensorProto.FLOAT16))
    assert boxes_of(det.detect(image(1280, 720))) == [(200, 100, 400, 300)]


# ---------------------------------------------------------------------------------------------------------------
# Errors: one clear one each


def _fixed_reshape_model(path: Path) -> Path:
    """Dynamic H and W in its signature, but a Reshape that only works for 640x640."""
    nodes = [helper.make_node('Reshape', ['images', 'shape'], ['flat']),
             helper.make_node('ReduceMean', ['flat'], ['mean'], keepdims=0),
             helper.make_node('Mul', ['mean', 'zero'], ['nothing']),
             helper.make_node('Add', ['table', 'nothing'], ['output0'])]
    graph = helper.make_graph(
        nodes, 'picky', [helper.make_tensor_value_info('images', TensorProto.FLOAT, ['b', 3, 'h', 'w'])],
        [helper.make_tensor_value_info('output0', TensorProto.FLOAT, [1, 84, 8400])],
        initializer=[numpy_helper.from_array(np.array([1, 3, 640 * 640], np.int64), 'shape'),
                     numpy_helper.from_array(np.array(0.0, np.float32), 'zero'),
                     numpy_helper.from_array(yolov8_output([], 80, 8400), 'table')])
    from yolo_onnx_models import _save

    return _save(graph, path, None)


def test_errors(tmp_path: Path) -> None:
    good = constant_model(tmp_path / 'good.onnx', yolov8_output([], 80, 8400))
    with pytest.raises(DetectorError, match=r'^ONNX model file .*nope.onnx does not exist$'):
        OnnxYoloDetector(weights_path=tmp_path / 'nope.onnx')
    text = tmp_path / 'model.onnx.txt'
    text.write_text('this is not a model\n')
    with pytest.raises(DetectorError, match=r'^cannot load .*model.onnx.txt as an ONNX model: '):
        OnnxYoloDetector(weights_path=text)
    with pytest.raises(ConfigError, match=r'^the onnx backend needs weights_path'):
        OnnxYoloDetector()
    rank2 = constant_model(tmp_path / 'rank2.onnx', np.zeros((1, 84), np.float32))
    with pytest.raises(DetectorError, match=r'^rank2.onnx: output shape \[1, 84\] is not a detection output; '
                                            r'expected \[1, 4 \+ classes, N\]'):
        OnnxYoloDetector(weights_path=rank2)
    odd = constant_model(tmp_path / 'odd.onnx', np.zeros((1, 3, 100), np.float32))
    with pytest.raises(DetectorError, match=r'^odd.onnx: cannot tell the layout of output shape \[1, 3, 100\]'):
        OnnxYoloDetector(weights_path=odd)
    with pytest.raises(DetectorError, match=r'^good.onnx: output shape \[1, 84, 8400\] is not end2end'):
        OnnxYoloDetector(weights_path=good, layout='end2end')
    small = constant_model(tmp_path / 'small.onnx', yolov8_output([], 80, 2100), (320, 320))
    with pytest.raises(ConfigError, match=r'^small.onnx takes a fixed 320x320 input; input_size 640 is not '
                                          r'accepted'):
        OnnxYoloDetector(weights_path=small, input_size=640)
    assert OnnxYoloDetector(weights_path=small).input_w == 320
    dynamic = constant_model(tmp_path / 'dyn.onnx', yolov8_output([], 80, 8400), None)
    with pytest.raises(ConfigError, match=r'^input_size 630 is not accepted by dyn.onnx: it must be a multiple of '
                                          r'the model stride 32 \(e.g. 640\)$'):
        OnnxYoloDetector(weights_path=dynamic, input_size=630)
    picky = _fixed_reshape_model(tmp_path / 'picky.onnx')
    assert OnnxYoloDetector(weights_path=picky).input_w == 640
    with pytest.raises(ConfigError, match=r'^picky.onnx does not accept a 320x320 input \(picky.onnx failed on a '
                                          r'320x320 input: '):
        OnnxYoloDetector(weights_path=picky, input_size=320)
    segment = constant_model(tmp_path / 'seg.onnx', yolov8_output([], 80, 8400), metadata={'task': 'segment'})
    with pytest.raises(DetectorError, match=r"is a 'segment' model; the onnx backend runs detection models"):
        OnnxYoloDetector(weights_path=segment)
    with pytest.raises(ConfigError, match=r"^layout must be one of auto, yolov8, end2end, got 'yolov5'$"):
        OnnxYoloDetector(weights_path=good, layout='yolov5')
    with pytest.raises(ConfigError, match=r"^device must be cpu, cuda, cuda:<index>, tensorrt or "
                                          r"tensorrt:<index>, got 'gpu'$"):
        OnnxYoloDetector(weights_path=good, device='gpu')
    with pytest.raises(ConfigError, match=r'^score_threshold must be finite, got nan$'):
        OnnxYoloDetector(weights_path=good, score_threshold=float('nan'))
    with pytest.raises(ConfigError, match=r'^nms_iou must be in \(0, 1\], got inf$'):
        OnnxYoloDetector(weights_path=good, nms_iou=float('inf'))
    with pytest.raises(ConfigError, match=r'^input_size must be an integer in \[0, 4096\], got -1$'):
        OnnxYoloDetector(weights_path=good, input_size=-1)


@pytest.mark.parametrize('device,provider', [('cuda', 'CUDAExecutionProvider'),
                                             ('tensorrt:1', 'TensorrtExecutionProvider')])
def test_gpu_device_without_the_provider_says_what_to_install(tmp_path: Path, device: str, provider: str) -> None:
    if provider in ort.get_available_providers():
        pytest.skip(f'this onnxruntime has {provider}')
    good = constant_model(tmp_path / 'good.onnx', yolov8_output([], 80, 8400))
    with pytest.raises(DetectorError, match=rf"^device '{device}' needs onnxruntime's {provider}.*, which the "
                                            rf"installed onnxruntime {ort.__version__} does not have .*pip install "
                                            rf"onnxruntime-gpu=={ort.__version__}"):
        OnnxYoloDetector(weights_path=good, device=device)


def test_bad_image_is_refused(tmp_path: Path) -> None:
    det = OnnxYoloDetector(weights_path=constant_model(tmp_path / 'g.onnx', yolov8_output([], 80, 8400)))
    with pytest.raises(DetectorError, match=r'expected an \(H, W, 3\) uint8 BGR image'):
        det.detect(np.zeros((10, 10), np.uint8))
    assert det.detect(cv2.cvtColor(np.zeros((5, 7), np.uint8), cv2.COLOR_GRAY2BGR)) == []
