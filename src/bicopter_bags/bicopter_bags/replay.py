"""Replay core (ROS-free): which messages of a bag to play, and when.

A message recorded at bag time ``t`` (ns) is due at wall time
``wall_start + (t − bag_start − start_offset) / rate`` (seconds, monotonic clock); messages
before ``bag_start + start_offset`` are skipped. ``/clock`` carries the bag time that maps to
now. A recorded ``/clock`` topic is left out unless asked for, since the replay publishes its own.
A bag that a running recorder holds (:mod:`bicopter_bags.lock`) is refused.
"""

from dataclasses import dataclass

from .errors import BagError
from .lock import check_not_recorded
from .reader import check_topics, iter_messages, open_bag

CLOCK_TOPIC = '/clock'
# a replay into the graph that records the bag would be recorded into it again
REFUSAL = 'replay it once the recording has stopped'


@dataclass
class BagTopic:
    """A topic the replay publishes."""

    name: str
    type: str
    offered_qos: list     # offered QoS dicts as recorded (metadata.yaml keys)
    count: int


class BagSource:
    """The messages of a bag to replay: a topic filter, ``/clock`` left out unless asked."""

    def __init__(self, path, topics=None, include_clock=False):
        self.path = path
        check_not_recorded(path, REFUSAL)
        wanted = [t if t.startswith('/') else '/' + t for t in (topics or []) if t]
        with open_bag(path) as reader:
            if wanted:
                check_topics(reader, wanted)
            self.topics = {}
            for conn in reader.connections:
                if wanted and conn.topic not in wanted:
                    continue
                if conn.topic == CLOCK_TOPIC and not include_clock:
                    continue
                t = self.topics.get(conn.topic)
                if t is None:
                    self.topics[conn.topic] = BagTopic(conn.topic, conn.msgtype,
                                                       conn.offered_qos, conn.msgcount)
                else:
                    t.count += conn.msgcount
            self.start_ns = reader.start_ns if reader.message_count else 0
            self.end_ns = reader.end_ns if reader.message_count else 0
        if not self.topics:
            raise BagError(f'{path}: nothing to replay (no topics left after the filter)')

    @property
    def duration_ns(self):
        return max(0, self.end_ns - self.start_ns)

    def messages(self, start_ns=None):
        """``(topic, bag time ns, raw bytes)`` in time order from ``start_ns`` on."""
        with open_bag(self.path) as reader:
            for conn, t, raw in iter_messages(reader, set(self.topics)):
                if start_ns is not None and t < start_ns:
                    continue
                yield conn.topic, t, bytes(raw)


class Timeline:
    """Bag time ↔ wall time for one pass through the bag."""

    def __init__(self, bag_start_ns, rate=1.0, start_offset=0.0, wall_start=0.0):
        if not rate > 0:
            raise ValueError(f'rate must be > 0, got {rate}')
        if start_offset < 0:
            raise ValueError(f'start offset must be ≥ 0, got {start_offset}')
        self.rate = float(rate)
        self.first_ns = int(bag_start_ns + round(start_offset * 1e9))
        self.wall_start = float(wall_start)

    def due(self, bag_ns):
        """Wall time (s) at which the message recorded at ``bag_ns`` is published."""
        return self.wall_start + (bag_ns - self.first_ns) * 1e-9 / self.rate

    def bag_time(self, wall):
        """Bag time (ns) that corresponds to wall time ``wall``."""
        return self.first_ns + int(round((wall - self.wall_start) * self.rate * 1e9))
