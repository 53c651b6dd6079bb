"""A bare take loop: raw messages straight from subscription handles, written nowhere.

    python -m dock_sim.bench.take_loop TOPIC [TOPIC ...] [--count N] [--idle S] [--busy]
        [--hold] [--depth N]
    python -m dock_sim.bench.take_loop TOPIC [TOPIC ...] --bursts

The subscriber of the physics_node and recorder bench rows and of tests/tools/bench_recorder.py.
Each topic is a dock stream (dock/wrench or dock/state, in any namespace) subscribed with the
contract's QoS, reliable KEEP_ALL, so this reader is one the writer waits for. It prints
`{"ready": true}` once subscribed; with `--hold`, it then takes nothing until SIGUSR1 (or
`--timeout` s), so that the reader queue fills and the rate is how fast a full queue drains,
not the publisher's. Then:

- by default, one JSON line once the first topic has `--count` messages, or `--idle` seconds
  passed without a message after the first (`--timeout` s before the first);
- with `--bursts`, one line per burst (a run of messages followed by `--idle` seconds of none),
  until SIGINT or SIGTERM.

A line has, per topic, the messages received; for the first topic the rmw source timestamps
(publication time on the publisher's system clock) of its first and last message, the
publisher's rate undisturbed by when this loop got round to taking them; and the rmw receive
timestamp of its last message (`last_received_ns`, on the system clock, as recorder_node stamps
its bag), the end of an end-to-end measurement.

`--busy` polls without pause (the fastest a Python reader takes, and a whole core); otherwise,
as recorder_node does, a pass that finds nothing sleeps 1 ms while messages flow and waits on a
wait set when they do not, so that the loop costs little CPU beside what it takes.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from contextlib import ExitStack
from dataclasses import replace
from typing import Any

BATCH = 250               # messages taken from one subscription before the next
PAUSE_S = 0.001           # sleep of a pass that found nothing while messages flow
STREAMING_S = 0.1         # messages count as flowing this long after the last
IDLE_WAIT_NS = 20_000_000  # wait-set timeout while nothing flows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('topics', nargs='+', help='dock stream topics; the first is timed')
    parser.add_argument('--count', type=int, default=0,
                        help='stop after this many messages of the first topic (0: no limit)')
    parser.add_argument('--idle', type=float, default=2.0,
                        help='seconds without a message that end a burst')
    parser.add_argument('--timeout', type=float, default=60.0,
                        help='seconds to wait for the first message (with --hold, for SIGUSR1)')
    parser.add_argument('--bursts', action='store_true',
                        help='one line per burst until SIGINT or SIGTERM')
    parser.add_argument('--busy', action='store_true', help='poll without pausing')
    parser.add_argument('--hold', action='store_true',
                        help='take nothing until SIGUSR1: the reader queue fills meanwhile')
    parser.add_argument('--depth', type=int, default=None,
                        help="reader history depth of every topic (default: the contract's)")
    opts = parser.parse_args(argv)

    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from dock_interfaces_py.ros import qos_profile

    stop: list[int] = []
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda signum, _: stop.append(signum))
    signal.signal(signal.SIGTERM, lambda signum, _: stop.append(signum))
    released: list[int] = []
    if opts.hold:
        signal.signal(signal.SIGUSR1, lambda signum, _: released.append(signum))
    node = Node('bench_take_loop')
    subs = []
    for topic in opts.topics:
        msg_type, qos = _stream(topic)
        if opts.depth is not None:
            qos = replace(qos, depth=opts.depth)
        sub = node.create_subscription(msg_type, topic, _never, qos_profile(qos), raw=True)
        subs.append((topic, sub.handle, msg_type))
    print(json.dumps({'ready': True}), flush=True)
    if opts.hold:
        hold_until = time.monotonic() + opts.timeout
        while not released and not stop and time.monotonic() < hold_until:
            time.sleep(0.01)

    context = node.context.handle
    assert context is not None

    def wait(timeout_ns: int) -> None:
        with ExitStack() as stack:
            for _, handle, _ in subs:
                stack.enter_context(handle)
            stack.enter_context(context)
            wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, context)
            wait_set.clear_entities()
            for _, handle, _ in subs:
                wait_set.add_subscription(handle)
            wait_set.wait(timeout_ns)

    busy, bursts = opts.busy, opts.bursts
    count, idle_s = opts.count, opts.idle
    first_topic = opts.topics[0]
    received = dict.fromkeys(opts.topics, 0)
    first_take = last_take = 0.0
    first_source = last_source = last_received = 0
    started = time.monotonic()
    while not stop:
        taken_now = 0
        for topic, handle, msg_type in subs:
            take = handle.take_message
            n = 0
            with handle:
                if topic == first_topic:
                    # The first topic's source timestamps: of its first message, then its latest.
                    info: Any = None
                    while n < BATCH:
                        taken = take(msg_type, True)
                        if taken is None:
                            break
                        info = taken[1]
                        if not received[topic] and not n:
                            first_source = info['source_timestamp']
                        n += 1
                    if info is not None:
                        last_source = info['source_timestamp']
                        last_received = info['received_timestamp']
                else:
                    while n < BATCH:
                        if take(msg_type, True) is None:
                            break
                        n += 1
            received[topic] += n
            taken_now += n
        now = time.monotonic()
        if taken_now:
            if not last_take:
                first_take = now
            last_take = now
            if count and received[first_topic] >= count and not bursts:
                break
            continue
        if last_take and now - last_take >= idle_s:
            if not bursts:
                break
            _report(received, first_source, last_source, first_take, last_take, last_received)
            received = dict.fromkeys(opts.topics, 0)
            first_take = last_take = 0.0
        elif not last_take and not bursts and now - started > opts.timeout:
            break
        if busy:
            continue
        if last_take and now - last_take < STREAMING_S:
            time.sleep(PAUSE_S)
        else:
            wait(IDLE_WAIT_NS)
    if not bursts or received[first_topic]:
        _report(received, first_source, last_source, first_take, last_take, last_received)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _report(received: dict[str, int], first_source: int, last_source: int,
            first_take: float, last_take: float, last_received: int) -> None:
    first = next(iter(received))
    n = received[first]
    source_s = (last_source - first_source) / 1e9
    take_s = last_take - first_take
    print(json.dumps({
        'received': received,
        'first_source_ns': first_source,
        'last_source_ns': last_source,
        'source_seconds': source_s,   # first to last publication of the first topic
        'source_rate': (n - 1) / source_s if n > 1 and source_s > 0 else 0.0,
        'seconds': take_s,            # first to last take
        'rate': (n - 1) / take_s if n > 1 and take_s > 0 else 0.0,
        'last_received_ns': last_received,
    }), flush=True)


def _never(_: object) -> None:
    raise AssertionError('taken directly, not through callbacks')


def _stream(topic: str) -> tuple[type, Any]:
    """Message class and contract QoS of a dock stream topic."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    from dock_interfaces_py import names
    from dock_interfaces_py.qos import TOPIC_QOS

    for name, msg_type in ((names.WRENCH_TOPIC, WrenchStamped), (names.STATE_TOPIC, Odometry)):
        if topic.endswith('/' + name):
            return msg_type, TOPIC_QOS[name]
    raise SystemExit(f'take_loop: error: {topic}: expected a {names.WRENCH_TOPIC} or '
                     f'{names.STATE_TOPIC} topic')


if __name__ == '__main__':
    sys.exit(main())
