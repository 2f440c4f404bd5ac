"""``bicopter node list|info``: the nodes of the running graph, as ``ros2 node`` shows them.

Also holds :class:`CliNode`, the short-lived rclpy node the graph verbs (node, topic, param) talk
through: a hidden name (``_bicopter_cli_<pid>``, left out of listings like ros2's own), the
project's loopback discovery environment, and deadlines instead of fixed sleeps.
"""

import os
import sys
import time

HELP = 'list the running nodes or show one (`ros2 node list|info`)'

DEFAULT_SPIN_TIME = 1.0


class CliNode:
    """Context manager: an rclpy node on its own context, spun on demand."""

    def __init__(self, name=None):
        self.name = name or f'_bicopter_cli_{os.getpid()}'

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(self.name, context=self.context, start_parameter_services=False,
                         enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._started = time.monotonic()
        return self

    def __exit__(self, *exc):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        return False

    def spin(self, seconds=0.05):
        self.executor.spin_once(timeout_sec=seconds)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.spin(min(0.05, max(0.0, end - time.monotonic())))

    def wait_until(self, predicate, timeout):
        """Spin until ``predicate()`` is truthy (return it) or ``timeout`` s pass (return None)."""
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= end:
                return value or None
            self.spin(0.02)

    def discover(self, spin_time=DEFAULT_SPIN_TIME, settle=0.5):
        """Give discovery ``spin_time`` s since start-up, then until the graph is unchanged
        for ``settle`` s (at most another ``2·spin_time``): endpoints trickle in after nodes."""
        left = spin_time - (time.monotonic() - self._started)
        if left > 0:
            self.spin_for(left)
        end = time.monotonic() + 2 * spin_time
        last, since = self._snapshot(), time.monotonic()
        while time.monotonic() < end and time.monotonic() - since < settle:
            self.spin(0.05)
            now = self._snapshot()
            if now != last:
                last, since = now, time.monotonic()

    def _snapshot(self):
        return (tuple(sorted(self.node.get_node_names_and_namespaces())),
                tuple(sorted((n, tuple(t)) for n, t in self.node.get_topic_names_and_types())))

    # graph -------------------------------------------------------------------------------------
    def node_names(self, include_hidden=False):
        """Fully qualified names of the nodes in the graph, sorted, without this one."""
        names = set()
        for name, ns in self.node.get_node_names_and_namespaces():
            full = (ns.rstrip('/') + '/' + name) if ns != '/' else '/' + name
            if full == self.node.get_fully_qualified_name():
                continue
            if not include_hidden and name.startswith('_'):
                continue
            names.add(full)
        return sorted(names)

    def find_node(self, name, timeout):
        """Wait up to ``timeout`` s for the node ``name``; return its full name or None."""
        full = absolute(name)
        return self.wait_until(lambda: full if full in self.node_names(True) else None, timeout)

    def topics(self, include_hidden=False):
        """``{topic: [types]}`` of the graph."""
        from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
        return {name: types for name, types in self.node.get_topic_names_and_types()
                if include_hidden or not topic_or_service_is_hidden(name)}


def absolute(name):
    """A node or topic name made absolute (``talker`` → ``/talker``)."""
    return name if name.startswith('/') else '/' + name


def split_node_name(full):
    """``/ns/name`` → ``('name', '/ns')``."""
    ns, _, name = full.rpartition('/')
    return name, ns or '/'


def add_arguments(parser):
    sub = parser.add_subparsers(dest='node_verb', metavar='{list,info}')
    p = sub.add_parser('list', help='list the nodes of the graph')
    p.add_argument('-a', '--all', action='store_true', help='include hidden nodes')
    p.add_argument('-c', '--count-nodes', action='store_true', help='print only the count')
    p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_TIME,
                   help='seconds to wait for discovery (default %(default)s)')
    p = sub.add_parser('info', help='publishers, subscribers and services of a node')
    p.add_argument('node_name')
    p.add_argument('--include-hidden', action='store_true')
    p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_TIME)


def main(args):
    if args.node_verb is None:
        print('usage: bicopter node {list,info} …', file=sys.stderr)
        return 2
    with CliNode() as cli:
        cli.discover(args.spin_time)
        if args.node_verb == 'list':
            names = cli.node_names(args.all)
            if args.count_nodes:
                print(len(names))
            else:
                for name in names:
                    print(name)
            return 0
        return _info(cli, args)


def _info(cli, args):
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
    full = cli.find_node(args.node_name, args.spin_time + 2.0)
    if full is None:
        print(f'Unable to find node \'{args.node_name}\'; nodes: '
              f'{", ".join(cli.node_names()) or "none"}', file=sys.stderr)
        return 1
    name, ns = split_node_name(full)
    node = cli.node
    sections = [
        ('Subscribers', node.get_subscriber_names_and_types_by_node(name, ns)),
        ('Publishers', node.get_publisher_names_and_types_by_node(name, ns)),
        ('Service Servers', node.get_service_names_and_types_by_node(name, ns)),
        ('Service Clients', node.get_client_names_and_types_by_node(name, ns)),
    ]
    print(full)
    for title, items in sections:
        print(f'  {title}:')
        for topic, types in sorted(items):
            if args.include_hidden or not topic_or_service_is_hidden(topic):
                print(f'    {topic}: {", ".join(types)}')
    return 0
