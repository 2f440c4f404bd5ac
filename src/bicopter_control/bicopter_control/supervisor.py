"""Arming, failsafe and the per-sample combination of the three PID outputs, ROS-free.

Times are seconds on whatever clock the caller uses (wall clock in real time, sim time in
lockstep); they are passed in, never read here.
"""

from dataclasses import dataclass
import math

from bicopter_common.board_units import MINCHECK

AXES = ('roll', 'pitch', 'yaw')
GAP_MARKS = (0.1, 0.25, 0.5, 1.0)  # s: gaps between PID sets are counted above each


class StampCombiner:
    """Collects the roll, pitch and yaw outputs that belong to one IMU sample (one stamp).

    :meth:`add` returns ``{axis: output}`` once all three outputs of a stamp are in, the newest
    complete stamp wins, and older incomplete ones are dropped and counted in ``dropped``.
    ``stale`` counts outputs whose stamp is older than the last combined one. With
    ``monotonic=False`` (lockstep) an older stamp is a new sample (counted in ``rewound``): there
    the plant is the only clock and each publisher delivers in order, so a stamp older than the
    last one means that the last one came from elsewhere (a second publisher, a restarted plant),
    and waiting for stamps to pass it would stop the loop for good (docs/lockstep.md).
    """

    def __init__(self, max_pending=32, monotonic=True):
        self.max_pending = max_pending
        self.monotonic = monotonic
        self.pending = {}
        self.last_stamp = -1
        self.dropped = 0
        self.stale = 0
        self.rewound = 0

    def add(self, stamp_ns, axis, value):
        """Add one axis output; returns the complete set for ``stamp_ns`` or None."""
        if stamp_ns == self.last_stamp or (self.monotonic and stamp_ns < self.last_stamp):
            self.stale += 1
            return None
        entry = self.pending.setdefault(stamp_ns, {})
        entry[axis] = value
        if len(entry) < len(AXES):
            if len(self.pending) > self.max_pending:
                del self.pending[next(iter(self.pending))]  # the earliest to arrive
                self.dropped += 1
            return None
        for s in [s for s in self.pending if s < stamp_ns]:
            del self.pending[s]
            self.dropped += 1
        del self.pending[stamp_ns]
        self.rewound += stamp_ns < self.last_stamp
        self.last_stamp = stamp_ns
        return entry


@dataclass
class ArmingConfig:
    """``max_tilt`` rad for the level check; ``input_timeout`` s for fresh inputs;
    ``failsafe_timeout`` s without a complete PID set while armed trips the failsafe;
    ``max_arm_throttle`` µs: the throttle must be at or below it to arm (default MINCHECK, as
    MultiWii's stick arming and the serial bridge); ``max_attitude_stddev`` rad: the estimate's
    roll/pitch standard deviation must be below it (an estimator still calibrating reports a
    large one); ``late_check`` s: a failsafe check that comes this long after the previous one
    finds that the caller itself was not running (descheduled), so the inputs may be waiting in
    its queue: it defers the verdict to the next check, once."""

    max_tilt: float = math.radians(25.0)
    input_timeout: float = 0.25
    failsafe_timeout: float = 0.75
    max_arm_throttle: float = float(MINCHECK)
    max_attitude_stddev: float = math.radians(5.0)
    late_check: float = 0.1


class Supervisor:
    """Disarmed at start; arms on request if level, inputs fresh and throttle low; failsafe.

    The failsafe trips while armed when no complete PID set arrived for ``failsafe_timeout``, or
    at once when a loop topic has a second publisher (:meth:`note_crowded`: another vehicle or a
    stray node mixes its messages into the loop); arming is refused while it has. A tripped
    failsafe disarms (motors to the failsafe value, servos to centre) and stays
    latched until a new, successful arm request. Its reason names the cause: which input
    stopped (from :meth:`note_input`, e.g. ``imu/data`` = the estimator, ``control/roll`` =
    that PID) and how long ago each arrived.

    It also measures what it judges, while armed: ``worst_gap`` (s) is the longest time between
    two complete PID sets, ``gaps_over`` counts the gaps longer than each of :data:`GAP_MARKS`,
    ``deferred`` the checks that found the caller itself late.
    """

    def __init__(self, config=None):
        self.config = config or ArmingConfig()
        self.armed = False
        self.failsafe = False
        self.failsafe_count = 0
        self.last_pid_time = None
        self.last_imu_time = None
        self.last_tilt = None
        self.last_stddev = None
        self.throttle = None
        self.reason = 'disarmed at start'
        self.last_trip = ''
        self.inputs = {}  # input name → time its last message arrived
        self.worst_gap = 0.0
        self.gaps_over = dict.fromkeys(GAP_MARKS, 0)
        self.deferred = 0
        self.crowded = ''  # why a loop topic has more than one publisher, '' while none has
        self._last_check = None
        self._deferring = False

    def note_input(self, name, now):
        """A message of input ``name`` (a topic) arrived at ``now``: for the failsafe's cause."""
        self.inputs[name] = now

    def note_pid(self, now):
        """A complete PID set (roll, pitch and yaw of one sample) arrived at ``now``."""
        if self.armed and self.last_pid_time is not None:
            gap = now - self.last_pid_time
            self.worst_gap = max(self.worst_gap, gap)
            for mark in GAP_MARKS:
                self.gaps_over[mark] += gap > mark
        self.last_pid_time = now

    def note_imu(self, now, tilt, stddev=None):
        """An attitude sample: ``tilt`` = angle between body z and world z (rad); ``stddev`` =
        the estimate's roll/pitch standard deviation (rad) if known."""
        self.last_imu_time = now
        self.last_tilt = tilt
        self.last_stddev = stddev

    def note_throttle(self, throttle):
        self.throttle = throttle

    def note_crowded(self, reason):
        """``reason``: one line naming the loop topics with more than one publisher and who
        publishes them ('' once each has one again). Returns True if the failsafe tripped just
        now (armed and a topic crowded): latched like any trip, until a new successful arm."""
        self.crowded = reason
        if not (reason and self.armed):
            return False
        self._trip(f'failsafe: {reason}')
        return True

    def _fresh(self, t, now):
        return t is not None and now - t <= self.config.input_timeout

    def request_arm(self, arm, now):
        """Arm (True) or disarm (False); returns (success, message)."""
        if not arm:
            self.armed = False
            self.reason = 'disarmed on request'
            return True, 'disarmed'
        c = self.config
        if self.crowded:
            return False, f'refused: {self.crowded}'
        if not self._fresh(self.last_imu_time, now):
            return False, 'refused: no fresh attitude (imu/data) within ' \
                          f'{c.input_timeout:.2f} s'
        if not self._fresh(self.last_pid_time, now):
            return False, 'refused: no fresh PID outputs (control/roll, pitch, yaw) within ' \
                          f'{c.input_timeout:.2f} s'
        if self.last_stddev is not None and self.last_stddev > c.max_attitude_stddev:
            return False, (f'refused: attitude estimate not ready (stddev '
                           f'{math.degrees(self.last_stddev):.1f}° > '
                           f'{math.degrees(c.max_attitude_stddev):.1f}°, still calibrating?)')
        if self.last_tilt > c.max_tilt:
            return False, (f'refused: not level, tilt {math.degrees(self.last_tilt):.1f}° > '
                           f'{math.degrees(c.max_tilt):.1f}°')
        if self.throttle is not None and self.throttle > c.max_arm_throttle:
            return False, (f'refused: throttle {self.throttle:.0f} µs above '
                           f'{c.max_arm_throttle:.0f} µs')
        self.armed = True
        self.failsafe = False
        self.reason = 'armed'
        return True, 'armed'

    def check(self, now):
        """Run the failsafe check; returns True if it tripped just now."""
        late = self._last_check is not None and now - self._last_check > self.config.late_check
        self._last_check = now
        if not self.armed:
            return False
        t = self.last_pid_time
        if t is not None and now - t <= self.config.failsafe_timeout:
            self._deferring = False
            return False
        if late and not self._deferring:
            self._deferring = True
            self.deferred += 1
            return False
        self._deferring = False
        age = 'none since start' if t is None else f'none for {now - t:.3f} s'
        self._trip(f'failsafe: complete PID set {age} (timeout '
                   f'{self.config.failsafe_timeout:.2f} s); {self.cause(now)}')
        return True

    def _trip(self, reason):
        self.armed = False
        self.failsafe = True
        self.failsafe_count += 1
        self.reason = self.last_trip = reason

    def cause(self, now):
        """Which input stopped, judged by the failsafe timeout, and when each last arrived."""
        timeout = self.config.failsafe_timeout
        ages = ', '.join(f'{name} {now - t:.3f} s ago' for name, t in sorted(self.inputs.items()))
        stale = sorted(name for name, t in self.inputs.items() if now - t > timeout)
        if not self.inputs:
            what = 'no input has arrived'
        elif 'imu/data' in stale:
            what = 'imu/data stopped (the estimator, or the IMU or plant before it)'
        elif stale:
            what = ' and '.join(stale) + ' stopped (' + ', '.join(
                'pid_' + name.split('/')[-1] for name in stale) + ')'
        else:
            what = 'every input arrives, but no three PID outputs share a stamp'
        return f'{what}; last: {ages}' if ages else what
