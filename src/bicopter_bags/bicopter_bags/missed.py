"""Messages a recording missed, counted from the publishers' sequence numbers (ROS-free).

DDS numbers the samples of each publisher (data writer) 1, 2, 3 …, whether or not anyone is
subscribed, and rmw hands the number to the subscriber with every message
(``publication_sequence_number`` of the message info). So for a topic with one publisher:

- the first number seen, minus one, is what was published **before** the recording subscribed;
- a jump from *n* to *n + k* means *k − 1* messages that reached the topic but not the bag
  (**missed**: lost in transport, overwritten in a history, dropped by a full queue);
- a number that goes back means the publisher was restarted: counting starts again from it.

rclpy does not pass the publisher's identity with a raw message, and the samples of several
publishers on one topic interleave, so a topic is counted only while it has exactly one
publisher; :attr:`TopicGaps.counted` says whether it was.
"""

from dataclasses import dataclass


@dataclass
class TopicGaps:
    """Sequence-number bookkeeping for one topic (counts are messages)."""

    last: int = 0          # last publication sequence number seen (0 = none yet)
    missed: int = 0        # gaps while recording
    before: int = 0        # published before the first message reached the recording
    restarts: int = 0      # times the sequence went back (a publisher restarted)
    counted: bool = True   # False once the topic had more than one publisher

    def add(self, seq):
        """Account for one message with publication sequence number ``seq`` (int or None)."""
        if not self.counted or not seq or seq < 0:
            return  # several publishers, or an rmw that does not number its samples
        if self.last == 0:
            self.before = seq - 1
        elif seq > self.last + 1:
            self.missed += seq - self.last - 1
        elif seq <= self.last:
            self.restarts += 1
        self.last = seq


class MissedCounter:
    """Per-topic :class:`TopicGaps` of one recording."""

    def __init__(self):
        self.topics = {}

    def add(self, topic, seq):
        gaps = self.topics.get(topic)
        if gaps is None:
            gaps = self.topics[topic] = TopicGaps()
        gaps.add(seq)

    def publishers(self, topic, count):
        """Tell how many publishers ``topic`` has now; more than one stops its counting."""
        if count > 1:
            self.topics.setdefault(topic, TopicGaps()).counted = False

    @property
    def missed(self):
        """Messages missed while recording, all counted topics together."""
        return sum(g.missed for g in self.topics.values())

    def missed_by_topic(self):
        """``{topic: missed}`` for the topics that missed any."""
        return {t: g.missed for t, g in sorted(self.topics.items()) if g.missed}

    def before_by_topic(self):
        """``{topic: messages published before the recording got the first one}`` (non-zero)."""
        return {t: g.before for t, g in sorted(self.topics.items()) if g.before}

    def uncounted(self):
        """Topics not counted because they had several publishers."""
        return sorted(t for t, g in self.topics.items() if not g.counted)
