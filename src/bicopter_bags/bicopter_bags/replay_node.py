"""Node ``replay``: publish a bag's messages with their recorded timing, and ``/clock``.

Publishes the serialized bytes as recorded (no deserialisation), each topic with the QoS its
publisher offered when recorded (reliable/best effort, volatile/transient local), from a playback
thread that sleeps until each message is due. ``/clock`` is published at ``clock_frequency`` with
the bag time that corresponds to now, so nodes with ``use_sim_time`` follow the bag. After the
last message (and ``loop`` off) the node exits when ``exit_when_done`` is set.
"""

import threading
import time

from bicopter_common.diagnostics import ERROR, OK, Diagnostics
from bicopter_common.msgtypes import message_class, qos_from_dict
from bicopter_common.node_main import run_node
from bicopter_common.params import ConfigError, Param, Parameters
from bicopter_common.qos import RELIABLE
from bicopter_common.stamps import from_ns
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from .errors import BagError
from .replay import CLOCK_TOPIC, BagSource, Timeline

REPLAY_DEPTH = 1000  # keep-last history of every replayed topic

SPECS = [
    Param('bag', '', 'bag directory (or .mcap / .db3 file) to replay', read_only=True),
    Param('rate', 1.0, 'playback speed factor', min=0.001, max=1000.0, read_only=True,
          why='a speed factor from 1/1000 to 1000'),
    Param('start_offset', 0.0, 'skip this much of the bag from its start', unit='s', min=0.0,
          read_only=True, why='a time into the bag'),
    Param('topics', [''], 'topics to replay; [""] = all', read_only=True,
          type=ParameterType.PARAMETER_STRING_ARRAY),
    Param('loop', False, 'start again at the end', read_only=True),
    Param('clock', True, 'publish /clock with the bag time', read_only=True),
    Param('clock_frequency', 100.0, '/clock publishing rate', unit='Hz', min=1.0, max=10000.0,
          read_only=True, why='from 1 Hz to 10 kHz'),
    Param('include_recorded_clock', False, 'also replay a /clock topic recorded in the bag',
          read_only=True),
    Param('delay', 1.0, 'wait this long after creating publishers (discovery) before playing',
          unit='s', min=0.0, max=60.0, read_only=True, why='a wait of at most a minute'),
    Param('wait_for_subscribers', 0, 'before playing, wait until every replayed topic has at '
          'least this many subscribers (0: do not wait; the delay still applies)', min=0,
          max=1000, read_only=True, why='0 = do not wait; up to 1000 subscribers'),
    Param('exit_when_done', True, 'shut the node down after the last message', read_only=True),
]


class ReplayNode(Node):
    """Shell around :class:`~bicopter_bags.replay.BagSource` and ``Timeline``."""

    def __init__(self):
        super().__init__('replay')
        self.params = Parameters(self, SPECS)
        p = self.params
        if not p['bag']:
            raise ConfigError('replay: parameter bag is empty (give -p bag:=PATH)')
        try:
            self.source = BagSource(p['bag'], [t for t in p['topics'] if t],
                                    p['include_recorded_clock'])
        except BagError as exc:
            raise ConfigError(str(exc)) from None
        self.publishers_by_topic = {}
        for topic in self.source.topics.values():
            try:
                cls = message_class(topic.type)
            except LookupError as exc:
                self.get_logger().warning(f'not replaying {topic.name}: {exc}')
                continue
            # a deep history: a reliable subscriber that falls behind gets every message
            qos = qos_from_dict(topic.offered_qos[0] if topic.offered_qos else {}, REPLAY_DEPTH)
            self.publishers_by_topic[topic.name] = self.create_publisher(cls, topic.name, qos)
        self.clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, RELIABLE)
                          if p['clock'] and CLOCK_TOPIC not in self.publishers_by_topic else None)
        self.published = 0
        self.passes = 0
        self.error = ''
        self.done = threading.Event()
        self._stop = threading.Event()
        self.diagnostics = Diagnostics(self, 'replay')
        self.diagnostics.add('replay', self._status)
        self._thread = threading.Thread(target=self._play, name='replay', daemon=True)
        self._thread.start()

    def _play(self):
        p = self.params
        if self._stop.wait(p['delay']) or not self._subscribed(p['wait_for_subscribers']):
            return
        try:
            while not self._stop.is_set():
                self._one_pass()
                self.passes += 1
                if not p['loop']:
                    break
        except BagError as exc:
            self.error = str(exc)
            self.get_logger().error(self.error)
        self.done.set()
        if not self._stop.is_set():
            self.get_logger().info(f'replay done: {self.published} messages in '
                                   f'{self.passes} pass(es)')
            if p['exit_when_done']:
                self.context.try_shutdown()

    def _subscribed(self, count):
        """Wait until every replayed topic has ``count`` subscribers; False when stopped."""
        while not all(pub.get_subscription_count() >= count
                      for pub in self.publishers_by_topic.values()):
            if self._stop.wait(0.05):
                return False
        return True

    def _one_pass(self):
        p = self.params
        timeline = Timeline(self.source.start_ns, p['rate'], p['start_offset'], time.monotonic())
        clock_period = 1.0 / p['clock_frequency']
        next_clock = time.monotonic()
        for topic, bag_ns, raw in self.source.messages(timeline.first_ns):
            due = timeline.due(bag_ns)
            while True:
                now = time.monotonic()
                if self.clock_pub is not None and now >= next_clock:
                    self.clock_pub.publish(Clock(clock=from_ns(max(0, min(
                        timeline.bag_time(now), bag_ns)))))
                    next_clock += clock_period * max(1, int((now - next_clock) / clock_period))
                if now >= due:
                    break
                wake = min(due, next_clock) if self.clock_pub is not None else due
                if self._stop.wait(max(0.0, wake - now)):
                    return
            pub = self.publishers_by_topic.get(topic)
            if pub is not None:
                pub.publish(raw)
                self.published += 1

    def _status(self):
        values = {'bag': self.params['bag'], 'published': self.published, 'passes': self.passes}
        if self.error:
            return ERROR, self.error, values
        return OK, 'done' if self.done.is_set() else 'playing', values

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


def main(args=None):
    run_node(ReplayNode, args)
