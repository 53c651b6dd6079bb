"""Numbered WrenchStamped as fast as rclpy publishes them, on the contract's dock/wrench QoS.

    python -m dock_sim.bench.wrench_publisher [--namespace NS] [--count N] [--rate HZ]
        [--markers] [--status-period S [--statuses K]] [--depth N]

The publisher of the recorder row and of the recorder tests (tests/test_recorder.py). Message i
has force.x = i, force.y = -i / 2, torque.z = i / 1000 and stamp i microseconds, so a reader can
check that every message arrived intact and in order. The publisher waits for --subscribers
matched readers on each stream it publishes, prints `{"publishing": true}`, publishes --count
messages (at --rate, or flat out with 0), waits until every reader acknowledged them, and
prints one JSON line: published, seconds (first to last publish), rate, acked, first_ns and
acked_ns (system time just before the first wrench publish and once all were acknowledged, the
clock rmw and recorder_node stamp with), statuses, and history_full (publishes that found the
KEEP_ALL history full of unacknowledged samples and were retried).

With --markers, a start and an end scenario marker bracket the stream. With --status-period,
the same node also publishes a low-rate dock/status beside the stream, as physics_node does:
status k has message 'k' and the system time of its publication in ns as hardware_id, and one
more follows the stream's end; with --count 0 --statuses K, only K + 1 statuses.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from dataclasses import replace


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--namespace', default='/bench')
    parser.add_argument('--count', type=int, default=100_000)
    parser.add_argument('--rate', type=float, default=0.0, help='msg/s; 0 is as fast as possible')
    parser.add_argument('--markers', action='store_true',
                        help='publish a start and an end scenario marker around the stream')
    parser.add_argument('--status-period', type=float, default=0.0,
                        help='wall s between dock/status messages; 0 publishes none')
    parser.add_argument('--statuses', type=int, default=0,
                        help='with --count 0: this many statuses, then the final one')
    parser.add_argument('--depth', type=int, default=None,
                        help="dock/wrench writer history depth (default: the contract's)")
    parser.add_argument('--subscribers', type=int, default=1,
                        help='wait for this many matched subscribers before publishing')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the subscribers')
    opts = parser.parse_args(argv)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import String

    from dock_interfaces_py import names
    from dock_interfaces_py.markers import ScenarioMarker
    from dock_interfaces_py.qos import TOPIC_QOS
    from dock_interfaces_py.ros import qos_profile

    rcl_error = _rclpy.RCLError  # what a publish into a full KEEP_ALL history raises
    stop: list[int] = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda signum, _: stop.append(signum))
    signal.signal(signal.SIGTERM, lambda signum, _: stop.append(signum))
    node = Node('bench_wrench_publisher', namespace=opts.namespace)
    wrench_qos = TOPIC_QOS[names.WRENCH_TOPIC]
    if opts.depth is not None:
        wrench_qos = replace(wrench_qos, depth=opts.depth)
    # Only the topics this run publishes get a publisher, so a recorder sees no others.
    pub = node.create_publisher(WrenchStamped, names.WRENCH_TOPIC, qos_profile(wrench_qos)
                                ) if opts.count > 0 else None
    markers = node.create_publisher(String, '/' + names.SCENARIO_TOPIC,
                                    qos_profile(TOPIC_QOS[names.SCENARIO_TOPIC])
                                    ) if opts.markers else None
    status_pub = node.create_publisher(DiagnosticStatus, names.STATUS_TOPIC,
                                       qos_profile(TOPIC_QOS[names.STATUS_TOPIC])
                                       ) if opts.status_period > 0 else None
    publishers = [p for p in (pub, markers, status_pub) if p is not None]
    statuses = 0

    def publish_status() -> None:
        nonlocal statuses
        assert status_pub is not None
        status_pub.publish(DiagnosticStatus(name=node.get_fully_qualified_name(),
                                            message=str(statuses),
                                            hardware_id=str(time.time_ns())))
        statuses += 1

    deadline = time.monotonic() + opts.timeout
    waited = [p for p in (pub, status_pub) if p is not None]
    while waited and not stop and min(p.get_subscription_count()
                                      for p in waited) < opts.subscribers:
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return 1
        time.sleep(0.01)
    # The reader's side of the match may lag the writer's.
    time.sleep(0.3)
    if markers is not None:
        markers.publish(String(data=ScenarioMarker('start', 'burst', 0).encode()))
    print(json.dumps({'publishing': True}), flush=True)
    msg = WrenchStamped()
    msg.header.frame_id = names.PORT_FRAME
    stamp, force, torque = msg.header.stamp, msg.wrench.force, msg.wrench.torque
    period = 1.0 / opts.rate if opts.rate > 0 else 0.0
    status_period = opts.status_period
    published = full = 0
    first_ns = time.time_ns()
    start = time.perf_counter()
    if pub is not None:
        publish = pub.publish
        next_status = start
        for i in range(opts.count):
            if stop:
                break
            if period:
                delay = start + i * period - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            stamp.sec, usec = divmod(i, 1_000_000)
            stamp.nanosec = usec * 1000
            force.x = float(i)
            force.y = -i / 2
            torque.z = i / 1000
            while not stop:
                try:
                    publish(msg)
                    break
                except rcl_error:
                    # A KEEP_ALL writer whose history is full of samples a reader has not yet
                    # acknowledged blocks for max_blocking_time, then fails: try again.
                    full += 1
            else:
                break
            published += 1
            if status_pub is not None and (now := time.perf_counter()) >= next_status:
                next_status = now + status_period
                publish_status()
    elif status_pub is not None:
        for k in range(opts.statuses):
            delay = start + k * status_period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            if stop:
                break
            publish_status()
    seconds = time.perf_counter() - start
    if status_pub is not None:
        publish_status()  # the final one, as physics_node's after a run
    if markers is not None:
        markers.publish(String(data=ScenarioMarker('end', 'burst', 0, outcome='ok').encode()))
    # Stopped by a signal, the subscriber may be gone without saying so (SIGKILL): DDS keeps
    # waiting for its acks until its liveliness lease runs out.
    ack_timeout = Duration(seconds=1.0 if stop else 10.0)
    acked = all(p.wait_for_all_acked(ack_timeout) for p in publishers)
    acked_ns = time.time_ns()
    print(json.dumps({'published': published, 'seconds': seconds,
                      'rate': published / seconds if seconds else 0.0, 'acked': acked,
                      'first_ns': first_ns, 'acked_ns': acked_ns, 'statuses': statuses,
                      'history_full': full}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
