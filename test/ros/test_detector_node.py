"""The detector node in its own process over DDS: one PedestrianArray per keyframe, bad images, ground truth.

The test plays the camera (raw and compressed images) and the bag's /ground_truth/pedestrians, and listens on
/pedestrians and /diagnostics. Keyframes are answered before the next is sent, so that no keyframe is skipped
because the detector is busy (the machine is slow and shared).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import CompressedImage, Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import ImageBox, PedestrianArray  # noqa: E402
from zone_group_msgs.msg import Pedestrian as PedestrianMsg  # noqa: E402

from zone_group_ros.datasets.synth_render import draw_person  # noqa: E402
from zone_group_ros.datasets.synth_scene import WIDTH_RATIO, Look, PersonState  # noqa: E402
from zone_group_ros.sensors.images import encode_compressed  # noqa: E402
from zone_group_ros.types import Box  # noqa: E402

DOMAIN = 150  # this file uses 150-157
W, H = 480, 270
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


def people_image(shift: int = 0) -> np.ndarray:
    """Three drawn walkers 130-160 px tall on a plain street (HOG finds them)."""
    img = np.full((H, W, 3), 150, np.uint8)
    img[150:] = (110, 120, 120)
    for i, (x, h, side_view) in enumerate([(75, 150, False), (225, 130, True), (350, 160, False)]):
        box = Box(x + shift, 240 - h, h * WIDTH_RATIO, h)
        look = Look(skin=(140, 170, 210), hair=(30, 30, 40), shirt=(40 + 60 * i, 60, 160), pants=(60, 50, 40),
                    shoes=(20, 20, 20), phase0=0.3 * i, build=1.0)
        draw_person(img, PersonState(i, 0, 0.0, 5.0, 1.7, side_view, 1, 0.5 * i, look, box, box, 1.0))
    return img


def header(i: int) -> Header:
    h = Header(frame_id='camera_optical')
    h.stamp.sec, h.stamp.nanosec = 2000 + i // 10, (i % 10) * 100_000_000
    return h


def stamp(msg: Any) -> tuple[int, int]:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)


def raw_msg(i: int, image: np.ndarray) -> Image:
    msg = Image(header=header(i), height=image.shape[0], width=image.shape[1], encoding='bgr8', is_bigendian=0,
                step=image.shape[1] * 3)
    msg.data = image.tobytes()
    return msg


def compressed_msg(i: int, image: np.ndarray) -> CompressedImage:
    msg = CompressedImage(header=header(i), format='jpeg')
    msg.data = encode_compressed(image, 'jpeg')
    return msg


class Driver:
    """The test's own node on the test's DDS domain."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('detector_test_driver', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.pedestrians: list[PedestrianArray] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.node.create_subscription(PedestrianArray, '/pedestrians', self.pedestrians.append, RELIABLE)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return cond()

    def wait_for_node(self, publisher: Any, proc: Any, timeout: float = 90.0) -> None:
        ok = self.spin_until(lambda: publisher.get_subscription_count() >= 1
                             and self.node.count_publishers('/pedestrians') >= 1, timeout)
        assert ok, f'detector node not discovered; it says: {stop(proc)[1] if proc.poll() is None else proc.stderr.read()}'
        self.spin_until(lambda: False, 1.0)  # let our subscriptions match too

    def last_diagnostics(self) -> dict[str, str]:
        status = self.diagnostics[-1].status[0]
        return {kv.key: kv.value for kv in status.values} | {'_level': str(status.level[0]),
                                                             '_message': status.message, '_name': status.name}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def driver(request: pytest.FixtureRequest) -> Iterator[Driver]:
    d = Driver(request.param)
    try:
        yield d
    finally:
        d.close()


def start_node(processes: Processes, domain: int, *params: str) -> Any:
    args = [str(VENV_BIN / 'detector_node'), '--ros-args']
    for p in params:
        args += ['-p', p]
    return processes.start(args, ros_env(domain))


def stop(proc: Any) -> tuple[str, str]:
    """SIGINT the node and return its (stdout, stderr)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    return proc.communicate(timeout=30)


@pytest.mark.parametrize('driver', [DOMAIN], indirect=True)
def test_raw_images_hog_keyframes_and_bad_images(processes: Processes, driver: Driver) -> None:
    proc = start_node(processes, DOMAIN, 'backend:=hog', 'keyframe_interval:=3', 'qos_reliability:=reliable',
                      'qos_depth:=50', 'diagnostics_period:=0.5')
    pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    driver.wait_for_node(pub, proc)

    bad_length = raw_msg(90, people_image())
    bad_length.data = bad_length.data[:-5]
    bad_encoding = raw_msg(91, people_image())
    bad_encoding.encoding = 'nv12'  # planar 4:2:0: not decoded
    n_frames = 8
    for i in range(n_frames):
        pub.publish(raw_msg(i, people_image(shift=2 * i)))
        if i == 1:
            pub.publish(bad_length)  # dropped, and not counted as a frame: frame 3 is still a keyframe
        if i == 4:
            pub.publish(bad_encoding)
        if i % 3 == 0:
            assert driver.spin_until(lambda i=i: len(driver.pedestrians) == i // 3 + 1, 90.0), \
                f'no pedestrians for keyframe {i}'
        else:
            driver.spin_until(lambda: False, 0.05)
    driver.spin_until(lambda: False, 1.5)

    assert [stamp(m) for m in driver.pedestrians] == [stamp(raw_msg(i, people_image())) for i in (0, 3, 6)]
    for m in driver.pedestrians:
        assert m.header.frame_id == 'camera_optical'
        assert (m.image_width, m.image_height) == (W, H)
        assert len(m.pedestrians) >= 3
        assert [p.id for p in m.pedestrians] == list(range(len(m.pedestrians)))
        assert all(p.class_name == 'person' for p in m.pedestrians)
        feet = sorted(p.box.y + p.box.height for p in m.pedestrians[:3])
        assert feet == pytest.approx([240.0] * 3, abs=12.0)

    assert driver.spin_until(lambda: bool(driver.diagnostics)
                             and driver.last_diagnostics()['frames'] == str(n_frames), 30.0)
    diag = driver.last_diagnostics()
    assert diag['_name'] == '/detector_node: detection'
    assert diag['backend'] == 'hog' and diag['image_topic'] == '/camera/image_raw'
    assert (diag['keyframes'], diag['keyframes_published'], diag['dropped_images']) == ('3', '3', '2')
    assert diag['skipped_keyframes_busy'] == '0' and diag['image_publishers'] == '1'
    assert float(diag['detect_latency_ms_mean']) > 0.0
    assert float(diag['detections_per_keyframe']) >= 3.0

    # parameters: rejected with a reason, or taken at run time
    client = driver.node.create_client(SetParameters, '/detector_node/set_parameters')
    assert client.wait_for_service(timeout_sec=30.0)

    def set_param(name: str, value: ParameterValue) -> Any:
        future = client.call_async(SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)]))
        assert driver.spin_until(future.done, 30.0)
        return future.result().results[0]

    bad = set_param('keyframe_interval', ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=0))
    # the descriptor's integer_range refuses it first (rclpy's reason), before the node's own check
    assert not bad.successful and bad.reason.startswith('Parameter keyframe_interval out of range. Min: 1,')
    startup = set_param('backend', ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='ssdlite'))
    assert not startup.successful and startup.reason == 'Trying to set a read-only parameter: backend.'
    choice = set_param('layout', ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='x'))
    assert not choice.successful and 'read-only' in choice.reason
    ok = set_param('max_detections', ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=1))
    assert ok.successful
    pub.publish(raw_msg(n_frames, people_image()))  # frame 8: not a keyframe
    pub.publish(raw_msg(n_frames + 1, people_image()))  # frame 9: keyframe, now with one pedestrian at most
    assert driver.spin_until(lambda: len(driver.pedestrians) == 4, 90.0)
    assert stamp(driver.pedestrians[3]) == stamp(raw_msg(n_frames + 1, people_image()))
    assert len(driver.pedestrians[3].pedestrians) == 1

    assert proc.poll() is None, 'the node died'
    _, err = stop(proc)
    assert 'dropped an image on /camera/image_raw (1 so far): data length 388795 does not match step 1440 x ' \
           'height 270 = 388800' in err


@pytest.mark.parametrize('driver', [DOMAIN + 1], indirect=True)
def test_compressed_images_ssdlite_and_undecodable_jpeg(processes: Processes, driver: Driver) -> None:
    proc = start_node(processes, DOMAIN + 1, 'backend:=ssdlite', 'input_type:=compressed', 'image_topic:=/cam',
                      'keyframe_interval:=2',
                      'qos_depth:=20', 'diagnostics_period:=0.5')
    pub = driver.node.create_publisher(CompressedImage, '/cam/compressed', RELIABLE)  # node: best effort
    driver.wait_for_node(pub, proc)
    broken = CompressedImage(header=header(80), format='jpeg')
    broken.data = b'\xff\xd8 not really a jpeg'
    n_frames = 5
    for i in range(n_frames):
        if i == 2:
            pub.publish(broken)
        pub.publish(compressed_msg(i, people_image()))
        if i % 2 == 0:
            assert driver.spin_until(lambda i=i: len(driver.pedestrians) == i // 2 + 1, 60.0), \
                f'no pedestrians for keyframe {i}'
        else:
            driver.spin_until(lambda: False, 0.1)
    assert driver.spin_until(lambda: bool(driver.diagnostics)
                             and driver.last_diagnostics()['frames'] == str(n_frames), 30.0)
    assert [stamp(m) for m in driver.pedestrians] == [stamp(raw_msg(i, people_image())) for i in (0, 2, 4)]
    assert all((m.image_width, m.image_height) == (W, H) for m in driver.pedestrians)
    diag = driver.last_diagnostics()
    assert (diag['backend'], diag['image_topic'], diag['dropped_images']) == ('ssdlite', '/cam/compressed', '1')
    assert proc.poll() is None, 'the node died'
    _, err = stop(proc)
    assert ("dropped an image on /cam/compressed (1 so far): cannot decode compressed image (format 'jpeg', "
            f"{len(broken.data)} bytes)") in err


def gt_array(i: int, n: int) -> PedestrianArray:
    msg = PedestrianArray(header=header(i), image_width=0, image_height=0)
    msg.header.frame_id = 'ground_truth'
    msg.pedestrians = [PedestrianMsg(id=100 * i + k, box=ImageBox(x=10.0 * k, y=20.0, width=30.0, height=80.0),
                                     score=1.0, class_name='1', visibility=0.5) for k in range(n)]
    return msg


@pytest.mark.parametrize('driver', [DOMAIN + 2], indirect=True)
def test_ground_truth_backend_matches_stamps(processes: Processes, driver: Driver) -> None:
    proc = start_node(processes, DOMAIN + 2, 'backend:=ground_truth', 'keyframe_interval:=2',
                      'qos_reliability:=reliable', 'qos_depth:=50', 'ground_truth_wait:=3.0',
                      'diagnostics_period:=0.5')
    image_pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    gt_pub = driver.node.create_publisher(PedestrianArray, '/ground_truth/pedestrians', RELIABLE)
    driver.wait_for_node(image_pub, proc)
    assert driver.spin_until(lambda: gt_pub.get_subscription_count() >= 1, 30.0)
    small = np.zeros((H, W, 3), np.uint8)

    gt_pub.publish(gt_array(0, 2))                   # keyframe 0: truth before the image
    driver.spin_until(lambda: False, 0.3)
    image_pub.publish(raw_msg(0, small))
    assert driver.spin_until(lambda: len(driver.pedestrians) == 1, 30.0)
    gt_pub.publish(gt_array(1, 4))                   # frame 1 is no keyframe: its truth is never published
    image_pub.publish(raw_msg(1, small))
    image_pub.publish(raw_msg(2, small))             # keyframe 2: truth after the image
    driver.spin_until(lambda: False, 0.3)
    gt_pub.publish(gt_array(2, 3))
    assert driver.spin_until(lambda: len(driver.pedestrians) == 2, 30.0)
    image_pub.publish(raw_msg(3, small))
    image_pub.publish(raw_msg(4, small))             # keyframe 4: no truth at all -> nothing, counted
    gt_pub.publish(gt_array(5, 1))                   # a stamp no keyframe has
    assert driver.spin_until(lambda: bool(driver.diagnostics)
                             and driver.last_diagnostics()['ground_truth_missing'] == '1', 30.0)
    driver.spin_until(lambda: False, 0.5)

    assert [stamp(m) for m in driver.pedestrians] == [stamp(gt_array(0, 0)), stamp(gt_array(2, 0))]
    first, second = driver.pedestrians
    assert first.header.frame_id == 'camera_optical'  # the image's header, not the truth's
    assert (first.image_width, first.image_height) == (W, H)
    assert [p.id for p in first.pedestrians] == [0, 1]
    assert [p.id for p in second.pedestrians] == [200, 201, 202]
    assert [(p.box.x, p.box.width, p.class_name, p.visibility) for p in second.pedestrians] == [
        (0.0, 30.0, '1', 0.5), (10.0, 30.0, '1', 0.5), (20.0, 30.0, '1', 0.5)]
    diag = driver.last_diagnostics()
    assert (diag['backend'], diag['frames'], diag['keyframes'], diag['keyframes_published']) == (
        'ground_truth', '5', '3', '2')
    _, err = stop(proc)
    assert 'no /ground_truth/pedestrians array with stamp 2000.400000000 within 3.0 s of keyframe 4' in err


@pytest.mark.parametrize('driver', [DOMAIN + 3], indirect=True)
def test_warns_on_no_publisher_and_incompatible_qos(processes: Processes, driver: Driver) -> None:
    proc = start_node(processes, DOMAIN + 3, 'backend:=hog', 'qos_reliability:=reliable',
                      'no_publisher_warning_after:=1.0', 'diagnostics_period:=0.5')
    assert driver.spin_until(lambda: bool(driver.diagnostics), 90.0), 'no diagnostics'
    assert driver.spin_until(lambda: driver.last_diagnostics()['_message'] == 'no image publisher', 30.0)
    assert driver.last_diagnostics()['_level'] == '1'  # WARN
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    driver.node.create_publisher(Image, '/camera/image_raw', best_effort)  # a reliable subscriber cannot match it
    assert driver.spin_until(lambda: driver.last_diagnostics()['incompatible_qos_publishers'] == '1', 30.0)
    _, err = stop(proc)
    assert 'no publisher on /camera/image_raw (none seen yet); check image_topic and input_type (this node ' \
           'subscribes Image)' in err
    assert 'a publisher on /camera/image_raw has incompatible QoS' in err
    assert 'set qos_reliability to match the camera' in err


def test_bad_start_up_parameter_exits_with_the_reason(processes: Processes) -> None:
    proc = start_node(processes, DOMAIN + 4, 'backend:=yolo')
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert 'detector_node: error: backend must be one of fasterrcnn, hog, onnx, ssdlite, zone_hog, ground_truth, ' \
           "recorded, vision_msgs, got 'yolo'" in err


@pytest.mark.parametrize(('config', 'backend'), [('synthetic', 'hog'), ('mot17', 'ssdlite'), ('kitti', 'ssdlite')])
def test_shipped_parameter_files_start_the_node(processes: Processes, config: str, backend: str) -> None:
    from conftest import REPO

    proc = processes.start([str(VENV_BIN / 'detector_node'), '--ros-args', '--params-file',
                            str(REPO / 'config' / f'{config}.yaml')], ros_env(DOMAIN + 5))
    deadline = time.monotonic() + 60.0
    line = ''
    while time.monotonic() < deadline and proc.poll() is None:
        line = proc.stderr.readline()
        if 'detecting with' in line:
            break
    # The shipped files are for bag replays: reliable, so that a loaded machine loses no image.
    assert f'detecting with backend {backend} on /camera/image_raw/compressed (reliable), keyframe every 10 ' \
           'images, publishing /pedestrians' in line, line
    stop(proc)


@pytest.mark.parametrize('driver', [DOMAIN + 6], indirect=True)
def test_keyframes_arriving_while_busy_are_skipped_and_counted(processes: Processes, driver: Driver) -> None:
    """keyframe_interval 1 and a burst of images: HOG (~0.1 s an image here) cannot keep up; every frame is
    counted, each keyframe is either published or skipped, and the node keeps going."""
    proc = start_node(processes, DOMAIN + 6, 'backend:=hog', 'keyframe_interval:=1', 'qos_reliability:=reliable',
                      'qos_depth:=50', 'diagnostics_period:=0.5')
    pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    driver.wait_for_node(pub, proc)
    n_frames = 12
    for i in range(n_frames):
        pub.publish(raw_msg(i, people_image()))

    def settled() -> bool:
        if not driver.diagnostics:
            return False
        d = driver.last_diagnostics()
        return d['frames'] == str(n_frames) and \
            int(d['keyframes_published']) + int(d['skipped_keyframes_busy']) == n_frames
    assert driver.spin_until(settled, 90.0), driver.last_diagnostics() if driver.diagnostics else 'no diagnostics'
    diag = driver.last_diagnostics()
    assert int(diag['skipped_keyframes_busy']) >= 1
    assert driver.spin_until(lambda: len(driver.pedestrians) == int(diag['keyframes_published']), 30.0)
    assert stamp(driver.pedestrians[0]) == stamp(raw_msg(0, people_image()))  # the first is never skipped
    assert proc.poll() is None, 'the node died'
    _, err = stop(proc)
    assert 'the detector is still busy with an earlier one (1 skipped so far); raise keyframe_interval or use a ' \
           'faster backend' in err


@pytest.mark.parametrize('driver', [DOMAIN + 7], indirect=True)
def test_sigint_during_a_detection_still_publishes_it(processes: Processes, driver: Driver) -> None:
    """Ctrl-C right after a keyframe: the node finishes the detection in flight and waits until it is
    acknowledged before it exits (rclpy's own handler would shut the context down and lose it)."""
    proc = start_node(processes, DOMAIN + 7, 'backend:=hog', 'keyframe_interval:=1', 'qos_reliability:=reliable',
                      'qos_depth:=50')
    pub = driver.node.create_publisher(Image, '/camera/image_raw', RELIABLE)
    driver.wait_for_node(pub, proc)
    pub.publish(raw_msg(0, people_image()))
    assert pub.wait_for_all_acked(Duration(seconds=10.0))  # in the node's queue, maybe not yet taken
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)  # Ctrl-C under ros2 launch arrives twice (terminal and launch): one request
    assert driver.spin_until(lambda: len(driver.pedestrians) >= 1, 30.0), stop(proc)[1][-2000:]
    assert stamp(driver.pedestrians[0]) == stamp(raw_msg(0, people_image()))
    assert len(driver.pedestrians[0].pedestrians) >= 1
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-2000:]
