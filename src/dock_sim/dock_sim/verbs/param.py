"""`dock-sim param list|get|set|describe|dump NODE ...`: ros2cli's `ros2 param` verbs on a
running node (`dock-sim params` prints the specs instead)."""

from __future__ import annotations

import argparse
import sys

SERVICE_TIMEOUT_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    commands = {
        'list': sub.add_parser('list', help="print a node's parameter names"),
        'get': sub.add_parser('get', help='print one parameter'),
        'set': sub.add_parser('set', help='set one parameter (the node may refuse it: exit 1)'),
        'describe': sub.add_parser('describe', help="print a parameter's type, unit and range"),
        'dump': sub.add_parser('dump', help='print every parameter as a params file'),
    }
    for command, command_parser in commands.items():
        command_parser.add_argument('node', metavar='NODE', help='e.g. /equivalent/physics_node')
        if command in ('get', 'set', 'describe'):
            command_parser.add_argument('name', metavar='NAME')
        if command == 'set':
            command_parser.add_argument('value', metavar='VALUE',
                                        help='read as YAML: 10.0, true, [1.0, 2.0], text')
        command_parser.add_argument('--timeout', type=float, default=SERVICE_TIMEOUT_S,
                                    metavar='S', help='wait for the node this long (default 10 s)')


def run(args: argparse.Namespace) -> int:
    from dock_sim.nodes import graph_tools

    with graph_tools.session() as graph:
        if args.command == 'list':
            return graph_tools.param_list(graph, args.node, args.timeout, sys.stdout)
        if args.command == 'get':
            return graph_tools.param_get(graph, args.node, args.name, args.timeout, sys.stdout)
        if args.command == 'set':
            return graph_tools.param_set(graph, args.node, args.name, args.value, args.timeout,
                                         sys.stdout, sys.stderr)
        if args.command == 'describe':
            return graph_tools.param_describe(graph, args.node, args.name, args.timeout,
                                              sys.stdout)
        return graph_tools.param_dump(graph, args.node, args.timeout, sys.stdout)
