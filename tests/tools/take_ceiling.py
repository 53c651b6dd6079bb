"""Benchmark: a bare loop taking raw WrenchStamped from one subscription handle, writing nothing.

The ceiling recorder_node's take loop can reach on this machine. Prints one JSON line once
--count messages arrived or --idle seconds passed without one.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from dataclasses import replace

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from dock_interfaces_py import names
from dock_interfaces_py.qos import TOPIC_QOS
from dock_interfaces_py.ros import qos_profile


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--topic', default=names.MODEL_NAMESPACES[0] + '/' + names.WRENCH_TOPIC)
    parser.add_argument('--count', type=int, default=50_000)
    parser.add_argument('--idle', type=float, default=3.0)
    parser.add_argument('--timeout', type=float, default=30.0)
    parser.add_argument('--hold', action='store_true',
                        help='let the reader queue fill until SIGUSR1 before taking: the rate '
                             'is then how fast a full queue drains, not the publisher rate')
    parser.add_argument('--depth', type=int, default=TOPIC_QOS[names.WRENCH_TOPIC].depth,
                        help='reader history depth (KEEP_LAST)')
    opts = parser.parse_args()
    rclpy.init()
    node = Node('take_ceiling')
    sub = node.create_subscription(WrenchStamped, opts.topic, lambda _: None,
                                   qos_profile(replace(TOPIC_QOS[names.WRENCH_TOPIC],
                                                       depth=opts.depth)), raw=True)
    handle = sub.handle
    if opts.hold:
        released = threading.Event()
        signal.signal(signal.SIGUSR1, lambda *_: released.set())
        print(json.dumps({'holding': True}), flush=True)
        released.wait(opts.timeout)
    received, first = 0, 0.0
    # Until the first message arrives, allow for discovery.
    last = time.perf_counter() + opts.timeout - opts.idle
    with handle:
        while received < opts.count and time.perf_counter() - last < opts.idle:
            taken = handle.take_message(WrenchStamped, True)
            if taken is None:
                continue
            last = time.perf_counter()
            if not received:
                first = last
            received += 1
    seconds = last - first
    print(json.dumps({'received': received, 'seconds': seconds,
                      'rate': (received - 1) / seconds if seconds else 0.0}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
