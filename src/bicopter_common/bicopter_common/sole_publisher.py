"""One publisher per loop topic: every loop node watches its inputs for a second one.

The loop's topics (:data:`LOOP_TOPICS`) each have exactly one publisher, the graph's own: a
second one is another vehicle on the same ``ROS_DOMAIN_ID`` or a stray node, and its messages
mix into the loop unseen (rclpy 7.1 does not say which publisher sent a message: its ``take``
gives the timestamps and sequence numbers of rmw's message info, not the publisher's GID). So a
node counts the publishers of each topic it watches, in the graph
(``Node.count_publishers``) and, for its own subscriptions, those the reader has matched
(``Subscription.get_publisher_count()``, what decides whose messages arrive), every
:data:`CHECK_PERIOD` s of wall time; with more than one it names them (node and endpoint GID,
``get_publishers_info_by_topic``, as ``ros2 topic info -v`` prints them) at ERROR on
``/diagnostics`` (task :data:`TASK`), at once, and tells the node (``on_change``: the mixer fails
safe).
"""

from rclpy.clock import Clock, ClockType

from .diagnostics import ERROR, OK, WARN

#: The topics of the loop, plant to plant: each has exactly one publisher.
LOOP_TOPICS = ('sim/imu_ideal', 'imu/data_raw', 'imu/data', 'control/roll', 'control/pitch',
               'control/yaw', 'actuators/command')
TASK = 'input publishers'  # the diagnostics task: '<node>: input publishers'
CHECK_PERIOD = 0.1  # s of wall time between looks


def gid_text(gid):
    """An endpoint GID as ``ros2 topic info -v`` prints it: ``01.0f.…`` (hex bytes)."""
    return '.'.join(f'{b:02x}' for b in gid)


UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's node name of an endpoint whose node is not known yet


def endpoint_text(info):
    """``/namespace/node (gid …)`` of a ``TopicEndpointInfo`` (``a node not known yet (gid …)``
    while the graph has the endpoint but not yet its node)."""
    gid = f'(gid {gid_text(info.endpoint_gid)})'
    if info.node_name == UNKNOWN_NODE:
        return f'a node not known yet {gid}'
    return f'{info.node_namespace.rstrip("/")}/{info.node_name} {gid}'


def crowded_reason(topic, count, endpoints, domain_id=None):
    """The one line that says ``topic`` has ``count`` > 1 publishers, ``endpoints`` (texts)."""
    where = '' if domain_id is None else f' on ROS_DOMAIN_ID {domain_id}'
    who = ', '.join(endpoints) if endpoints else 'not in the graph yet'
    return (f'{topic} has {count} publishers ({who}); a loop topic has one, the graph\'s own: '
            f'a second vehicle or a stray node{where}?')


class SolePublisherCheck:
    """Watches ``topics`` of ``node`` for a second publisher; reports on ``diagnostics``.

    ``subscriptions`` ``{topic: Subscription}``: the node's own readers of some of them, whose
    matched counts are looked at too. ``on_change(reason)`` is called when the verdict changes:
    ``reason`` is one line naming every crowded topic and its publishers (again when a name
    becomes known), '' once each has one again. :attr:`crowded` holds ``{topic: reason}`` now;
    :attr:`seen` every topic that ever had more than one, with its last reason (kept for the
    report after it clears).
    """

    def __init__(self, node, diagnostics, topics, subscriptions=None, on_change=None,
                 period=CHECK_PERIOD):
        self._node = node
        self._diagnostics = diagnostics
        self._subs = dict(subscriptions or {})
        self.topics = tuple(dict.fromkeys(list(topics) + list(self._subs)))
        self._on_change = on_change
        self.crowded = {}
        self.seen = {}
        self._domain = node.context.get_domain_id()
        node.create_timer(period, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        diagnostics.add(TASK, self.status)

    def _count(self, topic):
        count = self._node.count_publishers(topic)
        sub = self._subs.get(topic)
        return max(count, sub.get_publisher_count()) if sub is not None else count

    def check(self):
        """Look now; on a change, tell the node and publish the diagnostics at once."""
        crowded = {}
        for topic in self.topics:
            count = self._count(topic)
            if count > 1:
                infos = self._node.get_publishers_info_by_topic(topic)
                crowded[topic] = crowded_reason(
                    topic, count, sorted(endpoint_text(i) for i in infos), self._domain)
        changed = crowded != self.crowded  # a topic, or who publishes it (names come later)
        self.crowded = crowded
        self.seen.update(crowded)
        if not changed:
            return
        if self._on_change is not None:
            self._on_change(self.reason())
        self._diagnostics.publish()

    def reason(self):
        """'' while every watched topic has at most one publisher, else one line."""
        return '; '.join(self.crowded[t] for t in sorted(self.crowded))

    def status(self):
        values = {t: self._count(t) for t in self.topics}
        if self.crowded:
            return ERROR, self.reason(), values
        if self.seen:
            past = ', '.join(sorted(self.seen))
            return WARN, (f'one publisher on each again; earlier more than one on {past}: '
                          f'{"; ".join(self.seen[t] for t in sorted(self.seen))}'), values
        n = len(self.topics)
        watched = self.topics[0] if n == 1 else f'each of {n} loop topics'
        return OK, f'at most one publisher on {watched}', values
