"""A small ``diagnostic_updater``: named status tasks published on ``/diagnostics``.

``diagnostic_updater`` is not among the PyPI wheels, so this publishes the same
``diagnostic_msgs/DiagnosticArray`` that ``rqt_robot_monitor``, the aggregator and Foxglove read:
one ``DiagnosticStatus`` per task, named ``<node>: <task>``, at a fixed period.

Every node also reports, as the task ``publishers``, how many subscriptions each of its
publishers has matched: the writer's own count (``Publisher.get_subscription_count()``), which is
what decides whether a message reaches a reader. A subscription seen in another process's graph
may not be matched by the writer yet; a lockstep launcher holds the plant until it is.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from .qos import RELIABLE

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

PUBLISHERS_TASK = 'publishers'
MATCH_CHECK = 0.2  # s of wall time between looks at the matched counts


class Diagnostics:
    """Publishes the node's health once per ``period`` seconds.

    ``add(task, fn)`` registers ``fn() -> (level, message, {key: value})``; values are shown with
    ``str``. ``hardware_id`` names the device the node speaks for (a serial port, ``sim``).
    ``clock``: the clock the period runs on (default the node's: sim time with ``use_sim_time``,
    which stands still when the simulation does). A change in the matched counts is published
    at once (looked at every ``MATCH_CHECK`` s of wall time), also while that clock stands still.
    """

    def __init__(self, node, hardware_id='', period=1.0, clock=None):
        self._node = node
        self._hardware_id = hardware_id
        self._tasks = []
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self._timer = node.create_timer(period, self.publish, clock=clock)
        self._matched = {}
        self._match_timer = node.create_timer(MATCH_CHECK, self._on_match_check,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, task, fn):
        """Register a status task."""
        self._tasks.append((task, fn))

    def statuses(self):
        """The current ``DiagnosticStatus`` of every task, ``publishers`` last."""
        out = []
        for task, fn in self._tasks + [(PUBLISHERS_TASK, self._publishers)]:
            level, message, values = fn()
            out.append(DiagnosticStatus(
                level=level, name=f'{self._node.get_name()}: {task}', message=message,
                hardware_id=self._hardware_id,
                values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()]))
        return out

    def matched(self):
        """{topic: subscriptions matched by the node's publishers of it} (a sum over them)."""
        counts = {}
        for pub in self._node.publishers:
            counts[pub.topic_name] = counts.get(pub.topic_name, 0) + pub.get_subscription_count()
        return counts

    def _publishers(self):
        self._matched = self.matched()
        return OK, f'{len(self._matched)} topics', self._matched

    def _on_match_check(self):
        if self.matched() != self._matched:
            self.publish()

    def publish(self):
        """Publish every task's status now."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = self.statuses()
        self._pub.publish(msg)
