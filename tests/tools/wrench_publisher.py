"""Test publisher: numbered WrenchStamped as fast as rclpy goes, bracketed by scenario markers.

Message i carries force.x = i, force.y = -i / 2, torque.z = i / 1000 and stamp i microseconds,
so a reader can check that every message arrived intact and in order. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from dataclasses import replace

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from dock_interfaces_py import names
from dock_interfaces_py.markers import ScenarioMarker
from dock_interfaces_py.qos import TOPIC_QOS
from dock_interfaces_py.ros import qos_profile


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
    parser.add_argument('--timeout', type=float, default=30.0)
    opts = parser.parse_args()

    stop = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    node = Node('wrench_publisher', namespace=opts.namespace)
    pub = node.create_publisher(
        WrenchStamped, names.WRENCH_TOPIC,
        qos_profile(replace(TOPIC_QOS[names.WRENCH_TOPIC], depth=opts.depth)))
    markers = node.create_publisher(String, '/' + names.SCENARIO_TOPIC,
                                    qos_profile(TOPIC_QOS[names.SCENARIO_TOPIC]))
    deadline = time.monotonic() + opts.timeout
    while pub.get_subscription_count() < opts.subscribers and not stop:
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return 1
        time.sleep(0.01)
    # The subscriber's side of the match may lag ours; a reliable writer resends, but only
    # what its 1000-deep history still holds.
    time.sleep(0.3)
    if opts.markers:
        markers.publish(String(data=ScenarioMarker('start', 'burst', 0).encode()))
    print(json.dumps({'publishing': True}), flush=True)
    msg = WrenchStamped()
    msg.header.frame_id = names.PORT_FRAME
    period = 1.0 / opts.rate if opts.rate > 0 else 0.0
    published = 0
    start = time.perf_counter()
    for i in range(opts.count):
        if stop:
            break
        if period:
            delay = start + i * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        fill(msg, i)
        pub.publish(msg)
        published += 1
    seconds = time.perf_counter() - start
    if opts.markers:
        markers.publish(String(data=ScenarioMarker('end', 'burst', 0, outcome='ok').encode()))
    # Stopped by a signal, the subscriber may be gone without saying so (SIGKILL): DDS keeps
    # waiting for its acks until its liveliness lease runs out.
    ack_timeout = Duration(seconds=1.0 if stop else 10.0)
    acked = pub.wait_for_all_acked(ack_timeout) and markers.wait_for_all_acked(ack_timeout)
    print(json.dumps({'published': published, 'seconds': seconds,
                      'rate': published / seconds if seconds else 0.0, 'acked': acked}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
