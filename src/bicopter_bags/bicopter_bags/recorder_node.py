"""Node ``recorder``: every topic of the graph (or a selection) into a rosbag2 bag.

Subscribes with ``raw=True`` (the serialized CDR bytes go to the bag untouched), with a QoS
matched to each topic's publishers (reliable where they all are) and a deep history
(``queue_depth``), and scans the graph every ``discovery_period`` for topics that appear later.

rclpy's executor costs a wait-set rebuild per callback, which caps a Python subscriber at about
a thousand messages per second in all. So the subscriptions live on a hidden intake node that is
in no executor, and an intake thread drains them directly (``take_message`` until empty, every
2 ms while messages flow; when none do it blocks in a wait set, costing no CPU). The intake
only queues each message: the disk is written by the recording's writer thread
(:class:`~bicopter_bags.recorder.Recording`), so neither a slow disk nor a graph scan (which
holds the subscription table only to swap it) ever holds the intake up.

A recorder that gets too little CPU for the stream still loses messages: its reader histories
overflow (``queue_depth``), and, for reliable topics, messages its starved DDS threads did not
take in time are repaired only while they are in the publisher's history (the lockstep profile
keeps 100). Those are **counted**: every message carries its publisher's sequence number
(:mod:`bicopter_bags.missed`), and the gaps go to ``/diagnostics`` (WARN) and into the bag's
``custom_data`` (``bicopter bag info`` shows them).

Services ``recorder/start`` and ``recorder/stop`` (std_srvs/Trigger) open and close bags; a
SIGINT/SIGTERM closes the bag completely. A full disk stops the recording (ERROR on
``/diagnostics`` with the reason; the bag keeps everything up to its last flush) and leaves the
node running. Timestamps are receive times on the node's clock, so with ``use_sim_time`` the bag
is in simulation time.
"""

from contextlib import ExitStack
import json
import sys
import threading
import time

from bicopter_common.diagnostics import ERROR, OK, WARN, Diagnostics
from bicopter_common.msgtypes import (message_class, message_definition, qos_matching_publishers,
                                      qos_to_dict)
from bicopter_common.node_main import run_node
from bicopter_common.params import ConfigError, Param, Parameters
from rcl_interfaces.msg import ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from std_srvs.srv import Trigger

from .errors import BagError
from .metadata import BEFORE_KEY, MISSED_KEY
from .missed import MissedCounter
from .recorder import Recording, TopicSelector, default_bag_name, unique_bag_path

# Fast DDS (the default rmw) keeps at most 5000 samples per reader (its default resource limit,
# measured: a depth of 20000 held 5000), so a deeper history is not offered.
MAX_QUEUE_DEPTH = 5000
BATCH_PERIOD = 0.002  # s between intake passes while messages flow
IDLE_WAIT = 0.05      # s at most in the wait set (new subscriptions and a stop are seen then)

SPECS = [
    Param('output_dir', 'bags', 'directory in which each bag directory is created',
          read_only=True),
    Param('bag_name', '', 'name of the first bag directory; empty = bicopter_<UTC time>',
          read_only=True),
    Param('storage', 'mcap', 'bag storage format', choices=('mcap', 'sqlite3'), read_only=True),
    Param('topics', [''], 'exact topic names to record; [""] = no list (every topic unless '
          'regex is set)', type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True),
    Param('regex', '', 'record topics whose absolute name matches this regular expression',
          read_only=True),
    Param('exclude', '', 'leave out topics whose absolute name matches this regular expression',
          read_only=True),
    Param('include_hidden', False, 'also record hidden topics (a name part starting with _)',
          read_only=True),
    Param('autostart', True, 'open a bag at start-up (else wait for recorder/start)',
          read_only=True),
    Param('flush_interval', 0.25, 'time between flushes to disk; a SIGKILL loses what arrived '
          'in the last flush_interval plus the flush and intake lag (docs/bags.md)',
          unit='s', min=0.01, max=5.0, why='what a crash or a power loss takes grows with '
          'it: at most 5 s; at least 10 ms, a flush (and fsync) being a disk write'),
    Param('discovery_period', 0.25, 'time between graph scans for new topics', unit='s',
          min=0.02, max=2.0, read_only=True, why='a new topic is recorded from the next scan '
          'on: at most 2 s of it missed; at least 20 ms, a scan costs CPU'),
    Param('topic_wait', 5.0, 'a named topic (`topics`) no publisher has offered this long '
          'after the start gets one warning line', unit='s', min=0.5, max=600.0, read_only=True,
          why='at least 0.5 s, discovery taking that long on a busy machine; at most 10 min'),
    Param('fsync', True, 'fsync on every flush (survives power loss, not only a crash)',
          read_only=True),
    Param('queue_depth', MAX_QUEUE_DEPTH, 'subscription history depth: messages held per topic '
          'while the intake is behind (Fast DDS keeps at most 5000)', min=1,
          max=MAX_QUEUE_DEPTH, read_only=True, why='Fast DDS keeps at most 5000 samples per '
          'reader (measured: a depth of 20000 held 5000)'),
]


class RecorderNode(Node):
    """Shell around :class:`~bicopter_bags.recorder.Recording`."""

    def __init__(self):
        super().__init__('recorder')
        self.params = Parameters(self, SPECS, on_change=self._on_params)
        p = self.params
        try:
            self.selector = TopicSelector(p['topics'], p['regex'], p['exclude'],
                                          p['include_hidden'])
        except ValueError as exc:
            raise ConfigError(f'recorder: {exc}') from None
        self.recording = None
        self.missed = MissedCounter()
        self.failure = ''                  # why the last bag stopped early ('' = it did not)
        # topic -> (subscription, reliable?, bag topic); replaced whole, never changed in place,
        # so the intake thread reads it without a lock
        self.subscriptions_by_topic = {}
        self.skipped = {}                  # topic -> reason it is not recorded
        self.bags = []
        self.intake_lag = 0.0              # s, longest receive-to-take wait since last report
        self._types = {}                   # type name -> (class, definition, hash)
        self._publisher_counts = {}        # topic -> publishers at the last scan
        self._lock = threading.Lock()      # held by the intake for one pass; by start/stop
        self._graph_lock = threading.RLock()  # discovery vs start/stop/close (never the intake)
        self._intake = Node('_recorder_intake', namespace=self.get_namespace(),
                            context=self.context, use_global_arguments=False,
                            start_parameter_services=False, enable_rosout=False)
        self._sim_time = self.get_parameter('use_sim_time').value
        self._stop_intake = threading.Event()
        self._intake_thread = threading.Thread(target=self._intake_loop, name='recorder_intake',
                                               daemon=True)
        self.create_service(Trigger, 'recorder/start', self._on_start)
        self.create_service(Trigger, 'recorder/stop', self._on_stop)
        # wall clock: discovery must run before sim time starts (a lockstep plant holds step 0
        # until the recorder has subscribed)
        self.create_timer(p['discovery_period'], self._discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = Diagnostics(self, 'recorder')
        self.diagnostics.add('recording', self._status)
        self._closed = False
        self._intake_thread.start()
        if self.selector.topics:
            self._wait_timer = self.create_timer(p['topic_wait'], self._warn_missing_topics,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        if p['autostart']:
            ok, message = self.start()
            if not ok:
                raise ConfigError(message)

    def _warn_missing_topics(self):
        """One line, once, naming the topics asked for by name that nothing publishes."""
        self._wait_timer.cancel()
        missing = sorted(self.selector.topics - set(self._publisher_counts))
        if missing:
            self.get_logger().warning(
                f'no publisher of {", ".join(missing)} after {self.params["topic_wait"]:g} s: '
                'not recorded until one appears (`bicopter topic list` shows what there is)')

    def _on_params(self, changed):
        if 'flush_interval' in changed and self.recording is not None:
            self.recording.flush_interval = float(changed['flush_interval'])

    # bags ---------------------------------------------------------------------------------------
    def start(self):
        """Open a new bag; ``(ok, message)``."""
        if self.recording is not None:
            return False, f'already recording to {self.recording.path}'
        p = self.params
        name = p['bag_name'] if p['bag_name'] and not self.bags else \
            (p['bag_name'] or default_bag_name())
        path = unique_bag_path(p['output_dir'], name)
        missed = MissedCounter()
        try:
            recording = Recording(path, p['storage'], p['flush_interval'], fsync=p['fsync'],
                                  custom_data=lambda: _custom_data(missed),
                                  holder=f'recorder node {self.get_fully_qualified_name()}')
        except (BagError, OSError) as exc:
            return False, f'cannot create bag {path}: {exc}'
        recording.start()
        with self._lock:
            self.recording = recording
            self.missed = missed
            self.failure = ''
            self.subscriptions_by_topic = {}
        self.bags.append(path)
        self._discover()
        self.get_logger().info(f'recording to {path}')
        return True, f'recording to {path}'

    def stop(self, log=True):
        """Close the current bag; ``(ok, message)``."""
        with self._graph_lock:
            return self._stop(log)

    def _stop(self, log):
        with self._lock:
            if self.recording is None:
                return False, 'not recording'
            rec = self.recording
            self._drain(rec)  # what arrived up to now goes in
            subs, self.subscriptions_by_topic = self.subscriptions_by_topic, {}
            self.recording = None
        for entry in subs.values():
            self._intake.destroy_subscription(entry[0])
        rec.close()
        if rec.error:
            self.failure = f'{rec.path}: {rec.error}'
        message = f'closed {rec.path}: {rec.message_count} messages'
        if rec.error:
            message += f' ({rec.error}; {rec.dropped} messages not written)'
        if self.missed.missed:
            message += f'; {self.missed.missed} missed (publisher sequence gaps)'
        if log:
            self.get_logger().info(message)
        else:  # shutting down: the logger's rosout publisher is gone
            print(message, file=sys.stderr)
        return True, message

    def _on_start(self, _request, response):
        response.success, response.message = self.start()
        return response

    def _on_stop(self, _request, response):
        response.success, response.message = self.stop()
        return response

    def close(self):
        with self._graph_lock:
            if self._closed:
                return
            self._closed = True
            self._stop_intake.set()
            self._intake_thread.join(timeout=5.0)
            if self.recording is not None:
                self._stop(log=False)
            self._intake.destroy_node()

    # intake --------------------------------------------------------------------------------------
    def _drain(self, rec, table=None, limit=1000):
        """Take up to ``limit`` waiting messages per subscription of ``table`` (default: all)
        into ``rec``; return how many."""
        got = 0
        clock = self.get_clock()
        missed = self.missed
        lag = self.intake_lag
        table = self.subscriptions_by_topic if table is None else table
        for sub, _, bag_topic in table.values():
            name = bag_topic.name
            first = None
            for _ in range(limit):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except (InvalidHandle, RuntimeError):  # destroyed, or context shut down
                    break
                if taken is None:
                    break
                data, info = taken
                received = info['received_timestamp']
                if first is None:
                    first = received
                seq = info.get('publication_sequence_number') or 0
                missed.add(name, seq)
                rec.write(bag_topic, clock.now().nanoseconds if self._sim_time else received,
                          data, seq)
                got += 1
            if first is not None:  # the oldest one taken: how long it waited
                lag = max(lag, time.time() - first * 1e-9)
        self.intake_lag = lag
        return got

    def _intake_loop(self):
        """Drain, in batches while messages flow; block in a wait set while none do."""
        while not self._stop_intake.is_set():
            with self._lock:
                rec = self.recording
                got = self._drain(rec) if rec is not None and not rec.error else 0
            if got:
                self._stop_intake.wait(BATCH_PERIOD)  # let a batch collect: fewer, fuller passes
            else:
                self._wait_for_messages(IDLE_WAIT)

    def _wait_for_messages(self, timeout):
        """Block until a subscription has a message or ``timeout`` (s) passes; no CPU while
        idle (a poll of 16 subscriptions every millisecond cost 8 % of a core)."""
        table = self.subscriptions_by_topic
        if not table:
            self._stop_intake.wait(timeout)
            return
        try:
            with ExitStack() as stack:
                for sub, _, _ in table.values():
                    stack.enter_context(sub.handle)
                stack.enter_context(self.context.handle)
                wait_set = _rclpy.WaitSet(len(table), 0, 0, 0, 0, 0, self.context.handle)
                wait_set.clear_entities()
                for sub, _, _ in table.values():
                    wait_set.add_subscription(sub.handle)
                wait_set.wait(int(timeout * 1e9))
        except (InvalidHandle, RuntimeError):  # a subscription went, or the context shut down
            self._stop_intake.wait(0.001)

    # graph ---------------------------------------------------------------------------------------
    def _discover(self):
        """Subscribe to new topics. Graph queries and subscription set-up run without the
        intake's lock; only swapping in the new subscription table takes it (microseconds)."""
        with self._graph_lock:
            if not self._closed:
                self._discover_unlocked()

    def _discover_unlocked(self):
        rec = self.recording
        if rec is None:
            return
        if rec.error:  # a full disk: stop cleanly, keep the node (and its services) up
            self.get_logger().error(f'{rec.path}: {rec.error}')
            self.stop()
            return
        current = self.subscriptions_by_topic
        added, replaced = {}, []
        for topic, types in self.get_topic_names_and_types():
            if not self.selector.wants(topic):
                continue
            count = self.count_publishers(topic)
            if topic in current and self._publisher_counts.get(topic) == count:
                continue  # nothing changed (the cheap check: this runs 4 times a second)
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far: their publisher's QoS is not known yet
            self._publisher_counts[topic] = len(infos)
            self.missed.publishers(topic, len(infos))
            qos = qos_matching_publishers(infos, self.params['queue_depth'])
            reliable = qos.reliability == ReliabilityPolicy.RELIABLE
            entry = current.get(topic)
            if entry is not None and (reliable or not entry[1]):
                continue
            if len(types) != 1:
                self.skipped[topic] = f'several types {types}'
                continue
            sub = self._subscribe(rec, topic, types[0], infos, qos, reliable)
            if sub is not None:
                added[topic] = sub
                if entry is not None:  # a best-effort publisher joined: re-subscribe
                    replaced.append(entry[0])
        if not added:
            return
        with self._lock:
            if self.recording is not rec:
                stale = [entry[0] for entry in added.values()]
            else:
                for old in replaced:
                    self._drain(rec, {t: e for t, e in current.items() if e[0] is old})
                self.subscriptions_by_topic = {**self.subscriptions_by_topic, **added}
                stale = replaced
        for sub in stale:
            self._intake.destroy_subscription(sub)

    def _subscribe(self, rec, topic, type_name, infos, qos, reliable):
        try:
            if type_name not in self._types:
                self._types[type_name] = (message_class(type_name),
                                          *message_definition(type_name))
            cls, definition, type_hash = self._types[type_name]
        except (LookupError, ValueError) as exc:
            if topic not in self.skipped:
                self.get_logger().warning(f'not recording {topic}: {exc}')
            self.skipped[topic] = str(exc)
            return None
        bag_topic = rec.add_topic(topic, type_name, definition, type_hash,
                                  [qos_to_dict(i.qos_profile) for i in infos])
        # the callback is never called: the intake thread takes the messages itself
        sub = self._intake.create_subscription(cls, topic, _never_called, qos, raw=True)
        self.skipped.pop(topic, None)
        return sub, reliable, bag_topic

    def _status(self):
        lag, self.intake_lag = self.intake_lag, 0.0
        rec = self.recording
        if rec is None:
            if self.failure:
                return ERROR, self.failure, {'bags': len(self.bags)}
            return OK, 'idle', {'bags': len(self.bags)}
        missed = self.missed
        values = {'bag': rec.path, 'topics': len(rec.writer.topics),
                  'messages': rec.message_count, 'flushes': rec.flushes,
                  'flush_ms': round(rec.flush_seconds * 1e3, 1),
                  'max_flush_ms': round(rec.max_flush_seconds * 1e3, 1),
                  'intake_lag_ms': round(lag * 1e3, 1),
                  'missed': missed.missed, 'dropped': rec.dropped,
                  'skipped': len(self.skipped)}
        if rec.error:
            return ERROR, f'{rec.path}: {rec.error}', values
        if missed.missed:
            return WARN, (f'{missed.missed} messages missed (publisher sequence gaps): ' +
                          ', '.join(f'{t} {n}' for t, n in missed.missed_by_topic().items())), \
                values
        if rec.dropped:
            return WARN, f'{rec.dropped} messages dropped: the disk is too slow', values
        if self.skipped:
            return WARN, 'not recording: ' + ', '.join(sorted(self.skipped)), values
        return OK, 'recording', values


def _custom_data(missed):
    """The bag's ``custom_data``: what the recording missed and what came before it started."""
    out = {MISSED_KEY: json.dumps(missed.missed_by_topic()),
           BEFORE_KEY: json.dumps(missed.before_by_topic())}
    if missed.uncounted():
        out['uncounted_topics'] = json.dumps(missed.uncounted())
    return out


def _never_called(_data):
    raise RuntimeError('recorder intake subscriptions are drained by the intake thread')


def main(args=None):
    run_node(RecorderNode, args)
