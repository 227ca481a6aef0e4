"""The tracker node in its own process over DDS: one /pedestrian_groups message per image, stable ids.

The test plays camera and grouping node: it publishes images and, a few frames late (as a real detector +
grouping pipeline would), the keyframe GroupArrays, and listens on /pedestrian_groups and the debug image.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import VENV_BIN, Processes, own_node, ros_env, spin_until

rclpy = pytest.importorskip('rclpy')

from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from zone_group_msgs.msg import Group as GroupMsg  # noqa: E402
from zone_group_msgs.msg import GroupArray, ImageBox  # noqa: E402

DOMAIN = 170
W, H = 320, 240
N_FRAMES = 12
INTERVAL = 5
# keyframe -> the frame after which its groups are published (two frames late; the last one one frame late)
GROUPS_AFTER = {0: 2, 5: 7, 10: 11}
BAD_AFTER = 3  # a broken image (data shorter than step x height) is sent after this frame


def scene(i: int) -> np.ndarray:
    """Textured background, two textured people-sized rectangles walking right and left."""
    img = np.random.default_rng(0).integers(0, 60, (H, W, 3)).astype(np.uint8)
    a = np.random.default_rng(1).integers(150, 255, (60, 30, 3)).astype(np.uint8)
    b = np.random.default_rng(2).integers(100, 200, (50, 40, 3)).astype(np.uint8)
    img[90:150, 40 + 4 * i:70 + 4 * i] = a
    img[150:200, 240 - 3 * i:280 - 3 * i] = b
    return img


def truth_boxes(i: int) -> list[tuple[float, float, float, float]]:
    return [(40 + 4 * i, 90, 30, 60), (240 - 3 * i, 150, 40, 50)]


def header(i: int) -> Header:
    h = Header(frame_id='camera_optical')
    h.stamp.sec, h.stamp.nanosec = 1000 + i // 10, (i % 10) * 100_000_000
    return h


def image_msg(i: int) -> Image:
    img = scene(i)
    msg = Image(header=header(i), height=H, width=W, encoding='bgr8', is_bigendian=0, step=W * 3)
    msg.data = img.tobytes()
    return msg


def groups_msg(k: int, reverse: bool) -> GroupArray:
    groups = [GroupMsg(id=j, box=ImageBox(x=float(x), y=float(y), width=float(w), height=float(h)),
                       member_ids=[2 * j, 2 * j + 1], zone=j, source=GroupMsg.SOURCE_DETECTED)
              for j, (x, y, w, h) in enumerate(truth_boxes(k))]
    if reverse:  # the grouping node numbers groups afresh on every keyframe: ids 0..K-1 in any order
        groups = [GroupMsg(id=j, box=g.box, member_ids=g.member_ids, zone=g.zone, source=g.source)
                  for j, g in enumerate(reversed(groups))]
    return GroupArray(header=header(k), method='z-dbscan', keyframe=True, image_width=W, image_height=H,
                      groups=groups)


@pytest.fixture
def driver() -> Iterator[object]:
    with own_node(DOMAIN, 'tracker_test_driver') as pair:
        yield pair


def start_images_and_output(own: object, ex: object) -> tuple[object, list[GroupArray]]:
    """Reliable image publisher and /pedestrian_groups subscription, once the tracker node is matched."""
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    image_pub = own.create_publisher(Image, '/camera/image_raw', reliable)  # type: ignore[attr-defined]
    received: list[GroupArray] = []
    own.create_subscription(GroupArray, '/pedestrian_groups', received.append, reliable)  # type: ignore[attr-defined]
    assert spin_until(ex, lambda: image_pub.get_subscription_count() >= 1
                      and own.count_publishers('/pedestrian_groups') >= 1, 60.0)  # type: ignore[attr-defined]
    time.sleep(1.0)
    return image_pub, received


def test_one_message_per_image_with_stable_ids(processes: Processes, driver: object) -> None:
    node, executor = driver  # type: ignore[misc]
    proc = processes.start(
        [str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=100',
         '-p', f'keyframe_interval:={INTERVAL}', '-p', 'tracker:=kcf', '-p', 'keyframe_wait_timeout:=60.0', '-p', 'max_latency:=0.0',
         '-p', 'publish_debug_image:=true'],
        ros_env(DOMAIN))
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    image_pub = node.create_publisher(Image, '/camera/image_raw', reliable)
    groups_pub = node.create_publisher(GroupArray, '/keyframe_groups', 10)
    received: list[GroupArray] = []
    debug: list[Image] = []
    node.create_subscription(GroupArray, '/pedestrian_groups', received.append, reliable)
    node.create_subscription(Image, '/pedestrian_groups/debug_image', debug.append, qos_profile_sensor_data)
    params = node.create_client(SetParameters, '/tracker_node/set_parameters')

    assert spin_until(executor, lambda: image_pub.get_subscription_count() >= 1
                      and groups_pub.get_subscription_count() >= 1
                      and node.count_publishers('/pedestrian_groups') >= 1, 60.0), \
        f'tracker node not discovered; it says: {proc.stderr.read() if proc.poll() is not None else "(running)"}'
    time.sleep(1.0)  # let the reverse direction (our subscriptions) match too
    spin_until(executor, lambda: False, 0.5)

    for i in range(N_FRAMES):
        image_pub.publish(image_msg(i))
        spin_until(executor, lambda: False, 0.05)
        if i == BAD_AFTER:
            bad = image_msg(i)
            bad.header = header(50)  # its own stamp, later than every good frame: no output may carry it
            bad.data = bad.data[:-7]
            image_pub.publish(bad)
        for k, after in GROUPS_AFTER.items():
            if after == i:
                groups_pub.publish(groups_msg(k, reverse=(k == INTERVAL)))
    assert spin_until(executor, lambda: len(received) >= N_FRAMES and len(debug) >= 1, 90.0), \
        f'only {len(received)} messages'
    spin_until(executor, lambda: False, 1.0)  # nothing more may come (frame 11 waits for no keyframe)

    stamps = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in received]
    want = [(header(i).stamp.sec, header(i).stamp.nanosec) for i in range(N_FRAMES)]
    # frames 10 and 11 start the third keyframe period: 10 was answered after 11, so all 12 are out
    assert stamps == want
    assert [m.keyframe for m in received] == [i % INTERVAL == 0 for i in range(N_FRAMES)]
    assert all(m.header.frame_id == 'camera_optical' and m.method == 'z-dbscan' for m in received)
    assert [len(m.groups) for m in received] == [2] * N_FRAMES

    def id_of(msg: GroupArray, truth_x: float) -> int:
        return min(msg.groups, key=lambda g: abs(g.box.x - truth_x)).id

    first = [id_of(received[0], x) for x, *_ in truth_boxes(0)]
    assert sorted(first) == [0, 1]
    for i in range(N_FRAMES):  # the walker that started left keeps its id through both later keyframes
        assert [id_of(received[i], x) for x, *_ in truth_boxes(i)] == first, i
    assert {g.source for g in received[0].groups} == {GroupMsg.SOURCE_DETECTED}
    assert {g.source for g in received[3].groups} == {GroupMsg.SOURCE_TRACKED}
    walker = next(g for g in received[4].groups if g.id == first[0])
    assert walker.age_frames == 4 and walker.age_sec == pytest.approx(0.4)
    assert walker.velocity_x > 0 and abs(walker.box.x - truth_boxes(4)[0][0]) < 6
    assert debug[0].encoding == 'bgr8' and (debug[0].width, debug[0].height) == (W, H)

    # parameters: bad values are rejected with the reason, good ones accepted
    assert params.wait_for_service(timeout_sec=30.0)

    def set_param(name: str, value: ParameterValue) -> object:
        future = params.call_async(SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)]))
        assert spin_until(executor, future.done, 30.0)
        return future.result().results[0]

    bad_scale = set_param('scale', ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.5))
    assert not bad_scale.successful and bad_scale.reason.startswith('Parameter scale out of range')  # rclpy's
    zero = set_param('scale', ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0))
    assert not zero.successful and zero.reason == 'scale must be in (0, 1], got 0.0'  # the open end: the spec's
    topic = set_param('image_topic', ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='/x'))
    assert not topic.successful and topic.reason == 'Trying to set a read-only parameter: image_topic.'
    ok = set_param('tracker', ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='csrt'))
    assert ok.successful
    assert proc.poll() is None
    proc.send_signal(2)
    _, err = proc.communicate(timeout=30)
    assert 'dropped an image (1 so far): data length 230393 does not match step 960 x height 240 = 230400' in err


def test_compressed_input_and_track_individuals(processes: Processes) -> None:
    """JPEG images on <image_topic>/compressed; member boxes from /pedestrians, which may come after the groups."""
    import cv2
    from sensor_msgs.msg import CompressedImage
    from zone_group_msgs.msg import Pedestrian as PedestrianMsg
    from zone_group_msgs.msg import PedestrianArray

    n_frames, interval = 6, 3
    proc = processes.start(
        [str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'input_type:=compressed', '-p', 'image_topic:=/cam',
         '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=50', '-p', f'keyframe_interval:={interval}',
         '-p', 'tracker:=kcf', '-p', 'track_individuals:=true', '-p', 'keyframe_wait_timeout:=60.0',
         '-p', 'max_latency:=0.0'],
        ros_env(DOMAIN + 1))
    with own_node(DOMAIN + 1, 'tracker_test_driver2') as (own, ex):
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        image_pub = own.create_publisher(CompressedImage, '/cam/compressed', reliable)
        groups_pub = own.create_publisher(GroupArray, '/keyframe_groups', 10)
        peds_pub = own.create_publisher(PedestrianArray, '/pedestrians', 10)
        received: list[GroupArray] = []
        own.create_subscription(GroupArray, '/pedestrian_groups', received.append, reliable)
        assert spin_until(ex, lambda: image_pub.get_subscription_count() >= 1
                          and peds_pub.get_subscription_count() >= 1
                          and own.count_publishers('/pedestrian_groups') >= 1, 60.0)
        time.sleep(1.0)

        def peds_msg(k: int) -> PedestrianArray:
            peds = [PedestrianMsg(id=10 + j, box=ImageBox(x=float(x), y=float(y), width=float(w), height=float(h)),
                                  score=1.0, class_name='person', visibility=1.0)
                    for j, (x, y, w, h) in enumerate(truth_boxes(k))]
            return PedestrianArray(header=header(k), image_width=W, image_height=H, pedestrians=peds)

        def one_group(k: int) -> GroupArray:  # both walkers in one group: its box is the union of theirs
            (ax, ay, aw, ah), (bx, by, bw, bh) = truth_boxes(k)
            x1, y1, x2, y2 = min(ax, bx), min(ay, by), max(ax + aw, bx + bw), max(ay + ah, by + bh)
            grp = GroupMsg(id=0, box=ImageBox(x=float(x1), y=float(y1), width=float(x2 - x1), height=float(y2 - y1)),
                           member_ids=[10, 11], zone=0)
            return GroupArray(header=header(k), method='kmeans', keyframe=True, image_width=W, image_height=H,
                              groups=[grp])

        for i in range(n_frames):
            ok, jpeg = cv2.imencode('.jpg', scene(i), [cv2.IMWRITE_JPEG_QUALITY, 95])
            assert ok
            image_pub.publish(CompressedImage(header=header(i), format='jpeg', data=jpeg.tobytes()))
            spin_until(ex, lambda: False, 0.05)
            if i % interval == 1:
                k = i - 1
                if k == 0:  # pedestrians first, as the detector publishes them before the grouping node answers
                    peds_pub.publish(peds_msg(k))
                    groups_pub.publish(one_group(k))
                else:  # groups first: the node waits for the member boxes
                    groups_pub.publish(one_group(k))
                    spin_until(ex, lambda: False, 0.3)
                    peds_pub.publish(peds_msg(k))
        assert spin_until(ex, lambda: len(received) >= n_frames, 90.0), f'only {len(received)} messages'
        assert [m.header.stamp.nanosec for m in received] == [header(i).stamp.nanosec for i in range(n_frames)]
        assert [m.keyframe for m in received] == [True, False, False, True, False, False]
        assert all(len(m.groups) == 1 and m.groups[0].id == 0 for m in received)
        # the union of the two tracked members: left edge follows walker b (moving left), right edge walker b too
        box = received[2].groups[0].box
        (ax, _, _, _), (bx, _, bw, _) = truth_boxes(2)
        assert abs(box.x - min(ax, bx)) < 6 and abs(box.x + box.width - (bx + bw)) < 6
        assert proc.poll() is None


def test_missing_keyframe_groups_are_waited_for_at_most_the_timeout(processes: Processes) -> None:
    """No grouping node at all: every image still gets its message once keyframe_wait_timeout has passed."""
    proc = processes.start(
        [str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=50',
         '-p', 'keyframe_interval:=4', '-p', 'tracker:=kcf', '-p', 'keyframe_wait_timeout:=0.5',
         '-p', 'max_latency:=0.0'],
        ros_env(DOMAIN + 2))
    with own_node(DOMAIN + 2, 'tracker_test_driver3') as (own, ex):
        image_pub, received = start_images_and_output(own, ex)
        for i in range(6):
            image_pub.publish(image_msg(i))
            spin_until(ex, lambda: False, 0.05)
        assert spin_until(ex, lambda: len(received) >= 6, 60.0), f'only {len(received)} messages'
        assert [m.header.stamp.nanosec for m in received] == [header(i).stamp.nanosec for i in range(6)]
        assert not any(m.keyframe or m.groups for m in received)
        proc.send_signal(2)
        _, err = proc.communicate(timeout=30)
        assert 'no groups for keyframe 0 after 0.5 s: tracking its frames with the previous groups' in err


def test_bad_start_up_parameter_exits_with_the_reason(processes: Processes) -> None:
    proc = processes.start([str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'output_qos_depth:=0'],
                           ros_env(DOMAIN + 3))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert 'tracker_node: error: output_qos_depth must be >= 1, got 0' in err


def test_frames_held_for_a_keyframe_are_published_at_shutdown(processes: Processes) -> None:
    """SIGINT while every frame waits for keyframe groups that never come (keyframe_wait_timeout 0): the node
    tracks them with the groups it has (none) and publishes one message per image before it exits."""
    proc = processes.start(
        [str(VENV_BIN / 'tracker_node'), '--ros-args', '-p', 'qos_reliability:=reliable', '-p', 'qos_depth:=50',
         '-p', 'keyframe_interval:=100', '-p', 'tracker:=kcf', '-p', 'keyframe_wait_timeout:=0.0',
         '-p', 'max_latency:=0.0'],
        ros_env(DOMAIN + 4))
    with own_node(DOMAIN + 4, 'tracker_test_driver5') as (own, ex):
        image_pub, received = start_images_and_output(own, ex)
        for i in range(5):
            image_pub.publish(image_msg(i))
        assert image_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10.0))
        assert not spin_until(ex, lambda: len(received) > 0, 1.0)  # held: frame 0 is a keyframe
        proc.send_signal(2)
        assert spin_until(ex, lambda: len(received) >= 5, 30.0), f'only {len(received)} messages'
        assert [m.header.stamp.nanosec for m in received] == [header(i).stamp.nanosec for i in range(5)]
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err[-2000:]
