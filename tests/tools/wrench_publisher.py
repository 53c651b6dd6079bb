"""Test publisher: numbered WrenchStamped as fast as rclpy goes, bracketed by scenario markers.

Message i carries force.x = i, force.y = -i / 2, torque.z = i / 1000 and stamp i microseconds,
so a reader can check that every message arrived intact and in order. With --status-period,
the same node also publishes a low-rate dock/status beside the stream, as physics_node does:
status k has message 'k' and the system time of its publication in ns as hardware_id, and one
more follows the stream's end; with --count 0 --statuses K, only K + 1 statuses. Prints one
JSON line.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from dataclasses import replace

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

RCLError = _rclpy.RCLError  # what a failed publish raises


def fill(msg: WrenchStamped, i: int) -> None:
    msg.header.stamp.sec, usec = divmod(i, 1_000_000)
    msg.header.stamp.nanosec = usec * 1000
    msg.wrench.force.x = float(i)
    msg.wrench.force.y = -i / 2
    msg.wrench.torque.z = i / 1000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--namespace', default=names.MODEL_NAMESPACES[0])
    parser.add_argument('--count', type=int, default=50_000)
    parser.add_argument('--rate', type=float, default=0.0, help='msg/s; 0 is as fast as possible')
    parser.add_argument('--markers', action='store_true', help='publish start/end markers')
    parser.add_argument('--subscribers', type=int, default=1,
                        help='wait for this many subscribers before publishing')
    parser.add_argument('--depth', type=int, default=TOPIC_QOS[names.WRENCH_TOPIC].depth,
                        help='writer history depth (KEEP_LAST); the contract is 1000')
    parser.add_argument('--status-period', type=float, default=0.0,
                        help='wall s between dock/status messages; 0 publishes none')
    parser.add_argument('--statuses', type=int, default=0,
                        help='with --count 0: this many statuses, then the final one')
    parser.add_argument('--timeout', type=float, default=30.0)
    opts = parser.parse_args()

    stop = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = Node('wrench_publisher', namespace=opts.namespace)
    # Only the topics this run publishes get a publisher, so a recorder sees no others.
    pub = node.create_publisher(
        WrenchStamped, names.WRENCH_TOPIC,
        qos_profile(replace(TOPIC_QOS[names.WRENCH_TOPIC], depth=opts.depth))
    ) if opts.count > 0 else None
    markers = node.create_publisher(String, '/' + names.SCENARIO_TOPIC,
                                    qos_profile(TOPIC_QOS[names.SCENARIO_TOPIC])
                                    ) if opts.markers else None
    status_pub = node.create_publisher(DiagnosticStatus, names.STATUS_TOPIC,
                                       qos_profile(TOPIC_QOS[names.STATUS_TOPIC])
                                       ) if opts.status_period > 0 else None
    publishers = [p for p in (pub, markers, status_pub) if p is not None]
    statuses = full = 0

    def publish_status() -> None:
        nonlocal statuses
        assert status_pub is not None
        status_pub.publish(DiagnosticStatus(name=node.get_fully_qualified_name(),
                                            message=str(statuses),
                                            hardware_id=str(time.time_ns())))
        statuses += 1

    def publish_wrench(msg: WrenchStamped) -> bool:
        nonlocal full
        assert pub is not None
        while not stop:
            try:
                pub.publish(msg)
                return True
            except RCLError:
                # A KEEP_ALL writer whose history is full of samples a reader has not yet
                # acknowledged blocks for max_blocking_time (100 ms), then fails: try again.
                full += 1
        return False

    deadline = time.monotonic() + opts.timeout
    waited = [p for p in (pub, status_pub) if p is not None]
    while waited and not stop and min(p.get_subscription_count()
                                      for p in waited) < opts.subscribers:
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return 1
        time.sleep(0.01)
    # The subscriber's side of the match may lag ours; a reliable writer resends, but only
    # what its 1000-deep history still holds.
    time.sleep(0.3)
    if markers is not None:
        markers.publish(String(data=ScenarioMarker('start', 'burst', 0).encode()))
    print(json.dumps({'publishing': True}), flush=True)
    msg = WrenchStamped()
    msg.header.frame_id = names.PORT_FRAME
    period = 1.0 / opts.rate if opts.rate > 0 else 0.0
    published = 0
    status_period = opts.status_period
    start = time.perf_counter()
    next_status = start if status_period > 0 else float('inf')
    for i in range(opts.count):
        if stop:
            break
        if period:
            delay = start + i * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        fill(msg, i)
        if not publish_wrench(msg):
            break
        published += 1
        now = time.perf_counter()
        if now >= next_status:
            next_status = now + status_period
            publish_status()
    for k in range(opts.statuses if opts.count == 0 else 0):
        delay = start + k * status_period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        if stop:
            break
        publish_status()
    seconds = time.perf_counter() - start
    if status_period > 0:
        publish_status()  # the final one, as physics_node's after a run
    if markers is not None:
        markers.publish(String(data=ScenarioMarker('end', 'burst', 0, outcome='ok').encode()))
    # Stopped by a signal, the subscriber may be gone without saying so (SIGKILL): DDS keeps
    # waiting for its acks until its liveliness lease runs out.
    ack_timeout = Duration(seconds=1.0 if stop else 10.0)
    acked = all(p.wait_for_all_acked(ack_timeout) for p in publishers)
    print(json.dumps({'published': published, 'seconds': seconds,
                      'rate': published / seconds if seconds else 0.0, 'acked': acked,
                      'statuses': statuses, 'history_full': full}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
