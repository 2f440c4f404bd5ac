"""``bicopter node list|info``: the nodes of the running graph, as ``ros2 node`` shows them.

Also holds :class:`CliNode`, the short-lived rclpy node the graph verbs (node, topic, param) talk
through: a hidden name (``_bicopter_cli_<pid>``, left out of listings like ros2's own), the
project's loopback discovery environment, and deadlines instead of fixed sleeps.
"""

import os
import sys
import time

HELP = 'list the running nodes or show one (`ros2 node list|info`)'

#: The most seconds a graph verb waits, after its participant is up, for the graph to settle.
DEFAULT_SPIN_TIME = 10.0
#: The graph unchanged for this long (s) and for this share of the discovery time so far counts
#: as settled (:meth:`CliNode.settle`).
SETTLE_S = 0.4
SETTLE_SHARE = 0.5
#: How long (s) an empty graph (no node but this one) must stay empty to count as settled.
EMPTY_S = 3.0
#: The earliest (s after the participant's creation began) a settled graph without a wanted
#: node or topic answers: participants are not all discovered at the same pace (one in the same
#: process is seen at once).
MISSING_S = 3.0
#: rmw's node name of an endpoint whose participant's node list has not arrived yet.
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


class CliNode:
    """Context manager: an rclpy node on its own context, spun on demand."""

    def __init__(self, name=None):
        self.name = name or f'_bicopter_cli_{os.getpid()}'

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        # discovery runs from the participant's creation, which itself takes the longer the
        # busier the machine: settling counts from here
        self._started = time.monotonic()
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(self.name, context=self.context, start_parameter_services=False,
                         enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def __exit__(self, *exc):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        return False

    def spin(self, seconds=0.05):
        self.executor.spin_once(timeout_sec=seconds)

    def wait_until(self, predicate, timeout):
        """Spin until ``predicate()`` is truthy (return it) or ``timeout`` s pass (return None)."""
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= end:
                return value or None
            self.spin(0.02)

    def settle(self, bound=DEFAULT_SPIN_TIME, wanted=None):
        """Spin until the graph is settled, at most ``bound`` s after the participant's creation
        began; True if it did.

        A fresh participant learns the graph piece by piece (participants, then their nodes,
        then their endpoints), slower the busier the machine; there is no daemon holding it. The
        graph counts as settled when nothing changed (nodes, topics, services, endpoints) for
        :data:`SETTLE_S` and for :data:`SETTLE_SHARE` of the time discovery has taken so far,
        counted from the participant's creation (so the wait grows with the load), no endpoint
        belongs to a node not yet known, and, if no other node was seen, for :data:`EMPTY_S`.
        With ``wanted`` (a predicate), a settled graph where ``wanted()`` is false keeps being
        watched until the bound.
        """
        watch = _Watch(self)
        while True:
            settled = watch.settled()
            if settled and (wanted is None or wanted()):
                return True
            if time.monotonic() >= self._started + bound:
                return settled
            watch.step()

    def appear(self, predicate, timeout):
        """Spin until ``predicate()`` is truthy (return its value), or None once the graph has
        settled without it, :data:`MISSING_S` at the earliest (an empty graph does not count: it
        may be starting), or ``timeout`` s passed."""
        watch = _Watch(self)
        end = time.monotonic() + timeout
        while True:
            value = predicate()
            if value:
                return value
            if time.monotonic() >= end or (watch.last[0] and watch.settled()
                                           and time.monotonic() - self._started >= MISSING_S):
                return None
            watch.step()

    def _snapshot(self):
        node = self.node
        topics = tuple(sorted((n, tuple(t)) for n, t in node.get_topic_names_and_types()))
        endpoints = tuple(
            (n, tuple(sorted((i.node_namespace, i.node_name, i.endpoint_type.name)
                             for i in node.get_publishers_info_by_topic(n)
                             + node.get_subscriptions_info_by_topic(n))))
            for n, _ in topics)
        return (tuple(sorted(set(self.node_names(True)))), topics, endpoints,
                tuple(sorted((n, tuple(t)) for n, t in node.get_service_names_and_types())))

    def _consistent(self):
        """No endpoint whose node is still unknown (its participant's node list not received)."""
        node = self.node
        for topic, _ in node.get_topic_names_and_types():
            for info in (node.get_publishers_info_by_topic(topic)
                         + node.get_subscriptions_info_by_topic(topic)):
                if info.node_name == UNKNOWN_NODE:
                    return False
        return True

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
        """The full name of node ``name`` once it is in the graph (within ``timeout`` s); a
        LookupError naming the nodes like it once the graph settled without it."""
        full = absolute(name)
        if self.appear(lambda: full in self.node_names(True), timeout):
            return full
        raise LookupError(not_found('Node not found', full, self.node_names()))

    def topics(self, include_hidden=False):
        """``{topic: [types]}`` of the graph."""
        from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
        return {name: types for name, types in self.node.get_topic_names_and_types()
                if include_hidden or not topic_or_service_is_hidden(name)}


class _Watch:
    """The graph as a participant sees it, and since when it has not changed."""

    def __init__(self, cli):
        self.cli = cli
        self.last, self.changed = cli._snapshot(), time.monotonic()

    def step(self):
        self.cli.spin(0.05)
        snapshot = self.cli._snapshot()
        if snapshot != self.last:
            self.last, self.changed = snapshot, time.monotonic()

    def settled(self):
        quiet = max(SETTLE_S, SETTLE_SHARE * (self.changed - self.cli._started))
        if not self.last[0]:
            quiet = max(quiet, EMPTY_S)
        return time.monotonic() - self.changed >= quiet and self.cli._consistent()


def not_found(what, name, names):
    """``Node not found: /pid_rol (like it: /pid_roll, /pid_yaw)``, or all ``names`` if none is
    alike."""
    import difflib
    near = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    if near:
        return f'{what}: {name} (like it: {", ".join(near)})'
    return f'{what}: {name} (there are: {", ".join(names) or "none"})'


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
                   help='at most this many seconds waiting for the graph to settle '
                        '(default %(default)s)')
    p = sub.add_parser('info', help='publishers, subscribers and services of a node')
    p.add_argument('node_name')
    p.add_argument('--include-hidden', action='store_true')
    p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_TIME,
                   help='at most this many seconds waiting for the node and the graph to '
                        'settle (default %(default)s)')


def main(args):
    if args.node_verb is None:
        print('usage: bicopter node {list,info} …', file=sys.stderr)
        return 2
    with CliNode() as cli:
        if args.node_verb == 'list':
            cli.settle(args.spin_time)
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
    try:
        full = cli.find_node(args.node_name, args.spin_time)
    except LookupError as exc:
        print(exc, file=sys.stderr)
        return 1
    cli.settle(args.spin_time)  # its endpoints arrive after the node itself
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
