"""`dock-sim topic list|echo|hz`: ros2cli's `ros2 topic` verbs, for a machine without ros2cli."""

from __future__ import annotations

import argparse
import sys
from typing import Any

DISCOVERY_TIMEOUT_S = 10.0

# There is no ros2 daemon to remember the graph, so each listing discovers it anew. Without
# multicast on the loopback interface, Fast DDS finds a participant it missed at that one's next
# periodic announcement: within 0.75 s for dock_sim's processes (their Fast DDS profile
# announces every 0.5 s), up to about 3 s for other programs' (Fast DDS's default period).
LIST_SPIN_TIME_S = 3.0


def add_list_parser(sub: Any, what: str) -> None:
    """The `list` command of `topic` and `service`."""
    listing = sub.add_parser('list', help=f'print the {what} on the graph')
    listing.add_argument('-t', '--show-types', action='store_true', help='with their types')
    listing.add_argument('--spin-time', type=float, default=LIST_SPIN_TIME_S, metavar='S',
                         help='how long to discover the graph first (default 3 s)')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    add_list_parser(sub, 'topics')
    echo = sub.add_parser('echo', help='print the messages of a topic as YAML')
    echo.add_argument('topic', metavar='TOPIC')
    echo.add_argument('--once', action='store_true', help='print one message and exit')
    echo.add_argument('--count', type=int, metavar='N', help='print N messages and exit')
    echo.add_argument('--timeout', type=float, metavar='S',
                      help='exit after S seconds (exit code 1 if fewer than --count came)')
    echo.add_argument('--field', default='', metavar='A.B',
                      help='print only this field, e.g. wrench.force')
    echo.add_argument('--json', action='store_true', help='one JSON line per message')
    hz = sub.add_parser('hz', help='print the receive rate of a topic each second')
    hz.add_argument('topic', metavar='TOPIC')
    hz.add_argument('--window', type=int, default=10_000, metavar='N',
                    help='rate over the last N intervals (default 10000)')
    hz.add_argument('--duration', type=float, metavar='S', help='exit after S seconds')
    for command in (echo, hz):
        command.add_argument('--discovery-timeout', type=float, default=DISCOVERY_TIMEOUT_S,
                             metavar='S', help='how long to wait for a publisher (default 10 s)')


def run(args: argparse.Namespace) -> int:
    from dock_sim.nodes import graph_tools

    if args.command == 'echo' and args.once:
        args.count = 1
    with graph_tools.session() as graph:
        if args.command == 'list':
            return graph_tools.topic_list(graph, args.spin_time, args.show_types, sys.stdout)
        if args.command == 'echo':
            return graph_tools.topic_echo(
                graph, args.topic, count=args.count, timeout=args.timeout,
                discovery_timeout=args.discovery_timeout, field=args.field,
                as_json=args.json, out=sys.stdout)
        return graph_tools.topic_hz(graph, args.topic, window=args.window,
                                    duration=args.duration,
                                    discovery_timeout=args.discovery_timeout, out=sys.stdout)
