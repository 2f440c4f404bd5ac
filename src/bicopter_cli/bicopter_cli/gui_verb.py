"""``bicopter gui``: start the ground station (live web page + Foxglove endpoint) on loopback."""

import sys

HELP = 'serve the ground station page (plots, gains, arm, setpoints, recording) and Foxglove'


def add_arguments(parser):
    parser.add_argument('--host', default='127.0.0.1',
                        help='address to serve the page on (default 127.0.0.1, loopback only; '
                             'another address exposes arming and gains to that network)')
    parser.add_argument('--port', type=int, default=8080, help='port of the page (0 = any free)')
    parser.add_argument('--rate', type=float, default=30.0,
                        help='display rate a page gets unless it asks (?rate=), frames/s')
    parser.add_argument('--foxglove-port', type=int, default=8765,
                        help='port of the Foxglove WebSocket endpoint (0 = any free)')
    parser.add_argument('--foxglove-host', default=None,
                        help='address of the Foxglove endpoint (default: same as --host)')
    parser.add_argument('--no-foxglove', action='store_true', help='no Foxglove endpoint')
    parser.add_argument('--namespace', default='',
                        help='vehicle namespace of the graph to watch (e.g. /bicopter1)')
    parser.add_argument('ros_args', nargs='*', help='more node arguments (--ros-args -p …)')


def node_argv(args):
    """The node's argv for these options (what ``bicopter run … ground_station`` would get)."""
    fox_host = args.foxglove_host or args.host
    argv = ['ground_station', '--ros-args',
            '-p', f'host:={args.host}', '-p', f'port:={args.port}',
            '-p', f'default_rate:={float(args.rate)}',
            '-p', f'foxglove:={"false" if args.no_foxglove else "true"}',
            '-p', f'foxglove_host:={fox_host}', '-p', f'foxglove_port:={args.foxglove_port}']
    if args.namespace:
        argv += ['-r', f'__ns:=/{args.namespace.strip("/")}']
    extra = list(args.ros_args)
    if extra and extra[0] == '--ros-args':
        extra = extra[1:]
    return argv + extra


def main(args):
    if args.host not in ('127.0.0.1', 'localhost', '::1'):
        print(f'warning: serving on {args.host}: anyone who reaches it can arm the vehicle and '
              'change gains', file=sys.stderr)
    # the node's own executable, as `bicopter run bicopter_ground_station ground_station` starts it
    from bicopter_ground_station.executables import ground_station
    ground_station(node_argv(args))
    return 0
