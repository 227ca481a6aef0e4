"""The detector node with the ``onnx`` backend and the ``recorded`` backend, in its own process over DDS.

The ONNX models are built in the test (yolo_onnx_models.py). ROS_DOMAIN_IDs 221-229 belong to this file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import Processes
from sensor_msgs.msg import Image
from test_detector_node import RELIABLE, Driver, H, W, driver, raw_msg, stamp, start_node, stop  # noqa: F401 - driver: a fixture
from yolo_onnx_models import box_finder_model, constant_model
from zone_group_msgs.msg import ImageBox, PedestrianArray
from zone_group_msgs.msg import Pedestrian as PedestrianMsg

DOMAIN = 221  # this file uses 221-229


@pytest.mark.parametrize('driver', [DOMAIN], indirect=True)
def test_onnx_backend_publishes_the_models_boxes_in_image_pixels(processes: Processes, driver: Driver,  # noqa: F811 - fixture
                                                                  tmp_path: Path) -> None:
    model = box_finder_model(tmp_path / 'finder.onnx', 'yolov8', size=None, num_classes=1)  # dynamic H, W
    proc = start_node(processes, DOMAIN, 'backend:=onnx', f'weights_path:={model}', 'input_size:=320',
                      'keyframe_interval:=1', 'qos_reliability:=reliable', 'qos_depth:=20',
                      'diagnostics_period:=0.5', 'class_names:=[walker]', 'classes:=[walker]')
    pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    driver.wait_for_node(pub, proc)
    rects = [(40, 60, 140, 250), (300, 20, 460, 120)]
    for i, (x1, y1, x2, y2) in enumerate(rects):
        img = np.zeros((H, W, 3), np.uint8)
        img[y1:y2, x1:x2] = (0, 0, 255)
        pub.publish(raw_msg(i, img))
        assert driver.spin_until(lambda i=i: len(driver.pedestrians) == i + 1, 60.0), f'no pedestrians for image {i}'
    assert [stamp(m) for m in driver.pedestrians] == [stamp(raw_msg(i, np.zeros((1, 1, 3)))) for i in range(2)]
    gain = 320 / W  # 480x270 into 320x320: one model pixel is 1.5 image pixels
    for msg, (x1, y1, x2, y2) in zip(driver.pedestrians, rects):
        assert (msg.image_width, msg.image_height) == (W, H)
        [p] = msg.pedestrians
        assert p.class_name == 'walker' and p.score == pytest.approx(0.9)
        assert (p.box.x, p.box.y, p.box.x + p.box.width, p.box.y + p.box.height) == pytest.approx(
            (x1, y1, x2, y2), abs=1.5 / gain + 0.5)
    assert driver.spin_until(lambda: bool(driver.diagnostics)
                             and driver.last_diagnostics()['keyframes_published'] == '2', 30.0)
    assert driver.last_diagnostics()['backend'] == 'onnx'
    assert proc.poll() is None, 'the node died'
    stop(proc)


def _wrong_shape(tmp: Path) -> Path:
    return constant_model(tmp / 'wrong.onnx', np.zeros((1, 84), np.float32))


@pytest.mark.parametrize(('params', 'reason'), [
    (lambda t: ['weights_path:=/nonexistent/yolo11n.onnx'], 'ONNX model file /nonexistent/yolo11n.onnx does not exist'),
    (lambda t: [f'weights_path:={_wrong_shape(t)}'], 'wrong.onnx: output shape [1, 84] is not a detection output'),
    (lambda t: [f'weights_path:={(t / "x.onnx").write_text("no") and t / "x.onnx"}'], 'as an ONNX model'),
    (lambda t: [], 'the onnx backend needs weights_path'),
    (lambda t: ['device:=gpu'], "device must be cpu, cuda, cuda:<index>, tensorrt or tensorrt:<index>, got 'gpu'"),
    (lambda t: ['layout:=yolov5'], "layout must be one of auto, yolov8, end2end, got 'yolov5'"),
    (lambda t: ['nms_iou:=nan'], 'nms_iou must be finite, got nan'),
], ids=['missing', 'wrong-shape', 'not-onnx', 'no-path', 'device', 'layout', 'nan'])
def test_onnx_start_up_errors_exit_with_the_reason(processes: Processes, tmp_path: Path, params, reason: str) -> None:
    proc = start_node(processes, DOMAIN + 1, 'backend:=onnx', *params(tmp_path))
    _, err = proc.communicate(timeout=90)
    assert proc.returncode == 1, err
    assert 'detector_node: error: ' in err and reason in err, err
    assert 'Traceback' not in err


@pytest.mark.parametrize('driver', [DOMAIN + 2], indirect=True)
def test_recorded_backend_republishes_any_pedestrian_topic(processes: Processes, driver: Driver) -> None:  # noqa: F811 - fixture
    proc = start_node(processes, DOMAIN + 2, 'backend:=recorded', 'keyframe_interval:=1',
                      'qos_reliability:=reliable', 'ground_truth_wait:=3.0', 'score_threshold:=0.5')
    image_pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    det_pub = driver.node.create_publisher(PedestrianArray, '/public_detections/pedestrians', RELIABLE)
    driver.wait_for_node(image_pub, proc)
    assert driver.spin_until(lambda: det_pub.get_subscription_count() >= 1, 30.0)
    small = np.zeros((H, W, 3), np.uint8)
    dets = raw_msg(0, small)  # for its header
    array = PedestrianArray(header=dets.header, image_width=W, image_height=H)
    array.pedestrians = [PedestrianMsg(id=k, box=ImageBox(x=50.0 * k, y=20.0, width=30.0, height=80.0),
                                       score=s, class_name='person', visibility=-1.0)
                         for k, s in enumerate([0.9, 0.3, 0.7])]
    det_pub.publish(array)
    driver.spin_until(lambda: False, 0.3)
    image_pub.publish(raw_msg(0, small))
    assert driver.spin_until(lambda: len(driver.pedestrians) == 1, 30.0)
    [msg] = driver.pedestrians
    assert stamp(msg) == stamp(dets) and msg.header.frame_id == 'camera_optical'
    assert [(p.id, p.box.x, p.score) for p in msg.pedestrians] == [(0, 0.0, pytest.approx(0.9)),
                                                                   (2, 100.0, pytest.approx(0.7))]
    _, err = stop(proc)
    assert 'detecting with recorded pedestrians from /public_detections/pedestrians' in err
