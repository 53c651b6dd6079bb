"""`dock-sim service list|call`: ros2cli's `ros2 service` verbs, for a machine without ros2cli."""

from __future__ import annotations

import argparse
import sys

SERVICE_TIMEOUT_S = 10.0

# There is no ros2 daemon to remember the graph, so each listing discovers it anew. Without
# multicast on the loopback interface, Fast DDS finds the other participants through its
# periodic unicast announcements, which on this kind of machine took up to about 2 s.
LIST_SPIN_TIME_S = 3.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    listing = sub.add_parser('list', help='print the services on the graph')
    listing.add_argument('-t', '--show-types', action='store_true', help='with their types')
    listing.add_argument('--spin-time', type=float, default=LIST_SPIN_TIME_S, metavar='S',
                         help='how long to discover the graph first (default 3 s)')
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
