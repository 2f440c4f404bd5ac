"""Feed recorded IMU samples through running ``attitude_estimator`` processes (topic contract only).

Used by the node's accuracy test and by ``bench_estimation.py --node``. A :class:`Stream`
publishes ``sensor_msgs/Imu`` on ``<namespace>/imu/data_raw`` (REP-145 raw, frame ``imu_link``,
as CDR bytes; the graph's real-time QoS, or the lockstep one with ``reliable=True`` for a node
started with ``lockstep:=true``) and collects ``<namespace>/imu/data`` by stamp. :func:`play`
first waits until every subscription has matched and, with ``ready``, until the nodes spin
(their first ``/diagnostics``): a sample published before that is lost without a trace, or
overwritten in the node's 5-deep queue while it starts up. Then it publishes sample k of every
stream at ``k · period`` of wall time: never faster than the data rate, and slipping instead of
bursting when the machine is busy, while a thread takes the estimates as they come (so that a
busy publisher never drops them). With ``window`` W, sample k also waits (up to ``WINDOW_WAIT``)
until the estimate of sample k − W is back, so that no more than W samples are ever queued at
the node: a node stalled by a busy machine then delays samples instead of losing them from its
5-deep real-time queue (without it, a loaded 2-core machine lost 0.5–2.5 % of the samples, in
bursts that cost accuracy; docs/estimation.md). The estimate depends on the stamps only, so the
pacing decides nothing but whether the node keeps up. :func:`finish` re-sends each stream's
last sample until its estimate is back (a re-sent stamp is re-published from the node's cache),
so the end is a condition, not a delay.
"""

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu

from bicopter_common import cdr
from bicopter_common.qos import LOCKSTEP, RELIABLE, SENSOR, keep_last

#: our end of ``imu/data``: best effort (matches either publisher), deep enough not to drop
COLLECT_QOS = keep_last(5000)
SLIP = 0.02  # s behind schedule after which the schedule moves instead of bursting
WINDOW_WAIT = 2.0  # s to wait for an estimate before sending on (that sample was lost)


class Stream:
    """One recording's way through one node: ``stamps_ns`` (n ints), ``gyro``, ``acc`` (n, 3)."""

    def __init__(self, node, namespace, stamps_ns, gyro, acc, frame_id='imu_link',
                 reliable=False):
        self.stamps = [int(s) for s in stamps_ns]
        self.gyro = np.asarray(gyro, dtype=float).tolist()
        self.acc = np.asarray(acc, dtype=float).tolist()
        self.frame_id = frame_id
        self.out = {}  # stamp ns -> (w, x, y, z)
        self.tilt_stddev = {}  # stamp ns -> roll/pitch stddev (rad) of the covariance
        ns = namespace.rstrip('/')
        self.pub = node.create_publisher(Imu, f'{ns}/imu/data_raw',
                                         LOCKSTEP if reliable else SENSOR)
        self.sub = node.create_subscription(Imu, f'{ns}/imu/data', self._take, COLLECT_QOS,
                                            raw=True)

    def _take(self, raw):
        m = cdr.decode_imu(raw)
        x, y, z, w = m.orientation
        self.out[m.stamp_ns] = (w, x, y, z)
        self.tilt_stddev[m.stamp_ns] = m.orientation_covariance[0] ** 0.5

    def __len__(self):
        return len(self.stamps)

    def matched(self):
        return self.pub.get_subscription_count() > 0 and self.sub.get_publisher_count() > 0

    def publish(self, k):
        """Publish sample ``k``."""
        self.pub.publish(cdr.encode_imu(
            self.stamps[k], self.frame_id, cdr.IDENTITY_XYZW, cdr.ORIENTATION_NOT_PROVIDED,
            self.gyro[k], cdr.UNKNOWN_COVARIANCE, self.acc[k], cdr.UNKNOWN_COVARIANCE))

    def received(self):
        """(n,) bool: samples whose estimate came back."""
        return np.array([s in self.out for s in self.stamps], dtype=bool)

    def quaternions(self):
        """(n, 4) estimates by sample, NaN where none came back."""
        nan = (np.nan,) * 4
        return np.array([self.out.get(s, nan) for s in self.stamps], dtype=float)

    def stddevs(self):
        """(n,) roll/pitch stddev (rad) of the estimates by sample, NaN where none came back."""
        return np.array([self.tilt_stddev.get(s, np.nan) for s in self.stamps], dtype=float)


def play(probe, streams, period, speed=1.0, ready=None, window=0, match_timeout=60.0):
    """Publish all ``streams`` side by side, one sample each per ``period / speed`` s of wall time.

    ``ready()``: an extra condition to wait for before the first sample; ``window``: at most this
    many samples of a stream without their estimate back (0: no limit).
    """
    probe.wait_until(lambda: all(s.matched() for s in streams) and (ready is None or ready()),
                     match_timeout, what='the estimators to subscribe, publish and spin')
    step = period / speed
    n = max(len(s) for s in streams)
    executor = probe.executor
    stop = threading.Event()

    def take():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.005)
    taker = threading.Thread(target=take, name='node_feed-take', daemon=True)
    taker.start()
    try:
        t0 = time.monotonic()
        for k in range(n):
            target = t0 + k * step
            now = time.monotonic()
            if now - target > SLIP:
                t0 += now - target
            elif target > now:
                time.sleep(target - now)
            if window and k >= window:
                _wait_for(streams, k - window)
            for s in streams:
                if k < len(s):
                    s.publish(k)
    finally:
        stop.set()
        taker.join()


def finish(probe, streams, timeout=60.0):
    """Re-send each stream's last sample until its estimate has come back."""
    def done():
        pending = [s for s in streams if s.stamps[-1] not in s.out]
        for s in pending:
            s.publish(len(s) - 1)
        return not pending
    probe.wait_until(done, timeout, what='the last estimates')


class DiagnosticsWatch:
    """The latest ``/diagnostics`` values of each status name (``'<node>: <task>'``)."""

    def __init__(self, node):
        self.latest = {}  # name -> (level, message, {key: value})
        node.create_subscription(DiagnosticArray, '/diagnostics', self._take, RELIABLE)

    def _take(self, msg):
        for st in msg.status:
            self.latest[st.name] = (st.level, st.message, {kv.key: kv.value for kv in st.values})

    def wait(self, probe, name, predicate, timeout=30.0):
        """The first ``(level, message, values)`` of ``name`` for which ``predicate`` holds."""
        def ok():
            got = self.latest.get(name)
            return got if got is not None and predicate(*got) else None
        return probe.wait_until(ok, timeout, what=f'diagnostics of {name}')


def _wait_for(streams, j):
    """Wait until each stream's estimate of sample ``j`` is back, or ``WINDOW_WAIT`` passed."""
    deadline = time.monotonic() + WINDOW_WAIT
    for s in streams:
        if j < len(s):
            stamp = s.stamps[j]
            while stamp not in s.out and time.monotonic() < deadline:
                time.sleep(0.0002)
