"""Setpoint sources, ROS-free: constant, steps, sine sweep, and a gamepad (``sensor_msgs/Joy``).

Every source maps time ``t`` (s since start) to ``(roll, pitch, yaw)`` in rad (FLU) and a throttle
in µs, or, for :class:`JoyMapping`, axes values to the same.
"""

import bisect
from collections import deque
from dataclasses import dataclass
import math


@dataclass
class Setpoint:
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    throttle: float = 1000.0


def constant(base):
    """Always ``base``."""
    return lambda t: base


def steps(base, axis, amplitude, period):
    """Square wave on ``axis`` ('roll', 'pitch', 'yaw'): +amplitude for the first half of each
    ``period`` (s), −amplitude for the second, around ``base``."""
    def f(t):
        sign = 1.0 if (t % period) < period / 2.0 else -1.0
        return _with(base, axis, getattr(base, axis) + sign * amplitude)
    return f


def sine_sweep(base, axis, amplitude, f0, f1, duration):
    """Linear chirp on ``axis`` from ``f0`` to ``f1`` Hz over ``duration`` s, then repeats."""
    def f(t):
        tt = t % duration
        phase = 2.0 * math.pi * (f0 * tt + 0.5 * (f1 - f0) / duration * tt * tt)
        return _with(base, axis, getattr(base, axis) + amplitude * math.sin(phase))
    return f


def _with(base, axis, value):
    sp = Setpoint(base.roll, base.pitch, base.yaw, base.throttle)
    setattr(sp, axis, value)
    return sp


@dataclass
class JoyMapping:
    """Gamepad axes → setpoint. Axis indices (−1 = unused), full-stick angle (rad) and yaw rate
    (rad/s), throttle range (µs). Joy axes are in [−1, 1]; yaw integrates the stick."""

    roll_axis: int = 3
    pitch_axis: int = 4
    yaw_axis: int = 0
    throttle_axis: int = 1
    max_angle: float = math.radians(25.0)
    max_yaw_rate: float = math.radians(90.0)
    throttle_min: float = 1000.0
    throttle_max: float = 1850.0

    def apply(self, axes, yaw, dt):
        """``axes`` (sequence of floats), previous yaw setpoint, dt s → :class:`Setpoint`.

        Stick right → roll right (positive FLU roll lowers the right side); stick forward
        (Joy +1 up) → nose down (positive FLU pitch); stick left (+1) → yaw left (positive).
        """
        def ax(i):
            if i < 0 or i >= len(axes):
                return 0.0
            v = float(axes[i])
            return max(-1.0, min(1.0, v)) if math.isfinite(v) else 0.0
        roll = -ax(self.roll_axis) * self.max_angle  # Joy: stick left = +1
        pitch = ax(self.pitch_axis) * self.max_angle
        yaw = math.remainder(yaw + ax(self.yaw_axis) * self.max_yaw_rate * dt, 2 * math.pi)
        thr = self.throttle_min + (ax(self.throttle_axis) + 1.0) / 2.0 * (
            self.throttle_max - self.throttle_min)
        return Setpoint(roll, pitch, yaw, thr)


class Schedule:
    """Stamped setpoints applied by stamp, for lockstep: the value for a sample stamped ``t``
    is the latest one stamped ≤ ``t``, whenever each arrived, so a run does not depend on when
    the setpoint stream happens to be delivered (docs/lockstep.md).

    Stamps in ns of sim time. ``add`` returns whether the setpoint came late: stamped at or
    before a sample that already had a value (it then applies from the next sample: a delivery
    that did change the result, counted by the caller). A re-sent setpoint (same stamp and value
    as one pending or recently applied) is not late and changes nothing. :meth:`covers` says
    whether the value for a stamp is final: one publisher delivers in stamp order, so once a
    setpoint stamped at or after ``t`` has come, no later delivery changes the value at ``t``
    (a sample that waits for that is never late).
    """

    RECENT = 32  # applied setpoints remembered to recognise re-sends

    def __init__(self):
        self._pending = []  # (stamp ns, value), sorted by stamp
        self._applied = deque(maxlen=self.RECENT)
        self.value = None   # the value in force at the last sample
        self._taken_ns = None
        self.horizon_ns = None  # the latest stamp added

    def add(self, stamp_ns, value):
        entry = (stamp_ns, value)
        if self.horizon_ns is None or stamp_ns > self.horizon_ns:
            self.horizon_ns = stamp_ns
        if entry in self._applied or entry in self._pending:
            return False
        bisect.insort(self._pending, entry, key=lambda p: p[0])
        return self._taken_ns is not None and stamp_ns <= self._taken_ns

    def covers(self, stamp_ns):
        """Whether a setpoint stamped at or after ``stamp_ns`` has come (the value is final)."""
        return self.horizon_ns is not None and self.horizon_ns >= stamp_ns

    def at(self, stamp_ns):
        """The value for a sample stamped ``stamp_ns`` (None before any applies)."""
        keep = 0
        for entry in self._pending:
            if entry[0] > stamp_ns:
                break
            self.value = entry[1]
            self._applied.append(entry)
            keep += 1
        del self._pending[:keep]
        if self.value is not None:
            self._taken_ns = stamp_ns
        return self.value
