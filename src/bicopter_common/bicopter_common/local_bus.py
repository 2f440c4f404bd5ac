"""Delivery inside a composed process: a loop message from one node of the process to another
without DDS.

In a process of its own a node's loop topics go through Fast DDS: every message is written
(serialised bytes handed to the DataWriter) and taken (the EventsExecutor wakes, the bytes come
back to Python), about 70 µs of CPU each way per message on this project's 2-core machine. In
``bicopter_common container`` (``bicopter launch --composed``) the loop's nodes share one process
and one executor, and most of those messages go from one of them to another. With the bus
enabled (:func:`enable`, which the container calls before it makes its nodes):

- a message published through :func:`publisher` on a topic that a node of the process
  subscribed to through :func:`subscription` is queued for that subscription's callback (the
  same raw bytes) and handed to it by the executor as a task of its own (``create_task``: 5 µs
  on the EventsExecutor, which takes no guard conditions), in publication order — after the
  callback that published it, never inside it;
- it goes to DDS as well only when a subscription outside the process has matched (the
  recorder, the launcher's monitor, ``bicopter topic echo``): the publisher's matched count
  above the process's own subscriptions on the topic;
- a subscription of the process drops what DDS brings it on a topic that a node of the process
  publishes: the same messages, which it already had from the bus. Each loop topic has one
  publisher (:mod:`bicopter_common.sole_publisher` reports a second one), so nothing else can
  come that way.

The DDS endpoints are all still made, so the graph, QoS matching, the writers' matched counts
and every tool outside the process see the same topics as without the bus. Without
:func:`enable` (a node in a process of its own), :func:`publisher` and :func:`subscription` are
``create_publisher`` and ``create_subscription(raw=True)``.
"""

from collections import defaultdict, deque

from rclpy.serialization import serialize_message

#: Most messages queued on the bus at once; beyond it the oldest is dropped and counted (only a
#: process starved of CPU in real time comes near it; lockstep waits for each step)
QUEUE_LIMIT = 10_000

_bus = None


def enable():
    """Make this process's bus (before its nodes are made); returns it."""
    global _bus
    _bus = LocalBus()
    return _bus


def active():
    """The process's :class:`LocalBus`, or None."""
    return _bus


def publisher(node, msg_type, topic, qos):
    """A publisher of ``topic`` for ``node``: rclpy's, or one that delivers on the bus."""
    pub = node.create_publisher(msg_type, topic, qos)
    return pub if _bus is None else _bus.wrap(node, pub)


def subscription(node, msg_type, topic, take, qos):
    """A raw subscription of ``topic`` for ``node`` whose ``take(raw bytes)`` gets every
    message: rclpy's, or one also fed by the bus."""
    if _bus is None:
        return node.create_subscription(msg_type, topic, take, qos, raw=True)
    return _bus.subscribe(node, msg_type, topic, take, qos)


class LocalBus:
    """The topics that publishers and subscriptions of this process share (see the module)."""

    def __init__(self):
        self._takers = defaultdict(list)  # resolved topic → take callbacks of this process
        self._published = set()  # resolved topics a publisher of this process writes
        self._queue = deque()
        self.counts = {'delivered': 0, 'dds_copies_dropped': 0, 'queue_overflow': 0}

    def wrap(self, node, pub):
        self._published.add(pub.topic_name)
        return BusPublisher(self, node, pub)

    def subscribe(self, node, msg_type, topic, take, qos):
        name = node.resolve_topic_name(topic)
        sub = node.create_subscription(msg_type, topic,
                                       lambda raw: self._from_dds(name, take, raw), qos, raw=True)
        self._takers[name].append(take)
        return sub

    def local_subscriptions(self, topic):
        """How many subscriptions of this process take ``topic`` (resolved name)."""
        return len(self._takers.get(topic, ()))

    def post(self, executor, topic, raw):
        """Queue ``raw`` for every subscription of this process on ``topic``; ``executor`` (the
        process's) hands each to its callback."""
        for take in self._takers.get(topic, ()):
            if len(self._queue) >= QUEUE_LIMIT:
                self._queue.popleft()  # its task delivers the next one instead
                self.counts['queue_overflow'] += 1
            else:
                executor.create_task(self._deliver)
            self._queue.append((take, raw))

    def _from_dds(self, topic, take, raw):
        if topic in self._published:
            self.counts['dds_copies_dropped'] += 1
            return
        take(raw)

    def _deliver(self):
        if self._queue:
            take, raw = self._queue.popleft()
            self.counts['delivered'] += 1
            take(raw)


class BusPublisher:
    """An rclpy publisher whose messages also go to this process's subscriptions of its topic."""

    def __init__(self, bus, node, pub):
        self._bus = bus
        self._node = node
        self._pub = pub
        self.topic_name = pub.topic_name

    def publish(self, msg):
        raw = msg if isinstance(msg, bytes) else serialize_message(msg)
        self._bus.post(self._node.executor, self.topic_name, raw)
        if self._pub.get_subscription_count() > self._bus.local_subscriptions(self.topic_name):
            self._pub.publish(raw)

    def get_subscription_count(self):
        """Subscriptions matched, in the process and outside it (rclpy's count)."""
        return self._pub.get_subscription_count()

    @property
    def handle(self):
        return self._pub.handle
