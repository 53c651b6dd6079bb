"""`dock-sim service list|call`: ros2cli's `ros2 service` verbs, for a machine without ros2cli."""

from __future__ import annotations

import argparse
import sys

from dock_sim.verbs.topic import add_list_parser

SERVICE_TIMEOUT_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    add_list_parser(sub, 'services')
    call = sub.add_parser('call', help='call a service and print the response (exit 1 if it '
                                       'answers success: false)')
    call.add_argument('service', metavar='SERVICE', help='e.g. /equivalent/physics_node/start')
    call.add_argument('type', nargs='?', metavar='TYPE',
                      help='e.g. std_srvs/srv/Trigger (default: the type on the graph)')
    call.add_argument('request', nargs='?', default='', metavar='REQUEST',
                      help='the request fields as YAML, e.g. "{data: true}" (default: empty)')
    call.add_argument('--timeout', type=float, default=SERVICE_TIMEOUT_S, metavar='S',
                      help='wait for the service and its answer this long (default 10 s)')


def run(args: argparse.Namespace) -> int:
    from dock_sim.nodes import graph_tools

    with graph_tools.session() as graph:
        if args.command == 'list':
            return graph_tools.service_list(graph, args.spin_time, args.show_types, sys.stdout)
        return graph_tools.service_call(graph, args.service, args.type, args.request,
                                        args.timeout, sys.stdout)
