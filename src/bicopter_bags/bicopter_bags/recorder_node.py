"""Node ``recorder``: every topic of the graph (or a selection) into a rosbag2 bag.

Subscribes with ``raw=True`` (the serialized CDR bytes go to the bag untouched), with a QoS
matched to each topic's publishers (reliable where they all are, so nothing that reaches the
recorder is lost), and scans the graph every ``discovery_period`` for topics that appear later.

rclpy's executor costs a wait-set rebuild per callback, which caps a Python subscriber at about
a thousand messages per second in all. So the subscriptions live on a hidden intake node that is
in no executor, and an intake thread drains them directly (``take_message`` until empty, then
a 1 ms nap when nothing came), writing each message and flushing on schedule.
Services ``recorder/start`` and ``recorder/stop`` (std_srvs/Trigger) open and close bags; a
SIGINT/SIGTERM closes the bag completely (``close`` runs from ``run_node``). Timestamps are receive
times on the node's clock, so with ``use_sim_time`` the bag is in simulation time.
"""

import signal
import sys
import threading

from bicopter_common.diagnostics import ERROR, OK, WARN, Diagnostics
from bicopter_common.msgtypes import (message_class, message_definition, qos_matching_publishers,
                                      qos_to_dict)
from bicopter_common.node_main import run_node
from bicopter_common.params import ConfigError, Param, Parameters
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from std_srvs.srv import Trigger

from .bagfile import BagError
from .recorder import Recording, TopicSelector, default_bag_name, unique_bag_path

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
    Param('flush_interval', 0.5, 'time between flushes to disk: bound on what a SIGKILL loses',
          unit='s', min=0.01, max=60.0),
    Param('discovery_period', 0.25, 'time between graph scans for new topics', unit='s',
          min=0.02, max=10.0, read_only=True),
    Param('fsync', True, 'fsync on every flush (survives power loss, not only a crash)'),
    Param('queue_depth', 1000, 'subscription history depth: messages buffered while busy',
          min=1, max=100000, read_only=True),
]


class RecorderNode(Node):
    """Shell around :class:`~bicopter_bags.recorder.Recording`."""

    def __init__(self):
        super().__init__('recorder')
        self.params = Parameters(self, SPECS)
        p = self.params
        try:
            self.selector = TopicSelector(p['topics'], p['regex'], p['exclude'],
                                          p['include_hidden'])
        except ValueError as exc:
            raise ConfigError(f'recorder: {exc}') from None
        self.recording = None
        self.subscriptions_by_topic = {}   # topic -> (subscription, reliable?, bag topic)
        self.skipped = {}                  # topic -> reason it is not recorded
        self.bags = []
        self._lock = threading.Lock()      # recording and subscriptions: executor vs intake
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
        # Ctrl-C / SIGTERM: drain what has arrived and close the bag while the context is still
        # valid (rclpy's own handler shuts the context down first, and a shut-down context can
        # no longer take the messages waiting in the subscriptions). The executor wakes at least
        # every discovery_period, so the handler runs within that.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        self._intake_thread.start()
        if p['autostart']:
            ok, message = self.start()
            if not ok:
                raise ConfigError(message)

    # bags ---------------------------------------------------------------------------------------
    def start(self):
        """Open a new bag; ``(ok, message)``."""
        if self.recording is not None:
            return False, f'already recording to {self.recording.path}'
        p = self.params
        name = p['bag_name'] if p['bag_name'] and not self.bags else \
            (p['bag_name'] or default_bag_name())
        path = unique_bag_path(p['output_dir'], name)
        try:
            recording = Recording(path, p['storage'], p['flush_interval'], fsync=p['fsync'])
        except (BagError, OSError) as exc:
            return False, f'cannot create bag {path}: {exc}'
        with self._lock:
            self.recording = recording
            self.subscriptions_by_topic = {}
        self.bags.append(path)
        self._discover()
        self.get_logger().info(f'recording to {path}')
        return True, f'recording to {path}'

    def stop(self, log=True):
        """Close the current bag; ``(ok, message)``."""
        with self._lock:
            if self.recording is None:
                return False, 'not recording'
            self._drain(self.recording)  # what arrived up to now goes in
            for entry in self.subscriptions_by_topic.values():
                self._intake.destroy_subscription(entry[0])
            self.subscriptions_by_topic = {}
            rec, self.recording = self.recording, None
            rec.close()
        message = f'closed {rec.path}: {rec.message_count} messages'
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

    def _on_signal(self, signum, _frame):
        # Python runs this in the main thread between two bytecodes, possibly inside a callback
        # that holds self._lock (discovery): closing here would wait for that lock forever. A
        # thread closes instead, then ends the spin by shutting the context down (run_node then
        # exits cleanly; raising KeyboardInterrupt would surface inside a C++ executor callback).
        threading.Thread(target=self._close_and_shut_down, name='recorder_close').start()

    def _close_and_shut_down(self):
        self.close()
        rclpy.try_shutdown(context=self.context)

    def close(self):
        if self._closed:
            return
        self._closed = True
        self._stop_intake.set()
        self._intake_thread.join(timeout=5.0)
        if self.recording is not None:
            self.stop(log=False)
        self._intake.destroy_node()

    # intake --------------------------------------------------------------------------------------
    def _drain(self, rec, limit=1000):
        """Take up to ``limit`` waiting messages per subscription into ``rec``; return count."""
        got = 0
        clock = self.get_clock()
        for sub, _, bag_topic in self.subscriptions_by_topic.values():
            for _ in range(limit):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except (InvalidHandle, RuntimeError):  # destroyed, or context shut down
                    break
                if taken is None:
                    break
                data, info = taken
                stamp = clock.now().nanoseconds if self._sim_time else info['received_timestamp']
                rec.write(bag_topic, stamp, data)
                got += 1
        return got

    def _intake_loop(self):
        while not self._stop_intake.is_set():
            with self._lock:
                rec = self.recording
                got = self._drain(rec) if rec is not None else 0
                if rec is not None:
                    rec.maybe_flush()
            if not got:
                self._stop_intake.wait(0.001)

    # graph ---------------------------------------------------------------------------------------
    def _discover(self):
        with self._lock:
            if self.recording is not None:
                self._discover_locked()

    def _discover_locked(self):
        for topic, types in self.get_topic_names_and_types():
            if not self.selector.wants(topic):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far: their publisher's QoS is not known yet
            current = self.subscriptions_by_topic.get(topic)
            qos = qos_matching_publishers(infos, self.params['queue_depth'])
            reliable = qos.reliability == ReliabilityPolicy.RELIABLE
            if current is not None:
                if current[1] and not reliable:  # a best-effort publisher joined: re-subscribe
                    self._drain(self.recording)
                    self._intake.destroy_subscription(current[0])
                else:
                    continue
            if len(types) != 1:
                self.skipped[topic] = f'several types {types}'
                continue
            self._subscribe(topic, types[0], infos, qos, reliable)

    def _subscribe(self, topic, type_name, infos, qos, reliable):
        try:
            cls = message_class(type_name)
            definition, type_hash = message_definition(type_name)
        except (LookupError, ValueError) as exc:
            if topic not in self.skipped:
                self.get_logger().warning(f'not recording {topic}: {exc}')
            self.skipped[topic] = str(exc)
            return
        bag_topic = self.recording.add_topic(topic, type_name, definition, type_hash,
                                             [qos_to_dict(i.qos_profile) for i in infos])
        # the callback is never called: the intake thread takes the messages itself
        sub = self._intake.create_subscription(cls, topic, _never_called, qos, raw=True)
        self.subscriptions_by_topic[topic] = (sub, reliable, bag_topic)
        self.skipped.pop(topic, None)

    def _status(self):
        if self.recording is None:
            return OK, 'idle', {'bags': len(self.bags)}
        rec = self.recording
        values = {'bag': rec.path, 'topics': len(rec.writer.topics),
                  'messages': rec.message_count, 'flushes': rec.flushes,
                  'write_errors': rec.write_errors, 'skipped': len(self.skipped)}
        if rec.write_errors:
            return ERROR, f'{rec.write_errors} messages could not be written', values
        if self.skipped:
            return WARN, 'not recording: ' + ', '.join(sorted(self.skipped)), values
        return OK, 'recording', values


def _never_called(_data):
    raise RuntimeError('recorder intake subscriptions are drained by the intake thread')


def main(args=None):
    run_node(RecorderNode, args)
