"""Numbered WrenchStamped as fast as rclpy publishes them, on the contract's dock/wrench QoS.

    python -m dock_sim.bench.wrench_publisher [--namespace NS] [--count N] [--rate HZ]

From tests/tools/wrench_publisher.py, reduced to what the recorder row needs. Message i has
force.x = i, force.y = -i / 2, torque.z = i / 1000 and stamp i microseconds. The publisher
waits for --subscribers matched readers, publishes --count messages (at --rate, or flat out
with 0), waits until every reader acknowledged them, and prints one JSON line: published,
seconds (first to last publish), rate, acked, first_ns and acked_ns (system time just before
the first publish and once all were acknowledged, the clock rmw and recorder_node stamp with),
and history_full (publishes that found the KEEP_ALL history full of unacknowledged samples and
were retried).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--namespace', default='/bench')
    parser.add_argument('--count', type=int, default=100_000)
    parser.add_argument('--rate', type=float, default=0.0, help='msg/s; 0 is as fast as possible')
    parser.add_argument('--subscribers', type=int, default=1,
                        help='wait for this many matched subscribers before publishing')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the subscribers')
    opts = parser.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.duration import Duration
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from dock_interfaces_py import names
    from dock_interfaces_py.qos import TOPIC_QOS
    from dock_interfaces_py.ros import qos_profile

    rcl_error = _rclpy.RCLError  # what a publish into a full KEEP_ALL history raises
    stop: list[int] = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda signum, _: stop.append(signum))
    signal.signal(signal.SIGTERM, lambda signum, _: stop.append(signum))
    node = Node('bench_wrench_publisher', namespace=opts.namespace)
    pub = node.create_publisher(WrenchStamped, names.WRENCH_TOPIC,
                                qos_profile(TOPIC_QOS[names.WRENCH_TOPIC]))
    deadline = time.monotonic() + opts.timeout
    while pub.get_subscription_count() < opts.subscribers and not stop:
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber'}), flush=True)
            return 1
        time.sleep(0.01)
    # The reader's side of the match may lag the writer's.
    time.sleep(0.3)
    msg = WrenchStamped()
    msg.header.frame_id = names.PORT_FRAME
    stamp, force, torque = msg.header.stamp, msg.wrench.force, msg.wrench.torque
    publish = pub.publish
    period = 1.0 / opts.rate if opts.rate > 0 else 0.0
    published = full = 0
    first_ns = time.time_ns()
    start = time.perf_counter()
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
    seconds = time.perf_counter() - start
    acked = pub.wait_for_all_acked(Duration(seconds=1.0 if stop else 10.0))
    acked_ns = time.time_ns()
    print(json.dumps({'published': published, 'seconds': seconds,
                      'rate': published / seconds if seconds else 0.0, 'acked': acked,
                      'first_ns': first_ns, 'acked_ns': acked_ns, 'history_full': full}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
