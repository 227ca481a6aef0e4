"""Bad input, one case a test (issue 19 item 7, and more like them): each ends in one clear error line or a
counted warning, never a traceback, and nothing that is not finite and sane comes out.

The numbered cases are the issue's; the others are the same kinds of input aimed at the same parsers and
callbacks (hypothesis where the input space is large). No DDS here: the markers node's functions and the
detector run in this process (the markers node's /diagnostics over DDS: test/ros/test_markers_node.py).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from zone_group_ros.cli.main import main as zone_group
from zone_group_ros.detection.factory import make_detector
from zone_group_ros.detection.onnx_yolo import OnnxYoloDetector, metadata_names, metadata_stride
from zone_group_ros.errors import ConfigError, DetectorError, GeometryError
from zone_group_ros.geometry.camera import CameraModel, Mounting, camera_from_kitti
from zone_group_ros.settings.spec import ParamSpec

onnx = pytest.importorskip('onnx')
from yolo_onnx_models import constant_model, end2end_output, yolov8_output  # noqa: E402

KITTI_P2 = [721.5377, 0.0, 609.5593, 44.85728, 0.0, 721.5377, 172.854, 0.2163791, 0.0, 0.0, 1.0, 0.002745884]


def one_error_line(capsys: pytest.CaptureFixture[str], *argv: str, command: str) -> str:
    """Run ``zone-group ARGV``: it must exit 1 with exactly one ``zone-group CMD: error: ...`` line."""
    assert zone_group(list(argv)) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith(f'zone-group {command}: error: '), err
    return err[0]


# --- onnx (cases 1-6) ---------------------------------------------------------------------------------------------

def _image() -> np.ndarray:
    return np.full((640, 640, 3), 90, np.uint8)


def test_01_inverted_candidates_do_not_suppress_valid_boxes(tmp_path: Path) -> None:
    valid = [(60.0 + 110 * k, 300.0, 40.0, 120.0, {0: 0.8}) for k in range(5)]
    # higher-scored candidates with a negative width over each valid box: in NMS they would suppress it
    inverted = [(60.0 + 110 * k, 300.0, -200.0, 120.0, {0: 0.95}) for k in range(5)]
    model = constant_model(tmp_path / 'm.onnx', yolov8_output(inverted + valid, 80, 100))
    people = OnnxYoloDetector(weights_path=model).detect(_image())
    assert len(people) == 5
    assert all(p.box.w > 0 and p.box.h > 0 and p.score == pytest.approx(0.8) for p in people)


def test_02_end2end_class_ids_that_are_no_class_are_dropped(tmp_path: Path) -> None:
    rows = [(10, 10, 50, 100, 0.9, 0), (100, 10, 150, 100, 0.9, float('nan')), (200, 10, 250, 100, 0.9, 1e30),
            (300, 10, 350, 100, 0.9, -7), (400, 10, 450, 100, 0.9, 2), (500, 10, 550, 100, 7.0, 0)]
    model = constant_model(tmp_path / 'e.onnx', end2end_output(rows))
    people = OnnxYoloDetector(weights_path=model, classes=()).detect(_image())
    assert sorted(p.class_name for p in people) == ['car', 'person', 'person']
    assert all(0.0 <= p.score <= 1.0 for p in people)  # the score 7 is capped


def test_03_input_size_has_an_upper_bound(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = constant_model(tmp_path / 'd.onnx', yolov8_output([], 80, 8400), None)
    with pytest.raises(ConfigError, match=r'^input_size must be an integer in \[0, 4096\], got 65536$'):
        make_detector('onnx', weights_path=str(model), input_size=65536)
    image = tmp_path / '1.png'
    import cv2
    cv2.imwrite(str(image), _image())
    line = one_error_line(capsys, 'detect', str(image), '--backend', 'onnx', '--weights-path', str(model),
                          '--input-size', '65536', command='detect')
    assert 'input_size must be an integer in [0, 4096], got 65536' in line


@pytest.mark.parametrize('stride', ['0', '-32', 'abc', '1e9', '99999'])
def test_04_metadata_stride_that_is_no_stride(tmp_path: Path, stride: str) -> None:
    model = constant_model(tmp_path / 's.onnx', yolov8_output([], 80, 8400), None, metadata={'stride': stride})
    with pytest.raises(DetectorError, match=r"s.onnx: metadata 'stride' must be an integer in \[1, 1024\]"):
        OnnxYoloDetector(weights_path=model)


def test_05_metadata_names_with_mixed_keys(tmp_path: Path) -> None:
    model = constant_model(tmp_path / 'n.onnx', yolov8_output([], 2, 100), (640, 640),
                           metadata={'names': "{0: 'person', '1': 'car'}"})
    with pytest.raises(DetectorError, match=r"metadata 'names' must map class ids 0..C-1 to names"):
        OnnxYoloDetector(weights_path=model)


def test_06_weights_path_that_is_a_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r'^weights_path .* exists but is not a file \(a directory\?\)'):
        make_detector('onnx', weights_path=str(tmp_path))
    with pytest.raises(DetectorError, match=r'exists but is not a file \(a directory\?\)'):
        OnnxYoloDetector(weights_path=tmp_path)
    with pytest.raises(ConfigError, match=r'^model_path .* exists but is not a file'):
        make_detector('ssdlite', model_path=str(tmp_path))


@pytest.mark.parametrize('text', ["{0: 'a', True: 'b'}", "{1: 'a'}", "{0: 'a', 2: 'b'}", '[[1]]', "{0.0: 'a'}",
                                  'import os', "{'0': 'a'}", '1' * 5000, '[' * 10000, "{0: None}"])
def test_metadata_names_refused_in_one_line(text: str) -> None:
    with pytest.raises(DetectorError, match=r"^m: metadata 'names' "):
        metadata_names({'names': text}, 'm')


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_metadata_names_and_stride_any_text(text: str) -> None:
    for parse in (lambda: metadata_names({'names': text}, 'm'), lambda: metadata_stride({'stride': text}, 'm')):
        try:
            result = parse()
        except DetectorError as exc:
            assert str(exc).startswith('m: ') and '\n' not in str(exc)[:200]
            continue
        assert isinstance(result, (int, tuple))


@pytest.fixture(scope='module')
def end2end_detector(tmp_path_factory: pytest.TempPathFactory) -> OnnxYoloDetector:
    path = tmp_path_factory.mktemp('onnx') / 'e.onnx'
    return OnnxYoloDetector(weights_path=constant_model(path, end2end_output([], 50)), classes=())


_VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32), st.integers(-10 ** 6, 10 ** 6))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(_VALUES, min_size=6, max_size=6), max_size=50), st.sampled_from([(480, 640), (64, 900)]))
def test_any_end2end_output_gives_only_sane_pedestrians(end2end_detector: OnnxYoloDetector,
                                                        rows: list[list[float]], size: tuple[int, int]) -> None:
    out = np.zeros((1, 50, 6), np.float32)
    if rows:
        out[0, :len(rows)] = np.asarray(rows, dtype=np.float32)
    end2end_detector.infer = lambda blob: out  # type: ignore[method-assign]
    height, width = size
    for p in end2end_detector.detect(np.zeros((height, width, 3), np.uint8)):
        box = (p.box.x, p.box.y, p.box.w, p.box.h)
        assert all(math.isfinite(v) for v in box) and p.box.w > 0 and p.box.h > 0
        assert p.box.x >= 0 and p.box.x + p.box.w <= width + 1e-6 and p.box.y + p.box.h <= height + 1e-6
        assert 0.0 <= p.score <= 1.0 and p.class_name in end2end_detector.class_names


@pytest.fixture(scope='module')
def yolov8_detector(tmp_path_factory: pytest.TempPathFactory) -> OnnxYoloDetector:
    path = tmp_path_factory.mktemp('onnx') / 'y.onnx'
    return OnnxYoloDetector(weights_path=constant_model(path, yolov8_output([], 3, 40)), classes=(),
                            class_names=('person', 'car', 'dog'))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(_VALUES, min_size=7, max_size=7), max_size=40))
def test_any_yolov8_output_gives_only_sane_pedestrians(yolov8_detector: OnnxYoloDetector,
                                                       candidates: list[list[float]]) -> None:
    out = np.zeros((1, 7, 40), np.float32)
    if candidates:
        out[0, :, :len(candidates)] = np.asarray(candidates, dtype=np.float32).T
    yolov8_detector.infer = lambda blob: out  # type: ignore[method-assign]
    people = yolov8_detector.detect(np.zeros((480, 640, 3), np.uint8))
    assert len(people) <= len(candidates)
    for p in people:
        assert all(math.isfinite(v) for v in (p.box.x, p.box.y, p.box.w, p.box.h)) and p.box.w > 0 and p.box.h > 0
        assert p.box.x >= 0 and p.box.x + p.box.w <= 640 + 1e-6 and p.box.y + p.box.h <= 480 + 1e-6
        assert 0.0 <= p.score <= 1.0 and p.class_name in ('person', 'car', 'dog')


# --- camera (cases 7-12) ------------------------------------------------------------------------------------------

def test_07_translation_of_1e300_is_refused() -> None:
    p = list(KITTI_P2)
    p[3] = 1e300
    with pytest.raises(GeometryError, match=r"CameraInfo P's translation puts the camera .* m from its reference"):
        CameraModel.from_matrices(None, p)
    with pytest.raises(GeometryError, match='translation'):
        camera_from_kitti(np.asarray(p).reshape(3, 4))


def test_08_a_focal_length_of_1e_300_is_refused() -> None:
    k = [1e-300, 0.0, 320.0, 0.0, 1e-300, 240.0, 0.0, 0.0, 1.0]
    with pytest.raises(GeometryError, match=r'focal lengths must be in \[1, 1e\+06\] pixels'):
        CameraModel.from_matrices(k, None)
    with pytest.raises(GeometryError, match='focal lengths'):
        CameraModel.from_matrices([1e30, 0, 320, 0, 1e30, 240, 0, 0, 1], None)


def _kitti_case(tmp_path: Path, p2: list[float]) -> tuple[Path, Path]:
    calib = tmp_path / 'calib.txt'
    calib.write_text('P2: ' + ' '.join(repr(float(v)) for v in p2) + '\n', encoding='utf-8')
    labels = tmp_path / 'labels.txt'
    labels.write_text('0 1 Pedestrian 0 0 0.0 100 100 140 220 1.7 0.6 0.8 1.0 1.6 10.0 0.0\n', encoding='utf-8')
    return calib, labels


def test_09_an_all_zero_p2_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    calib, labels = _kitti_case(tmp_path, [0.0] * 12)
    line = one_error_line(capsys, 'locate', '--format', 'kitti', '--boxes', str(labels), '--calib', str(calib),
                          '--out', str(tmp_path / 'o.csv'), command='locate')
    assert 'P is all zeros' in line and 'both missing' not in line


@pytest.mark.parametrize('p2', [[1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                                [700.0, 0.0, 600.0, 0.0, 700.0, 0.0, 170.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                                [700.0, 0.0, 600.0, 0.0, 0.0, 700.0, 170.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
def test_10_a_singular_p2_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], p2: list[float]) -> None:
    calib, labels = _kitti_case(tmp_path, p2)
    line = one_error_line(capsys, 'locate', '--format', 'kitti', '--boxes', str(labels), '--calib', str(calib),
                          '--out', str(tmp_path / 'o.csv'), command='locate')
    assert 'CameraInfo P is' in line


def _mot_boxes(tmp_path: Path) -> Path:
    boxes = tmp_path / 'gt.txt'
    boxes.write_text('1,1,100,100,40,120,1,1,1.0\n', encoding='utf-8')
    return boxes


def test_11_a_binary_camera_info_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    info = tmp_path / 'camera.yaml'
    info.write_bytes(b'\x89PNG\r\n\x1a\n\x00\xff\xfe')
    line = one_error_line(capsys, 'locate', '--format', 'mot', '--boxes', str(_mot_boxes(tmp_path)),
                          '--camera-info', str(info), '--out', str(tmp_path / 'o.csv'), command='locate')
    assert f'cannot read camera info {info}: not UTF-8 text' in line


@pytest.mark.parametrize('body', ['image_width: 1.0e+400\n', 'image_width: -5\n', 'image_width: 640.5\n',
                                  'image_width: [1]\n', 'image_height: .nan\n', 'image_width: 1e30\n'])
def test_12_a_camera_info_size_that_is_no_size(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               body: str) -> None:
    info = tmp_path / 'camera.yaml'
    info.write_text(body + 'camera_matrix: {rows: 3, cols: 3, data: [700, 0, 320, 0, 700, 240, 0, 0, 1]}\n',
                    encoding='utf-8')
    line = one_error_line(capsys, 'locate', '--format', 'mot', '--boxes', str(_mot_boxes(tmp_path)),
                          '--camera-info', str(info), '--out', str(tmp_path / 'o.csv'), command='locate')
    assert 'must be a whole number of pixels' in line


@pytest.mark.parametrize(('extra', 'reason'), [
    (['--person-height', 'nan'], '--person-height must be in [0.5, 3] m, got nan'),
    (['--person-height', '1e308'], '--person-height must be in [0.5, 3] m'),
    (['--ground-sigma', '1e308'], '--ground-sigma must be in [0, 45] degrees'),
    (['--camera-height', '1e400'], 'camera height must be finite, got inf'),
    (['--pitch', '89'], 'camera pitch must be within +-60 degrees'),
    (['--out', '.'], 'cannot write .: Is a directory'),
])
def test_locate_options_out_of_range(tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str],
                                     reason: str) -> None:
    calib, labels = _kitti_case(tmp_path, KITTI_P2)
    line = one_error_line(capsys, 'locate', '--format', 'kitti', '--boxes', str(labels), '--calib', str(calib),
                          '--out', str(tmp_path / 'o.csv'), *extra, command='locate')
    assert reason in line


@pytest.mark.parametrize('body', ['{', '- 1\n- 2\n', 'camera_matrix: {data: [a, b]}\n',
                                  'camera_matrix: {data: [1, 2, 3]}\n', 'camera_matrix: 5\n', '', '~\n',
                                  'projection_matrix: {data: [.inf, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]}\n'])
def test_camera_info_yaml_that_is_no_camera(tmp_path: Path, body: str) -> None:
    info = tmp_path / 'camera.yaml'
    info.write_text(body, encoding='utf-8')
    with pytest.raises(GeometryError) as caught:
        CameraModel.from_yaml(info)
    assert '\n' not in str(caught.value)


_ENTRY = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1.0, 700.0, 320.0, 1e300]))


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.none(), st.lists(_ENTRY, min_size=9, max_size=9), st.lists(_ENTRY, max_size=12)),
       st.one_of(st.none(), st.lists(_ENTRY, min_size=12, max_size=12)),
       st.integers(-5, 10 ** 7), st.integers(-5, 10 ** 7))
def test_any_camera_info_is_a_sane_camera_or_one_error(k: Any, p: Any, width: int, height: int) -> None:
    try:
        camera = CameraModel.from_matrices(k, p, Mounting(1.5, 0.05), width, height)
    except GeometryError as exc:
        assert '\n' not in str(exc)
        return
    assert 1.0 <= camera.fx <= 1e6 and 1.0 <= camera.fy <= 1e6 and float(np.max(np.abs(camera.offset))) <= 100
    ground = camera.ground_point([0.0, 2.0], [5.0, 30.0])
    pixels = camera.project(ground)
    assert np.all(np.isfinite(ground)) and np.all(np.isfinite(pixels))


# --- markers (cases 13-15) ----------------------------------------------------------------------------------------

def _markers_module() -> Any:
    pytest.importorskip('rclpy')
    from zone_group_ros.ros import markers_node
    return markers_node


def _group_array(groups: list[tuple[int, float, float, float, float]]) -> Any:
    from zone_group_msgs.msg import Group, GroupArray

    msg = GroupArray(ground_frame_id='camera_optical')
    msg.header.frame_id = 'camera_optical'
    for gid, x, z, radius, box in groups:
        g = Group(id=gid, extent_radius=radius)
        g.ground.valid = True
        g.ground.position.x, g.ground.position.z = x, z
        g.box.x, g.box.y, g.box.width, g.box.height = box, 10.0, 30.0, 60.0
        msg.groups.append(g)
    return msg


def _finite_marker(m: Any) -> bool:
    values = [m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
              m.pose.orientation.w, m.scale.x, m.scale.y, m.scale.z]
    return all(math.isfinite(v) and abs(v) < 1e6 for v in values)


def test_13_markers_are_finite_whatever_the_groups_say() -> None:
    mod = _markers_module()
    msg = _group_array([(1, float('nan'), 5.0, 0.5, 10.0), (2, 1.0, 5.0, float('inf'), 20.0),
                        (3, 1.0, 5.0, 1e308, 30.0), (4, 1e300, 5.0, 0.5, float('nan')), (5, 1.0, 8.0, 0.5, 1e300),
                        (6, 1.0, 9.0, float('nan'), 40.0)])
    markers, shown = mod.group_markers(msg, set(), 1.8)
    assert shown == {2, 3, 5, 6}
    assert all(_finite_marker(m) for m in markers.markers)
    assert max(m.scale.x for m in markers.markers) == pytest.approx(2 * mod.MAX_RADIUS)
    tall, _ = mod.group_markers(msg, set(), 1e308)  # cylinder_height has no upper bound as a parameter
    assert all(_finite_marker(m) for m in tall.markers) and max(m.scale.z for m in tall.markers) == mod.MAX_SIZE
    assert mod.box_overlays(msg, 1e308).scale == mod.MAX_SIZE
    overlay = mod.box_overlays(msg, 2.0)
    assert len(overlay.points) == 4 * 8  # the boxes of groups 4 (NaN) and 5 (1e300) are not drawn
    assert len(overlay.outline_colors) == 4 * 4  # one colour per line
    assert all(math.isfinite(pt.x) and math.isfinite(pt.y) for pt in overlay.points)
    assert sum(mod.insane(g) for g in msg.groups) == 6


def test_14_group_ids_that_share_low_bits_get_their_own_markers() -> None:
    mod = _markers_module()
    ids = mod.MarkerIds()
    msg = _group_array([(1, 0.0, 5.0, 0.5, 10.0), (2 ** 32 + 1, 1.0, 6.0, 0.5, 20.0), (2 ** 31, 2.0, 7.0, 0.5, 30.0)])
    markers, _ = mod.group_markers(msg, set(), 1.8, ids)
    cylinders = {m.id for m in markers.markers if m.ns == mod.NS_GROUPS}
    assert len(cylinders) == 3 and 1 in cylinders and all(0 <= i < 2 ** 31 for i in cylinders)
    texts = sorted(m.text for m in markers.markers if m.ns == mod.NS_IDS)
    assert texts == sorted(['1', str(2 ** 32 + 1), str(2 ** 31)])
    overlay = mod.box_overlays(msg, 2.0)  # three boxes in three colours
    assert len(overlay.points) == 3 * 8 and len({(c.r, c.g, c.b) for c in overlay.outline_colors}) == 3


def test_15_a_group_id_of_2_64_minus_1_blanks_nothing() -> None:
    mod = _markers_module()
    ids = mod.MarkerIds()
    first = _group_array([(2 ** 64 - 1, 0.0, 5.0, 0.5, 10.0), (7, 1.0, 6.0, 0.5, 20.0)])
    markers, shown = mod.group_markers(first, set(), 1.8, ids)
    assert shown == {2 ** 64 - 1, 7} and len(markers.markers) == 4
    second = _group_array([(7, 1.0, 6.5, 0.5, 20.0), (8, 2.0, 6.5, 0.5, 30.0)])
    markers, shown = mod.group_markers(second, shown, 1.8, ids)
    added = sorted(m.id for m in markers.markers if m.action == m.ADD and m.ns == mod.NS_GROUPS)
    deleted = [m.id for m in markers.markers if m.action == m.DELETE and m.ns == mod.NS_GROUPS]
    assert added == [7, 8] and deleted == [2 ** 31 - 1] and shown == {7, 8}
    assert 2 ** 64 - 1 not in ids  # released once deleted


_IDS = st.one_of(st.integers(0, 10), st.integers(0, 2 ** 64 - 1), st.sampled_from([2 ** 31 - 1, 2 ** 31, 2 ** 32 + 1]))
_COORD = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-50, 50))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(st.tuples(_IDS, _COORD, _COORD, _COORD, _COORD), max_size=6, unique_by=lambda t: t[0]),
                min_size=1, max_size=4))
def test_any_group_stream_gives_finite_unique_markers(messages: list[list[tuple[int, float, float, float, float]]]
                                                      ) -> None:
    mod = _markers_module()
    ids = mod.MarkerIds()
    shown: set[int] = set()
    live: dict[int, int] = {}  # marker id -> group id, as a viewer would hold them
    for groups in messages:
        markers, shown = mod.group_markers(_group_array(groups), shown, 1.8, ids)
        for m in markers.markers:
            assert 0 <= m.id < 2 ** 31 and _finite_marker(m)
            if m.ns != mod.NS_GROUPS:
                continue
            if m.action == m.DELETE:
                live.pop(m.id, None)
            else:
                gid = next(g for g in groups if str(g[0]) == next(
                    t.text for t in markers.markers if t.ns == mod.NS_IDS and t.id == m.id and t.action == t.ADD))[0]
                assert live.get(m.id, gid) == gid  # no marker id is shared by two groups
                live[m.id] = gid
        assert set(live.values()) == shown


# --- parameters ---------------------------------------------------------------------------------------------------

_HUGE = st.sampled_from([10 ** 400, -(10 ** 400), 2 ** 63, -(2 ** 63) - 1])
_ANY = st.one_of(st.none(), st.booleans(), st.integers(), _HUGE, st.floats(), st.text(max_size=5), st.binary(max_size=3),
                 st.lists(st.one_of(st.integers(), _HUGE, st.floats(), st.text(max_size=3)), max_size=3))


@settings(max_examples=300, deadline=None)
@given(_ANY, st.sampled_from([0, 1, 2, 3, 4]))
def test_any_value_for_any_spec_is_checked_or_refused_by_name(value: Any, which: int) -> None:
    spec = [ParamSpec('d', 0.5, 'a fraction', minimum=0.0, maximum=1.0),
            ParamSpec('n', 3, 'a count', minimum=1),
            ParamSpec('s', 'a', 'a choice', choices=('a', 'b')),
            ParamSpec('arr', (0.5, 0.6), 'fractions', minimum=0.0, maximum=1.0),
            ParamSpec('u', 1.0, 'a rate, unbounded')][which]
    try:
        checked = spec.check(value)
    except ConfigError as exc:
        assert str(exc).startswith(spec.name)
        return
    for v in checked if isinstance(checked, list) else [checked]:
        assert not isinstance(v, float) or math.isfinite(v)
        assert not isinstance(v, int) or -2 ** 63 <= v < 2 ** 63
