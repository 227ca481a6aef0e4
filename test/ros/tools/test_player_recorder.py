"""Player and recorder over real DDS: bag -> ``zone-group play`` -> ``zone-group record`` -> bag.

Each test runs real processes on its own ROS_DOMAIN_ID (130-149 belong to these tests). The player waits
for the recorder's subscriptions (``--wait-subscribers 1``) before it plays, so nothing is lost to discovery.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import Processes, ros_env
from rosbags.rosbag2 import StoragePlugin, Writer
from test_bags_convert import make_sequence

from zone_group_ros.bags.convert import convert_sequence
from zone_group_ros.bags.reader import BagReader
from zone_group_ros.datasets.groups_csv import read_group_labels
from zone_group_ros.datasets.mot import open_mot_sequence
from zone_group_ros.errors import ConfigError
from zone_group_ros.ros.tools import bag_player_node, recorder

PY = sys.executable
TIMEOUT = 90


def payloads(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with BagReader(bag) as reader:
        for m in reader.messages():
            out.setdefault(m.topic, []).append(m.data)
    return out


@pytest.fixture
def source_bag(tmp_path: Path) -> Path:
    seq_dir = make_sequence(tmp_path / 'seq', frames=20, size=(320, 240))
    convert_sequence(open_mot_sequence(seq_dir), tmp_path / 'src', labels=read_group_labels(seq_dir / 'groups.csv'),
                     progress=False)
    return tmp_path / 'src'


def start_recorder(processes: Processes, env: dict[str, str], out: Path, topics: list[str],
                   *extra: str) -> subprocess.Popen[str]:
    return processes.start([PY, '-m', 'zone_group_ros.cli.main', 'record', '--topics', *topics, '--out', str(out),
                            *extra], env)


def play(env: dict[str, str], bag: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([PY, '-m', 'zone_group_ros.cli.main', 'play', str(bag), '--wait-subscribers', '1',
                           '--wait-timeout', '60', *extra], env=env, capture_output=True, text=True,
                          timeout=TIMEOUT, check=False)


def partial_count(bag: Path) -> int:
    """Messages readable so far in a bag being recorded (0 before the first flush)."""
    try:
        with BagReader(bag) as reader:
            return reader.message_count
    except Exception:  # noqa: BLE001  (not created or not flushed yet)
        return 0


def stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT) -> tuple[str, str]:
    time.sleep(1.0)  # let the last messages arrive (reliable QoS; the player has already published them)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    return out, err


def test_play_record_round_trip(tmp_path: Path, source_bag: Path, processes: Processes) -> None:
    env = ros_env(130)
    topics = sorted(payloads(source_bag))
    rec = start_recorder(processes, env, tmp_path / 'rec', topics)
    result = play(env, source_bag, '--rate', '4')
    assert result.returncode == 0, result.stderr
    assert 'played 80 messages' in result.stderr
    _, err = stop(rec, signal.SIGINT)
    assert rec.returncode == 0, err
    assert 'recorded 80 messages' in err
    assert payloads(tmp_path / 'rec') == payloads(source_bag)
    with BagReader(tmp_path / 'rec') as reader:
        assert not reader.truncated
        assert {t: i.msgtype for t, i in reader.topics.items()} == {
            '/camera/camera_info': 'sensor_msgs/msg/CameraInfo',
            '/camera/image_raw/compressed': 'sensor_msgs/msg/CompressedImage',
            '/ground_truth/groups': 'zone_group_msgs/msg/GroupArray',
            '/ground_truth/pedestrians': 'zone_group_msgs/msg/PedestrianArray',
        }
        from zone_group_ros.bags.typestore import message_definition

        assert reader.topics['/ground_truth/groups'].msgdef == message_definition('zone_group_msgs/msg/GroupArray')
        # recorded at 4x: 19 frame intervals of 40 ms take about 0.19 s (bag time = receive time)
        assert 0.1e9 < reader.duration_ns < 5e9


def test_sigterm_and_topic_selection(tmp_path: Path, source_bag: Path, processes: Processes) -> None:
    env = ros_env(131)
    rec = start_recorder(processes, env, tmp_path / 'rec', ['/ground_truth/groups'])
    result = play(env, source_bag, '--rate', '10', '--topics', '/ground_truth/groups', '--start', '0.4')
    assert result.returncode == 0, result.stderr
    _, err = stop(rec, signal.SIGTERM)
    assert 'recorded 10 messages' in err  # frames 11..20 are at or after 0.4 s
    assert payloads(tmp_path / 'rec') == {'/ground_truth/groups': payloads(source_bag)['/ground_truth/groups'][10:]}


def test_killed_recorder_leaves_a_playable_bag(tmp_path: Path, source_bag: Path, processes: Processes) -> None:
    env = ros_env(132)
    rec = start_recorder(processes, env, tmp_path / 'rec', ['/ground_truth/pedestrians'])
    assert play(env, source_bag, '--rate', '10', '--topics', '/ground_truth/pedestrians').returncode == 0
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and partial_count(tmp_path / 'rec') < 20:
        time.sleep(0.5)  # the recorder flushes every second
    rec.kill()
    rec.communicate(timeout=30)
    assert not (tmp_path / 'rec' / 'metadata.yaml').exists()
    with BagReader(tmp_path / 'rec') as reader:
        assert reader.truncated
        assert reader.message_count == 20
    # and the truncated bag plays: a second recorder gets every intact message
    rec2 = start_recorder(processes, env, tmp_path / 'rec2', ['/ground_truth/pedestrians'])
    result = play(env, tmp_path / 'rec', '--rate', '10')
    assert result.returncode == 0, result.stderr
    assert 'bag is damaged or incomplete' in result.stderr
    stop(rec2)
    assert payloads(tmp_path / 'rec2') == payloads(tmp_path / 'rec')


def test_bag_player_node_with_clock(tmp_path: Path, source_bag: Path, processes: Processes) -> None:
    env = ros_env(133)
    echo = processes.start([PY, '-m', 'zone_group_ros.cli.main', 'topic', 'echo', '/clock', 'rosgraph_msgs/msg/Clock',
                            '--count', '3', '--timeout', '60'], env)
    # /clock is no played topic, so wait_for_subscribers does not wait for the echo: see its subscription first (on a
    # loaded machine the echo started after the player had finished)
    seen = subprocess.run([PY, '-m', 'zone_group_ros.cli.main', 'topic', 'list', '--wait', '0', '--expect', '/clock',
                           '--timeout', '60'], env=env, capture_output=True, text=True, timeout=90, check=False)
    assert seen.returncode == 0, seen.stderr
    rec = start_recorder(processes, env, tmp_path / 'rec', ['/camera/camera_info'])
    node = subprocess.run(
        [PY, '-m', 'zone_group_ros.ros.tools.bag_player_node', '--ros-args', '-p', f'bag:={source_bag}',
         '-p', 'rate:=2.0', '-p', 'clock:=true', '-p', 'topics:=[/camera/camera_info]',
         '-p', 'wait_for_subscribers:=1', '-p', 'delay:=3.0'],
        env=env, capture_output=True, text=True, timeout=TIMEOUT, check=False)
    assert node.returncode == 0, node.stderr
    assert 'played 20 messages' in node.stderr
    stop(rec)
    assert len(payloads(tmp_path / 'rec')['/camera/camera_info']) == 20
    out, _ = echo.communicate(timeout=60)
    assert len(out.splitlines()) == 3
    assert '"clock": {"sec": 0, "nanosec"' in out.splitlines()[0]


def test_unknown_type_is_not_played(tmp_path: Path) -> None:
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/secret', 'secret_msgs/msg/Thing', msgdef='', rihs01='RIHS01_' + '0' * 64)
        writer.write(conn, 1, b'\x00\x01\x00\x00')
    result = subprocess.run([PY, '-m', 'zone_group_ros.cli.main', 'play', str(tmp_path / 'bag')], env=ros_env(134),
                            capture_output=True, text=True, timeout=TIMEOUT, check=False)
    assert result.returncode == 1
    assert 'skipping /secret: its type secret_msgs/msg/Thing is not installed here' in result.stderr
    assert 'none of the topics to play has an installed message type' in result.stderr


def test_play_errors(tmp_path: Path, source_bag: Path) -> None:
    (tmp_path / 'empty.mcap').write_bytes(b'')
    data = (source_bag / 'src.mcap').read_bytes()
    (tmp_path / 'cut.mcap').write_bytes(data[:data.find(b'/camera/camera_info') + 300])  # inside the first chunk
    from zone_group_ros.bags.writer import BagWriter

    with BagWriter(tmp_path / 'nothing') as bag:
        bag.add_topic('/chatter', 'std_msgs/msg/String')
    for argv, message in [
        ([str(tmp_path / 'empty.mcap')], 'empty.mcap: empty file, not a bag'),
        ([str(tmp_path / 'cut.mcap')], 'no message in the bag is intact'),
        ([str(tmp_path / 'nothing')], 'the bag has no message to play'),
        ([str(source_bag), '--start', '100'], 'played no message'),
        ([str(source_bag), '--rate', '0'], 'rate must be > 0, got 0.0'),
        ([str(source_bag), '--topics', '/nope'], 'no topic /nope in the bag'),
    ]:
        result = subprocess.run([PY, '-m', 'zone_group_ros.cli.main', 'play', *argv], env=ros_env(135),
                                capture_output=True, text=True, timeout=TIMEOUT, check=False)
        assert result.returncode == 1, argv
        assert 'zone-group play: error: ' in result.stderr and message in result.stderr, result.stderr


def test_player_parameter_validation() -> None:
    values = bag_player_node.PARAMETERS.ros_defaults()
    values['bag'] = 'x'
    bag_player_node.validate_values(values)
    for name, bad, message in [('bag', '', 'bag must name a bag folder'),
                               ('start', -1.0, r'^start must be in \[0, 1e6\], got -1.0$'),
                               ('qos_depth', 0, '^qos_depth must be >= 1, got 0$'),
                               ('clock_hz', 0.0, r'^clock_hz must be in \[0.001, 1e6\], got 0.0$'),
                               ('wait_timeout', 0.0, r'^wait_timeout must be in \(0, 1e6\], got 0.0$')]:
        with pytest.raises(ConfigError, match=message):
            bag_player_node.validate_values({**values, name: bad})


def test_recorder_parameter_validation() -> None:
    values = recorder.PARAMETERS.ros_defaults()
    values.update(out='x', topics=['/a'])
    recorder.validate_values(values)
    for name, bad, message in [('topics', [], 'give topics to record, or all_topics'),
                               ('qos_reliability', 'maybe',
                                "^qos_reliability must be one of auto, reliable, best_effort, got 'maybe'$"),
                               ('duration', -1.0, r'^duration must be in \[0, 1e6\], got -1.0$')]:
        with pytest.raises(ConfigError, match=message):
            recorder.validate_values({**values, name: bad})


def test_record_duration(tmp_path: Path) -> None:
    result = subprocess.run([PY, '-m', 'zone_group_ros.cli.main', 'record', '--topics', '/nothing', '--out',
                             str(tmp_path / 'rec'), '--duration', '1.5'], env=ros_env(136),
                            capture_output=True, text=True, timeout=TIMEOUT, check=False)
    assert result.returncode == 0, result.stderr
    assert 'recorded 0 messages' in result.stderr
    with BagReader(tmp_path / 'rec') as reader:
        assert reader.message_count == 0 and reader.topics == {} and not reader.truncated


def test_rosbag2_sqlite3_bag_plays_in_a_loop(tmp_path: Path, processes: Processes) -> None:
    """A sqlite3 bag (rosbag2's other storage) plays; with --loop it starts again at the end."""
    from zone_group_ros.bags.typestore import make_typestore

    store = make_typestore()
    sent = []
    with Writer(tmp_path / 'sq', version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        for i in range(3):
            raw = bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data=f'msg {i}'), 'std_msgs/msg/String'))
            sent.append(raw + b'\0' * (-len(raw) % 4))  # as Fast DDS pads it on the wire
            writer.write(conn, i * 100_000_000, raw)
    env = ros_env(137)
    rec = start_recorder(processes, env, tmp_path / 'rec', ['/chatter'])
    player = processes.start([PY, '-m', 'zone_group_ros.cli.main', 'play', str(tmp_path / 'sq'), '--loop', '--rate', '10',
                              '--wait-subscribers', '1', '--wait-timeout', '60'], env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and partial_count(tmp_path / 'rec') <= 6:
        time.sleep(1.0)  # the recorder flushes every second: watch its bag grow
    player.send_signal(signal.SIGINT)
    player.communicate(timeout=30)
    stop(rec)
    got = payloads(tmp_path / 'rec')['/chatter']
    assert len(got) > 3  # looped
    assert got[:3] == sent
    assert all(g == sent[i % 3] for i, g in enumerate(got))


def test_player_parameters_at_run_time(source_bag: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """rate can change while playing (validated); start-up parameters cannot."""
    import rclpy
    from rclpy.parameter import Parameter

    monkeypatch.setenv('ROS_DOMAIN_ID', '138')
    context = rclpy.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = bag_player_node.BagPlayerNode(
            context=context, parameter_overrides=[Parameter('bag', value=str(source_bag)),
                                                  Parameter('wait_for_subscribers', value=5),
                                                  Parameter('wait_timeout', value=600.0)])
        assert [r.successful for r in node.set_parameters([Parameter('rate', value=2.5)])] == [True]
        assert node.get_parameter('rate').value == 2.5
        result = node.set_parameters([Parameter('rate', value=0.0)])[0]
        assert (result.successful, result.reason) == (False, 'rate must be > 0, got 0.0')
        result = node.set_parameters([Parameter('bag', value='/elsewhere')])[0]
        assert (result.successful, result.reason) == (False, 'Trying to set a read-only parameter: bag.')
        assert node.stats.messages == 0  # still waiting for 5 subscribers
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_sigint_right_after_a_burst_records_all_of_it(tmp_path: Path, processes: Processes) -> None:
    """Messages the recorder's DDS reader has acknowledged but not yet taken are still written after SIGINT."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    env = ros_env(138)
    rec = start_recorder(processes, env, tmp_path / 'rec', ['/burst'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=138)
    node = rclpy.create_node('burst_publisher', context=context)
    try:
        pub = node.create_publisher(String, '/burst', QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + TIMEOUT
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert pub.get_subscription_count() >= 1, 'the recorder did not subscribe /burst'
        for i in range(100):
            pub.publish(String(data=f'message {i} ' + 'x' * 500_000))  # big enough to keep the recorder busy
        assert pub.wait_for_all_acked(Duration(seconds=30.0))
        rec.send_signal(signal.SIGINT)  # at once, not stop(): nothing is given time to be taken
        _, err = rec.communicate(timeout=30)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert rec.returncode == 0, err[-2000:]
    assert len(payloads(tmp_path / 'rec').get('/burst', [])) == 100, err[-2000:]


def test_foxy_talker_bags_play_all_their_messages(tmp_path: Path, processes: Processes) -> None:
    """rosbag2's Foxy-era talker layout (metadata v4, QoS strings differing from the storage's) plays 20 of 20."""
    from test_bags_fidelity import foxy_talker_bag

    env = ros_env(139)
    for storage in ('sqlite3', 'mcap'):
        bag, sent = foxy_talker_bag(tmp_path, storage)
        rec = start_recorder(processes, env, tmp_path / f'rec_{storage}', ['/topic'])
        result = play(env, bag, '--rate', '20', '--wait-topics', '/topic')
        assert result.returncode == 0, result.stderr
        assert 'played 20 messages (/parameter_events 0, /rosout 10, /topic 10)' in result.stderr, result.stderr
        stop(rec)
        assert payloads(tmp_path / f'rec_{storage}')['/topic'] == [m + b'\0' * (-len(m) % 4) for m in sent]


def test_recorder_adapts_qos_to_best_effort_and_latched_publishers(tmp_path: Path, processes: Processes) -> None:
    """As ros2 bag record: a best-effort publisher is recorded, a latched message from before the start too;
    the publishers' profiles are written to the bag, publish times are the source timestamps, and the player
    offers the recorded QoS again (a transient-local subscriber receives the latched message from it)."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    env = ros_env(140)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=140)
    node = rclpy.create_node('qos_publishers', context=context)
    try:
        best_effort = node.create_publisher(String, '/be', QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        latched = node.create_publisher(String, '/latched', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        latched.publish(String(data='latched before the recorder started'))
        rec = start_recorder(processes, env, tmp_path / 'rec', ['/be', '/latched'])
        deadline = time.monotonic() + TIMEOUT
        i = 0
        while time.monotonic() < deadline and partial_count(tmp_path / 'rec') < 6:
            best_effort.publish(String(data=f'best effort {i}'))
            i += 1
            time.sleep(0.05)
        _, err = stop(rec)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert rec.returncode == 0, err[-2000:]
    got = payloads(tmp_path / 'rec')
    assert len(got.get('/be', [])) >= 5, err[-2000:]
    assert len(got.get('/latched', [])) == 1, err[-2000:]
    with BagReader(tmp_path / 'rec') as reader:
        assert reader.ros_distro == 'jazzy'
        assert [q.reliability.name for q in reader.topics['/be'].qos] == ['BEST_EFFORT']
        assert [q.durability.name for q in reader.topics['/latched'].qos] == ['TRANSIENT_LOCAL']
    from mcap.reader import make_reader

    with (tmp_path / 'rec' / 'rec.mcap').open('rb') as fh:
        times = [(ch.topic, m.publish_time, m.log_time) for _, ch, m in make_reader(fh).iter_messages()]
    latched_time = next((p, log) for t, p, log in times if t == '/latched')
    assert latched_time[0] < latched_time[1] - 1e6  # published (source time) well before it was received
    assert all(0 < p <= log for _, p, log in times)

    # the player offers the recorded QoS: transient local on /latched, so a late transient-local subscriber
    # (incompatible with a volatile offer) still gets the message
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=140)
    node = rclpy.create_node('latched_listener', context=context)
    received: list[str] = []
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        node.create_subscription(String, '/latched', lambda m: received.append(m.data), QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        player = processes.start([PY, '-m', 'zone_group_ros.cli.main', 'play', str(tmp_path / 'rec'),
                                  '--topics', '/latched', '--wait-subscribers', '1', '--wait-timeout', '60'], env)
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and not received:
            executor.spin_once(timeout_sec=0.1)
        player.communicate(timeout=60)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert received == ['latched before the recorder started']


def test_record_all_with_bounded_sequences_strings_and_chars(tmp_path: Path, processes: Processes) -> None:
    """record --all with bounded sequences (float64[<=3]), bounded strings (string<=255) and char on the graph:
    every topic is recorded (the .msg parser once skipped lines with '=' and crashed), with rosidl's hashes;
    a type whose definition cannot be resolved (here nav_msgs/Goals, which rosbags' store lacks, shadowed by a
    .msg naming a missing type)
    is skipped with a warning, and the recording goes on."""
    rclpy = pytest.importorskip('rclpy')
    from nav_msgs.msg import Goals
    from shape_msgs.msg import SolidPrimitive
    from std_msgs.msg import Char
    from type_description_interfaces.msg import IndividualTypeDescription

    from zone_group_ros.bags.typestore import installed_type_hash

    env = ros_env(141)
    shadow = tmp_path / 'prefix' / 'share' / 'nav_msgs' / 'msg'
    shadow.mkdir(parents=True)
    (shadow / 'Goals.msg').write_text('nope_msgs/Missing data\n')
    env['AMENT_PREFIX_PATH'] = f"{tmp_path / 'prefix'}:{env.get('AMENT_PREFIX_PATH', '')}"
    rec = processes.start([PY, '-m', 'zone_group_ros.cli.main', 'record', '--all', '--out', str(tmp_path / 'rec')], env)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=141)
    node = rclpy.create_node('odd_types', context=context)
    types = {'/solid': (SolidPrimitive, SolidPrimitive(type=1, dimensions=[1.0, 2.0, 3.0])),
             '/char': (Char, Char(data=65)),
             '/described': (IndividualTypeDescription, IndividualTypeDescription(type_name='a/msg/B')),
             '/goals': (Goals, Goals())}
    try:
        pubs = {t: node.create_publisher(cls, t, 10) for t, (cls, _) in types.items()}
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and partial_count(tmp_path / 'rec') < 9:
            for t, pub in pubs.items():
                pub.publish(types[t][1])
            time.sleep(0.1)
        _, err = stop(rec)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert rec.returncode == 0, err[-3000:]
    assert 'Traceback' not in err, err[-3000:]
    assert 'skipping /goals: message type nope_msgs/msg/Missing is not known' in err, err[-3000:]
    with BagReader(tmp_path / 'rec') as reader:
        assert '/goals' not in reader.topics
        for topic, (_cls, _) in types.items():
            if topic == '/goals':
                continue
            info = reader.topics[topic]
            assert info.count >= 1, (topic, err[-2000:])
            assert info.digest == installed_type_hash(info.msgtype) != ''
        solid = reader.deserialize(next(reader.messages(['/solid'])))
        assert list(solid.dimensions) == [1.0, 2.0, 3.0]  # type: ignore[attr-defined]
        assert reader.deserialize(next(reader.messages(['/char']))).data == 65  # type: ignore[attr-defined]
