"""What a client sees of every node's parameters over DDS (``/<node>/describe_parameters`` and friends): every
double carries a ``floating_point_range`` and every integer an ``integer_range`` unless its description says
"unbounded", every parameter whose description says "read at start-up" is ``read_only`` (and refused when set),
and the descriptors agree with the node's spec (zone_group_ros.settings.spec).

Each node runs as its own process, as a user starts it; this file owns ROS_DOMAIN_ID 90.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest
from conftest import VENV_BIN, Processes, ros_env

rclpy = pytest.importorskip('rclpy')

from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from zone_group_ros.bags.writer import BagWriter  # noqa: E402
from zone_group_ros.geometry.parameters import GROUND_PARAMETERS  # noqa: E402
from zone_group_ros.ros import detector_node, grouping_node, markers_node, tracker_node  # noqa: E402
from zone_group_ros.ros.tools import bag_player_node, recorder  # noqa: E402
from zone_group_ros.settings.spec import READ_AT_STARTUP, UNBOUNDED, ParamTable  # noqa: E402

DOMAIN = 90
TIMEOUT = 60.0
PY = sys.executable
#: rclpy's own parameters on every node
ROS_OWN = {'use_sim_time', 'start_type_description_service'}
#: rclpy's QoS override parameters (QoSOverridingOptions of the pipeline topics): ROS's, not the spec's
QOS_OVERRIDE_PREFIX = 'qos_overrides.'


@dataclass
class Client:
    """A client node on its own context, with the executor that spins it."""

    node: Node
    executor: SingleThreadedExecutor


@pytest.fixture(scope='module')
def client() -> Iterator[Client]:
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node('param_descriptor_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield Client(node, executor)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.fixture(scope='module')
def nodes(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, ParamTable]]:
    """Every node of the package running: name -> the spec of what it declares."""
    tmp = tmp_path_factory.mktemp('descriptors')
    bag = tmp / 'bag'
    with BagWriter(bag) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.write_message('/chatter', 1_000, writer.typestore.types['std_msgs/msg/String'](data='x'))
    env = ros_env(DOMAIN)
    procs = Processes()
    commands = {
        'detector_node': [str(VENV_BIN / 'detector_node'), '--ros-args', '-p', 'backend:=ground_truth'],
        'grouping_node': [str(VENV_BIN / 'grouping_node')],
        'tracker_node': [str(VENV_BIN / 'tracker_node')],
        'markers_node': [str(VENV_BIN / 'markers_node')],
        # waits (for a subscriber that never comes) instead of playing and ending
        'bag_player': [str(VENV_BIN / 'bag_player_node'), '--ros-args', '-p', f'bag:={bag}',
                       '-p', 'wait_for_subscribers:=1', '-p', 'wait_timeout:=600.0'],
        'bag_recorder': [PY, '-m', 'zone_group_ros.cli.main', 'record', '--topics', '/nothing', '--out',
                         str(tmp / 'rec')],
    }
    for command in commands.values():
        procs.start(command, env)
    try:
        yield {'detector_node': detector_node.PARAMETERS,
               'grouping_node': grouping_node.PARAMETERS + GROUND_PARAMETERS,
               'tracker_node': tracker_node.PARAMETERS + GROUND_PARAMETERS,
               'markers_node': markers_node.PARAMETERS,
               'bag_player': bag_player_node.PARAMETERS,
               'bag_recorder': recorder.PARAMETERS}
    finally:
        procs.stop_all()


def call(client: Client, node: str, service: str, srv_type: Any, request: Any) -> Any:
    cli = client.node.create_client(srv_type, f'/{node}/{service}')
    try:
        assert cli.wait_for_service(timeout_sec=TIMEOUT), f'/{node}/{service} did not come up'
        future = cli.call_async(request)
        end = time.monotonic() + TIMEOUT
        while not future.done() and time.monotonic() < end:
            client.executor.spin_once(timeout_sec=0.1)
        assert future.done(), f'/{node}/{service} did not answer'
        return future.result()
    finally:
        client.node.destroy_client(cli)


def declared(client: Client, node: str, expected: ParamTable) -> list[str]:
    """The names the node lists, once it lists every name of its spec (its parameter services come up before its
    constructor has declared them all), and a moment later (the ranges are set once the values validated)."""
    end = time.monotonic() + TIMEOUT
    while True:
        names = list(call(client, node, 'list_parameters', ListParameters, ListParameters.Request()).result.names)
        if set(expected) <= set(names) or time.monotonic() > end:
            time.sleep(1.0)
            return list(call(client, node, 'list_parameters', ListParameters,
                             ListParameters.Request()).result.names)
        time.sleep(0.2)


def describe(client: Client, node: str, expected: ParamTable) -> dict[str, Any]:
    """name -> descriptor of every parameter the node declares, as a client sees it (``type`` is the value's,
    also for the dynamically typed doubles)."""
    names = declared(client, node, expected)
    descriptors = call(client, node, 'describe_parameters', DescribeParameters,
                       DescribeParameters.Request(names=names)).descriptors
    return {d.name: d for d in descriptors}


NODES = ['detector_node', 'grouping_node', 'tracker_node', 'markers_node', 'bag_player', 'bag_recorder']


@pytest.mark.parametrize('node', NODES)
def test_descriptors_carry_ranges_and_read_only(node: str, client: Client, nodes: dict[str, ParamTable]) -> None:
    spec = nodes[node]
    seen = describe(client, node, spec)
    overrides = {n for n in seen if n.startswith(QOS_OVERRIDE_PREFIX)}
    assert set(seen) - ROS_OWN - overrides == set(spec), 'the node declares exactly its spec'
    assert all(seen[n].read_only for n in overrides), 'QoS overrides are read at start-up'
    for name, descriptor in seen.items():
        if name in ROS_OWN or name in overrides:
            continue
        says_unbounded = UNBOUNDED in descriptor.description
        if descriptor.type == ParameterType.PARAMETER_DOUBLE:
            assert descriptor.floating_point_range or says_unbounded, f'{node}: {name} has no range'
        if descriptor.type == ParameterType.PARAMETER_INTEGER:
            assert descriptor.integer_range or says_unbounded, f'{node}: {name} has no range'
        if READ_AT_STARTUP in descriptor.description:
            assert descriptor.read_only, f'{node}: {name} says {READ_AT_STARTUP!r} but is not read_only'
        assert descriptor.read_only == spec[name].read_only, name
        if spec[name].minimum is not None and spec[name].kind == 'double':
            assert descriptor.floating_point_range[0].from_value == spec[name].minimum, name
        if spec[name].maximum is not None and spec[name].kind == 'int':
            assert descriptor.integer_range[0].to_value == spec[name].maximum, name
        if spec[name].choices:
            assert ', '.join(spec[name].choices) in descriptor.additional_constraints, name


def _set(client: Client, node: str, name: str, value: ParameterValue) -> Any:
    request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
    return call(client, node, 'set_parameters', SetParameters, request).results[0]


@pytest.mark.parametrize('node', NODES)
def test_read_only_parameters_are_refused_when_set(node: str, client: Client, nodes: dict[str, ParamTable]) -> None:
    seen = describe(client, node, nodes[node])
    read_only = [n for n, d in seen.items() if d.read_only and n not in ROS_OWN
                 and not n.startswith(QOS_OVERRIDE_PREFIX)]
    assert read_only, f'{node} has parameters read at start-up'
    for name in read_only:
        default = nodes[node][name].ros_default
        if default == []:
            continue  # an empty array says no type
        result = _set(client, node, name, Parameter(name, value=default).get_parameter_value())
        assert not result.successful and 'read-only' in result.reason, (name, result.reason)  # even its default


def test_values_out_of_range_are_refused_over_dds(client: Client, nodes: dict[str, ParamTable]) -> None:
    """Both ends: rclpy's closed range refuses 1.5 for scale, the node's own check the open end 0."""
    for node in ('tracker_node', 'grouping_node'):
        declared(client, node, nodes[node])
    double = ParameterType.PARAMETER_DOUBLE
    over = _set(client, 'tracker_node', 'scale', ParameterValue(type=double, double_value=1.5))
    assert not over.successful
    at_open_end = _set(client, 'tracker_node', 'scale', ParameterValue(type=double, double_value=0.0))
    assert not at_open_end.successful and at_open_end.reason == 'scale must be in (0, 1], got 0.0'
    choice = _set(client, 'tracker_node', 'tracker',
                  ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='csrtt'))
    assert not choice.successful and choice.reason == "tracker must be one of csrt, kcf, flow, flow-box, got 'csrtt'"
    integer = _set(client, 'grouping_node', 'eps_ratio',
                   ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=2))
    assert integer.successful, integer.reason  # an integer for a double, within the range
    ok = _set(client, 'tracker_node', 'scale', ParameterValue(type=double, double_value=0.25))
    assert ok.successful, ok.reason
