"""A small ``diagnostic_updater``: named status tasks published on ``/diagnostics``.

``diagnostic_updater`` is not among the PyPI wheels, so this publishes the same
``diagnostic_msgs/DiagnosticArray`` that ``rqt_robot_monitor``, the aggregator and Foxglove read:
one ``DiagnosticStatus`` per task, named ``<node>: <task>``, at a fixed period.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .qos import RELIABLE

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


class Diagnostics:
    """Publishes the node's health once per ``period`` seconds.

    ``add(task, fn)`` registers ``fn() -> (level, message, {key: value})``; values are shown with
    ``str``. ``hardware_id`` names the device the node speaks for (a serial port, ``sim``).
    ``clock``: the clock the period runs on (default the node's: sim time with ``use_sim_time``,
    which stands still when the simulation does).
    """

    def __init__(self, node, hardware_id='', period=1.0, clock=None):
        self._node = node
        self._hardware_id = hardware_id
        self._tasks = []
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self._timer = node.create_timer(period, self.publish, clock=clock)

    def add(self, task, fn):
        """Register a status task."""
        self._tasks.append((task, fn))

    def statuses(self):
        """The current ``DiagnosticStatus`` of every task."""
        out = []
        for task, fn in self._tasks:
            level, message, values = fn()
            out.append(DiagnosticStatus(
                level=level, name=f'{self._node.get_name()}: {task}', message=message,
                hardware_id=self._hardware_id,
                values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()]))
        return out

    def publish(self):
        """Publish every task's status now."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = self.statuses()
        self._pub.publish(msg)
