"""Recorder core (ROS-free): which topics to record, bag naming, and a recording with bounded flush.

The ``recorder`` node (:mod:`bicopter_bags.recorder_node`) subscribes to the graph and hands
every serialized message to :meth:`Recording.write` with its receive time; the core writes it to a
:class:`~bicopter_bags.bagfile.BagWriter` and flushes whenever ``flush_interval`` seconds have
passed since the last flush (checked on every message and by the node's timer), so at most that
much is lost to a SIGKILL.
"""

import datetime
from pathlib import Path
import re

from .bagfile import BagError, BagWriter

class TopicSelector:
    """Decides which topics a recording takes.

    ``topics``: exact names (absolute, or relative to ``/``); ``regex``: a pattern searched in
    the absolute name; with neither, every topic. ``exclude``: a pattern that removes topics.
    Hidden topics (a path element starting with ``_``) only with ``include_hidden``.
    """

    def __init__(self, topics=(), regex='', exclude='', include_hidden=False):
        self.topics = {t if t.startswith('/') else '/' + t for t in topics if t}
        try:
            self.regex = re.compile(regex) if regex else None
            self.exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f'bad regular expression: {exc}') from None
        self.include_hidden = include_hidden

    @property
    def everything(self):
        return not self.topics and self.regex is None

    def wants(self, name):
        if not self.include_hidden and any(p.startswith('_') for p in name.split('/')):
            return False
        if self.exclude is not None and self.exclude.search(name):
            return False
        if self.everything:
            return True
        return name in self.topics or (self.regex is not None and bool(self.regex.search(name)))


def default_bag_name(now=None, prefix='bicopter'):
    """``bicopter_YYYY_MM_DD-HH_MM_SS`` (UTC), like rosbag2's ``rosbag2_…`` names."""
    now = now or datetime.datetime.now(datetime.timezone.utc)
    return f'{prefix}_{now.strftime("%Y_%m_%d-%H_%M_%S")}'


def unique_bag_path(output_dir, name):
    """``output_dir/name``, or ``name_2``, ``name_3`` … if that exists."""
    base = Path(output_dir) / name
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f'{base.name}_{n}')
    return path


class Recording:
    """One bag being recorded.

    ``clock()`` gives monotonic seconds for the flush schedule (injected for tests).
    """

    def __init__(self, path, storage='mcap', flush_interval=0.5, clock=None, fsync=True,
                 custom_data=None):
        import time
        self.clock = clock or time.monotonic
        self.flush_interval = float(flush_interval)
        self.writer = BagWriter(path, storage, fsync=fsync, custom_data=custom_data)
        self.path = self.writer.path
        self.last_flush = self.clock()
        self.flushes = 0
        self.write_errors = 0

    def add_topic(self, name, type_name, definition, type_hash, offered_qos=()):
        return self.writer.add_topic(name, type_name, definition, type_hash, offered_qos)

    def write(self, topic, timestamp_ns, data):
        try:
            self.writer.write(topic, int(timestamp_ns), data)
        except (OSError, BagError):
            self.write_errors += 1
            return
        self.maybe_flush()

    def maybe_flush(self):
        """Flush if ``flush_interval`` has passed since the last one; return whether it did."""
        now = self.clock()
        if now - self.last_flush < self.flush_interval:
            return False
        self.flush()
        return True

    def flush(self):
        self.writer.flush()
        self.last_flush = self.clock()
        self.flushes += 1

    def close(self):
        self.writer.close()

    @property
    def message_count(self):
        return self.writer.message_count

    def counts(self):
        """``{topic: messages written}``."""
        return {name: t.count for name, t in self.writer.topics.items()}
