"""Recorder core (ROS-free): which topics to record, bag naming, and a recording that writes
to disk in its own thread on a fixed schedule.

The ``recorder`` node (:mod:`bicopter_bags.recorder_node`) takes every serialized message from
its subscriptions and hands it to :meth:`Recording.write` with its receive time and publisher
sequence number. ``write`` only appends to an in-memory list, so the intake never waits for the
disk. A writer thread (:meth:`Recording.start`) wakes every ``flush_interval`` seconds, writes
what has collected to the :class:`~bicopter_bags.writer.BagWriter` and flushes it (chunk to the
file, ``metadata.yaml``, fsync in the background). So a message the recorder has taken is in the
file at most ``flush_interval`` plus the flush's own duration later: that, plus how long it
waited to be taken (the intake lag), bounds what a SIGKILL loses. Both durations are kept
(:attr:`Recording.flush_seconds`, the node reports them with the intake lag on ``/diagnostics``).

A write that fails (a full disk) stops the recording: the bag is cut back to its last complete
flush and closed, :attr:`Recording.error` says why, and later messages are counted in
:attr:`Recording.dropped` instead of written. So are messages beyond ``MAX_PENDING_BYTES`` when
the disk is too slow for the stream.
"""

from collections import deque
import datetime
import errno
from pathlib import Path
import re
import threading
import time

from .errors import BagError
from .writer import BagWriter

MAX_PENDING_BYTES = 256 << 20  # messages held for the writer thread before new ones are dropped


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

    ``custom_data()`` (optional) returns the bag's ``custom_data`` (str → str), asked at every
    flush. ``clock()`` gives monotonic seconds (injected for tests). ``holder`` is what the bag's
    lock file names while it is recorded (:mod:`bicopter_bags.lock`).
    """

    def __init__(self, path, storage='mcap', flush_interval=0.25, fsync=True,
                 custom_data=None, clock=time.monotonic, holder='recorder'):
        self.clock = clock
        self.flush_interval = float(flush_interval)
        self.writer = BagWriter(path, storage, fsync=fsync, holder=holder)
        self.path = self.writer.path
        self.custom_data = custom_data
        self.flushes = 0
        self._flushed = 0              # messages in the file as of the last complete flush
        self._topics_flushed = 0       # topics in metadata.yaml as of then
        self.flush_seconds = 0.0       # duration of the last flush
        self.max_flush_seconds = 0.0   # longest flush so far
        self.error = ''                # why the recording stopped ('' while it runs)
        self._dropped_in = 0           # refused by write (after an error, or over the bound)
        self._dropped_queued = 0       # queued when the error came
        self._pending = deque()        # (topic, stamp ns, data, sequence); thread-safe
        self._bytes_in = 0             # queued bytes, counted by the intake only
        self._bytes_out = 0            # and by the writer thread only: no shared counter
        self._lock = threading.Lock()  # the BagWriter: writer thread vs add_topic/close
        self._wake = threading.Event()
        self._thread = None
        self._closed = False

    def start(self):
        """Start the writer thread (flushes every ``flush_interval`` until :meth:`close`)."""
        self._thread = threading.Thread(target=self._run, name='bag_writer', daemon=True)
        self._thread.start()

    def _run(self):
        due = self.clock() + self.flush_interval
        while not self._wake.wait(max(0.0, due - self.clock())):
            self.flush()
            # flushes start on a fixed schedule; one that ran long is followed at once
            due = max(due + self.flush_interval, self.clock())

    def add_topic(self, name, type_name, definition, type_hash, offered_qos=()):
        with self._lock:
            return self.writer.add_topic(name, type_name, definition, type_hash, offered_qos)

    def write(self, topic, timestamp_ns, data, sequence=0):
        """Queue one message for the next flush (never blocks on the disk)."""
        if self.error or self._bytes_in - self._bytes_out > MAX_PENDING_BYTES:
            self._dropped_in += 1
            return
        self._pending.append((topic, int(timestamp_ns), data, sequence))
        self._bytes_in += len(data)

    def flush(self):
        """Write the queued messages and flush the bag; on a failed write stop (see module)."""
        with self._lock:
            if self.error or self.writer.closed:
                return
            pending = self._pending
            if not pending and len(self.writer.topics) == self._topics_flushed:
                return  # nothing new: no write, no fsync
            start = self.clock()
            try:
                for _ in range(len(pending)):  # what is queued now; later ones wait
                    topic, stamp, data, sequence = pending.popleft()
                    self._bytes_out += len(data)
                    self.writer.write(topic, stamp, data, sequence)
                if self.custom_data is not None:
                    self.writer.custom_data = self.custom_data()
                self.writer.flush()
            except (OSError, BagError) as exc:
                self._fail(exc)
                return
            self.flushes += 1
            self._flushed = self.writer.message_count
            self._topics_flushed = len(self.writer.topics)
            self.flush_seconds = self.clock() - start
            self.max_flush_seconds = max(self.max_flush_seconds, self.flush_seconds)

    def _fail(self, exc):
        if isinstance(exc, OSError):
            what = {errno.ENOSPC: 'disk full', errno.EDQUOT: 'disk quota exceeded',
                    errno.EFBIG: 'file size limit reached'}.get(exc.errno, 'write failed')
            self.error = f'{what} ({exc.strerror or exc}); recording stopped'
        else:
            self.error = f'write failed ({exc}); recording stopped'
        self._dropped_queued += len(self._pending)
        self._pending.clear()
        self.writer.abandon()

    def close(self):
        """Stop the writer thread, write what is queued and finish the bag."""
        if self._closed:
            return
        self._closed = True
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=30.0)
        self.flush()
        with self._lock:
            if self.error:
                return
            try:
                self.writer.close()
            except (OSError, BagError) as exc:
                self._fail(exc)
                return
            self._flushed = self.writer.message_count

    @property
    def dropped(self):
        """Messages taken but not written (after an error, or beyond the pending bound)."""
        return self._dropped_in + self._dropped_queued

    @property
    def message_count(self):
        """Messages in the bag's file (as of the last complete flush)."""
        return self._flushed

    def counts(self):
        """``{topic: messages written}``."""
        return {name: t.count for name, t in self.writer.topics.items()}
