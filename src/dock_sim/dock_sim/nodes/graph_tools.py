"""`ros2 topic`, `ros2 param` and `ros2 service` for a pip-only machine, where ros2cli is not
installable: the subset a dock_sim user needs, with ros2cli's output forms.

Each command is one short-lived, hidden node (`_dock_sim_cli_<pid>`) on its own rclpy
context. There is no ros2 daemon, so the graph is learned by discovery each time: commands
that list the graph wait `spin_time` for it, commands aimed at one topic, node or service wait
until it appears (up to `timeout`).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TextIO

import rclpy
import yaml
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future

from dock_interfaces_py.ros import qos_profile
from dock_sim.errors import GraphError
from dock_sim.nodes.introspection import fill, interface_class, subscription_qos, to_plain

# A depth of 10, as `ros2 topic echo` reads with: the reader keeps only the newest samples, so
# it never holds a flow-controlled publisher back (a dock stream is KEEP_ALL on its writer).
ECHO_DEPTH = 10
# `ros2 topic hz` keeps the last 10,000 intervals.
HZ_WINDOW = 10_000

_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'boolean', ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double', ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
    ParameterType.PARAMETER_BOOL_ARRAY: 'boolean array',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
    ParameterType.PARAMETER_STRING_ARRAY: 'string array',
    ParameterType.PARAMETER_NOT_SET: 'not set',
}


class GraphSession:
    """One hidden node on a context of its own, spun by this thread only."""

    def __init__(self, ros_args: Sequence[str] = ()) -> None:
        self.context = Context()
        args = [sys.argv[0], '--ros-args', *ros_args] if ros_args else [sys.argv[0]]
        rclpy.init(args=args, context=self.context)
        self.node = Node(f'_dock_sim_cli_{os.getpid()}', context=self.context,
                         start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Spin until `predicate()` holds; False if it still does not after `timeout` s."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def result(self, future: Future, what: str, timeout: float) -> Any:
        if not self.wait_for(future.done, timeout):
            raise GraphError(f'{what}: no answer within {timeout:g} s')
        return future.result()


@contextmanager
def session(ros_args: Sequence[str] = ()) -> Iterator[GraphSession]:
    graph = GraphSession(ros_args)
    try:
        yield graph
    finally:
        graph.close()


def _absolute(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def _emit(out: TextIO, text: str) -> None:
    out.write(text)
    out.flush()


# -- topics -----------------------------------------------------------------------------------

def topic_list(graph: GraphSession, spin_time: float, show_types: bool, out: TextIO) -> int:
    graph.spin_for(spin_time)
    for topic, types in sorted(graph.node.get_topic_names_and_types()):
        _emit(out, f'{topic} [{", ".join(types)}]\n' if show_types else f'{topic}\n')
    return 0


def _topic_type(graph: GraphSession, topic: str, timeout: float) -> str:
    """The one type of `topic`'s publishers, once there is a publisher."""
    if not graph.wait_for(lambda: bool(graph.node.get_publishers_info_by_topic(topic)), timeout):
        known = sorted(t for t, _ in graph.node.get_topic_names_and_types())
        raise GraphError(f'{topic}: no publisher within {timeout:g} s; topics on the graph: '
                         f'{", ".join(known) or "none"}')
    types = sorted({p.topic_type for p in graph.node.get_publishers_info_by_topic(topic)})
    if len(types) != 1:
        raise GraphError(f'{topic}: publishers disagree on the type ({", ".join(types)})')
    return str(types[0])


def _field(value: Any, path: str, topic: str) -> Any:
    for part in filter(None, path.split('.')):
        if not isinstance(value, dict) or part not in value:
            raise GraphError(f'--field {path}: {topic} messages have no field {part!r}')
        value = value[part]
    return value


def topic_echo(graph: GraphSession, topic: str, *, count: int | None, timeout: float | None,
               discovery_timeout: float, field: str, as_json: bool, out: TextIO) -> int:
    """Print each message as YAML and '---' (or a JSON line); 0 once `count` came, 1 if
    `timeout` ended it first."""
    topic = _absolute(topic)
    msg_type = interface_class(_topic_type(graph, topic, discovery_timeout))
    publishers = graph.node.get_publishers_info_by_topic(topic)
    received = 0

    def show(msg: Any) -> None:
        nonlocal received
        if count is not None and received >= count:
            return
        received += 1
        value = _field(to_plain(msg), field, topic)
        if as_json:
            _emit(out, json.dumps(value) + '\n')
        elif isinstance(value, dict):
            _emit(out, yaml.safe_dump(value, sort_keys=False) + '---\n')
        else:
            _emit(out, f'{value}\n---\n')

    graph.node.create_subscription(
        msg_type, topic, show, qos_profile(subscription_qos(topic, publishers, ECHO_DEPTH)))
    done = (lambda: False) if count is None else (lambda: received >= count)
    finished = graph.wait_for(done, math.inf if timeout is None else timeout)
    return 0 if finished or count is None else 1


def topic_hz(graph: GraphSession, topic: str, *, window: int, duration: float | None,
             discovery_timeout: float, out: TextIO) -> int:
    """Print the receive rate each second, as `ros2 topic hz` does (wall time)."""
    topic = _absolute(topic)
    msg_type = interface_class(_topic_type(graph, topic, discovery_timeout))
    publishers = graph.node.get_publishers_info_by_topic(topic)
    arrivals: deque[float] = deque(maxlen=window + 1)
    graph.node.create_subscription(
        msg_type, topic, lambda _: arrivals.append(time.monotonic()),
        qos_profile(subscription_qos(topic, publishers, ECHO_DEPTH)), raw=True)
    end = math.inf if duration is None else time.monotonic() + duration
    last_report, reported = time.monotonic(), 0.0
    while time.monotonic() < end:
        graph.spin_for(min(1.0 - (time.monotonic() - last_report), end - time.monotonic()))
        if time.monotonic() - last_report < 1.0 and time.monotonic() < end:
            continue
        last_report = time.monotonic()
        if len(arrivals) < 2 or arrivals[-1] == reported:
            _emit(out, 'no new messages\n')
            continue
        reported = arrivals[-1]
        times = list(arrivals)
        gaps = [b - a for a, b in zip(times, times[1:])]
        mean = sum(gaps) / len(gaps)
        std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
        _emit(out, f'average rate: {1.0 / mean:.3f}\n\tmin: {min(gaps):.6f}s max: '
                   f'{max(gaps):.6f}s std dev: {std:.5f}s window: {len(gaps)}\n')
    return 0


# -- parameters -------------------------------------------------------------------------------

def _parameter_client(graph: GraphSession, node: str, timeout: float) -> AsyncParameterClient:
    node = _absolute(node)
    client = AsyncParameterClient(graph.node, node)
    if not graph.wait_for(client.services_are_ready, timeout):
        nodes = sorted(f'{ns.rstrip("/")}/{name}'
                       for name, ns in graph.node.get_node_names_and_namespaces()
                       if not name.startswith('_'))
        raise GraphError(f'{node}: no such node answering parameter services within '
                         f'{timeout:g} s; nodes on the graph: {", ".join(nodes) or "none"}')
    return client


def param_list(graph: GraphSession, node: str, timeout: float, out: TextIO) -> int:
    client = _parameter_client(graph, node, timeout)
    listed = graph.result(client.list_parameters(), f'{node} list_parameters', timeout)
    for name in sorted(listed.result.names):
        _emit(out, f'  {name}\n')
    return 0


def _python(value: Any) -> Any:
    """A ParameterValue as a Python scalar or list (rclpy gives arrays as array.array)."""
    python = parameter_value_to_python(value)
    return python if isinstance(python, (str, bytes)) or not hasattr(python, '__len__') \
        else list(python)


def _values(graph: GraphSession, client: AsyncParameterClient, node: str, names: Sequence[str],
            timeout: float) -> list[Any]:
    answer = graph.result(client.get_parameters(list(names)), f'{node} get_parameters', timeout)
    return list(answer.values)


def param_get(graph: GraphSession, node: str, name: str, timeout: float, out: TextIO) -> int:
    client = _parameter_client(graph, node, timeout)
    values = _values(graph, client, node, [name], timeout)
    if not values or values[0].type == ParameterType.PARAMETER_NOT_SET:
        raise GraphError(f'{_absolute(node)}: parameter {name} not set')
    value = values[0]
    label = _TYPE_NAMES.get(value.type, 'unknown').capitalize()
    _emit(out, f'{label} value is: {_python(value)}\n')
    return 0


def _describe(graph: GraphSession, client: AsyncParameterClient, node: str, name: str,
              timeout: float) -> ParameterDescriptor:
    answer = graph.result(client.describe_parameters([name]), f'{node} describe_parameters',
                          timeout)
    descriptors = list(answer.descriptors)
    if not descriptors or descriptors[0].type == ParameterType.PARAMETER_NOT_SET:
        raise GraphError(f'{_absolute(node)}: no parameter {name} declared')
    descriptor: ParameterDescriptor = descriptors[0]
    return descriptor


def parse_value(text: str, declared: int) -> Parameter:
    """A command-line value as the parameter type the node declared, read as YAML like
    `ros2 param set` does; an integer given for a double (or a double array) is widened, and
    anything else goes as YAML typed it, for the node to accept or refuse."""
    try:
        value = yaml.safe_load(text) if text.strip() else text
    except yaml.YAMLError:
        value = text
    if declared == ParameterType.PARAMETER_STRING:
        return Parameter('', Parameter.Type.STRING, text)
    if declared == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) \
            and not isinstance(value, bool):
        value = float(value)
    if declared == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        value = [float(v) for v in value]
    if isinstance(value, (dict, type(None))):
        value = text
    return Parameter('', value=value)


def param_set(graph: GraphSession, node: str, name: str, text: str, timeout: float,
              out: TextIO, err: TextIO) -> int:
    """Set one parameter; 1 with the node's reason if it refuses the value."""
    client = _parameter_client(graph, node, timeout)
    descriptor = _describe(graph, client, node, name, timeout)
    value = parse_value(text, descriptor.type)
    msg = Parameter(name, value.type_, value.value).to_parameter_msg()
    answer = graph.result(client.set_parameters([msg]), f'{node} set_parameters', timeout)
    result = answer.results[0]
    if result.successful:
        _emit(out, 'Set parameter successful\n')
        return 0
    _emit(err, f'Setting parameter failed: {result.reason}\n')
    return 1


def param_describe(graph: GraphSession, node: str, name: str, timeout: float,
                   out: TextIO) -> int:
    client = _parameter_client(graph, node, timeout)
    d = _describe(graph, client, node, name, timeout)
    lines = [f'Parameter name: {d.name}', f'  Type: {_TYPE_NAMES.get(d.type, "unknown")}']
    if d.description:
        lines.append(f'  Description: {d.description}')
    if d.additional_constraints or d.floating_point_range or d.integer_range or d.read_only:
        lines.append('  Constraints:')
        if d.read_only:
            lines.append('    Read only: true')
        for r in [*d.floating_point_range, *d.integer_range]:
            lines += [f'    Min value: {r.from_value}', f'    Max value: {r.to_value}']
            if r.step:
                lines.append(f'    Step: {r.step}')
        if d.additional_constraints:
            lines.append(f'    {d.additional_constraints}')
    _emit(out, '\n'.join(lines) + '\n')
    return 0


def param_dump(graph: GraphSession, node: str, timeout: float, out: TextIO) -> int:
    """Every parameter as a params file (`--params-file` reads it back)."""
    client = _parameter_client(graph, node, timeout)
    listed = graph.result(client.list_parameters(), f'{node} list_parameters', timeout)
    names = sorted(listed.result.names)
    values = _values(graph, client, node, names, timeout)
    params: dict[str, Any] = {}
    for name, value in zip(names, values):
        params[name] = _python(value)
    _emit(out, yaml.safe_dump({_absolute(node): {'ros__parameters': params}}, sort_keys=False))
    return 0


# -- services ---------------------------------------------------------------------------------

def service_list(graph: GraphSession, spin_time: float, show_types: bool, out: TextIO) -> int:
    graph.spin_for(spin_time)
    own = graph.node.get_fully_qualified_name() + '/'
    for service, types in sorted(graph.node.get_service_names_and_types()):
        if service.startswith(own):
            continue
        _emit(out, f'{service} [{", ".join(types)}]\n' if show_types else f'{service}\n')
    return 0


def service_call(graph: GraphSession, service: str, type_name: str | None, request: str,
                 timeout: float, out: TextIO) -> int:
    """Call a service with a YAML request; print the response. 1 if the response says
    `success: false` (std_srvs Trigger and SetBool), so scripts can tell."""
    service = _absolute(service)
    if type_name is None:
        found: list[str] = []

        def typed() -> bool:
            found[:] = dict(graph.node.get_service_names_and_types()).get(service, [])
            return bool(found)

        if not graph.wait_for(typed, timeout):
            raise GraphError(f'{service}: no such service within {timeout:g} s (give its '
                             f'type to call it anyway)')
        type_name = found[0]
    srv_type = interface_class(type_name)
    try:
        values = yaml.safe_load(request) if request.strip() else {}
    except yaml.YAMLError as err:
        raise GraphError(f'request {request!r}: not YAML ({err})') from None
    if not isinstance(values, dict):
        raise GraphError(f'request {request!r}: a mapping of field names to values is needed, '
                         f'like "{{data: true}}"')
    msg = fill(srv_type.Request(), values)
    client = graph.node.create_client(srv_type, service)
    if not graph.wait_for(client.service_is_ready, timeout):
        raise GraphError(f'{service}: service not available within {timeout:g} s')
    _emit(out, f'requester: making request: {msg}\n\n')
    response = graph.result(client.call_async(msg), service, timeout)
    _emit(out, 'response:\n' + yaml.safe_dump(to_plain(response), sort_keys=False))
    return 1 if getattr(response, 'success', True) is False else 0
