"""Setpoint sources, ROS-free: constant, steps, sine sweep, the identification's multisine
excitation, and a gamepad (``sensor_msgs/Joy``).

Every source maps time ``t`` (s since start) to ``(roll, pitch, yaw)`` in rad (FLU) and a throttle
in µs, or, for :class:`JoyMapping`, axes values to the same.
"""

import bisect
from collections import deque
from dataclasses import dataclass
import math

from bicopter_common.board_units import MAXTHROTTLE, MINCOMMAND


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


EXCITE_CHANNELS = ('roll', 'pitch', 'yaw', 'throttle')


@dataclass(frozen=True)
class Excitation:
    """A multisine excitation for system identification (``bicopter identify``), bounded.

    Each channel of :data:`EXCITE_CHANNELS` gets its own share of the harmonics k/``period`` Hz
    that lie in [``f0``, ``f1``] (every fourth one, interleaved, so the channels are uncorrelated
    over a period) with equal amplitudes and Schroeder phases (a flat spectrum at a low crest
    factor). Each channel is scaled so that over a period its peak is at most its bound —
    ``angle`` (rad) for roll and pitch, ``yaw_angle`` (rad) for yaw, ``throttle`` (µs) — and its
    rate of change at most ``max_rate`` (rad/s; for the throttle ``max_rate``·``throttle``/
    ``angle`` µs/s), both found on a fine grid with a 1 % margin; the value is also clamped to
    its bound, so no rounding can exceed it. A zero bound leaves the channel at its base. It starts
    at ``start`` s, faded in over ``fade`` s (a cosine ramp, so neither angle nor rate jumps),
    and repeats with ``period``.
    """

    angle: float = math.radians(5.0)
    yaw_angle: float = math.radians(10.0)
    throttle: float = 0.0
    max_rate: float = math.radians(120.0)
    f0: float = 0.2
    f1: float = 5.0
    period: float = 20.0
    start: float = 0.0
    fade: float = 1.0

    def harmonics(self):
        """``{channel: (frequencies Hz, amplitudes, phases rad)}`` of the multisine."""
        k0 = max(1, math.ceil(self.f0 * self.period - 1e-9))
        k1 = math.floor(self.f1 * self.period + 1e-9)
        ks = list(range(k0, k1 + 1))
        bounds = {'roll': self.angle, 'pitch': self.angle, 'yaw': self.yaw_angle,
                  'throttle': self.throttle}
        out = {}
        for j, channel in enumerate(EXCITE_CHANNELS):
            mine = ks[j::len(EXCITE_CHANNELS)]
            bound = bounds[channel]
            if not mine or bound <= 0:
                out[channel] = ((), (), ())
                continue
            n = len(mine)
            freqs = tuple(k / self.period for k in mine)
            phases = tuple(-math.pi * i * (i + 1) / n for i in range(n))  # Schroeder
            peak, rate = _peak_and_rate(freqs, phases, self.period)
            # throttle: its rate bound is max_rate in the same proportion to its peak bound
            rate_bound = self.max_rate * (bound / self.angle if channel == 'throttle'
                                          and self.angle > 0 else 1.0)
            scale = bound / peak
            if channel != 'throttle' or self.angle > 0:
                scale = min(scale, rate_bound / rate)
            out[channel] = (freqs, (scale,) * n, phases)
        return out

    def source(self, base):
        """``t`` (s) → :class:`Setpoint`: ``base`` plus the excitation."""
        parts = self.harmonics()
        bounds = {'roll': self.angle, 'pitch': self.angle, 'yaw': self.yaw_angle,
                  'throttle': self.throttle}

        def f(t):
            if t < self.start:
                return base
            tt = t - self.start
            ramp = 1.0 if tt >= self.fade else 0.5 - 0.5 * math.cos(math.pi * tt / self.fade)
            values = {}
            for channel, (freqs, amps, phases) in parts.items():
                x = ramp * sum(a * math.sin(2.0 * math.pi * fk * tt + ph)
                               for fk, a, ph in zip(freqs, amps, phases))
                bound = bounds[channel]
                values[channel] = getattr(base, channel) + min(max(x, -bound), bound)
            return Setpoint(values['roll'], values['pitch'], values['yaw'], values['throttle'])
        return f


def _peak_and_rate(freqs, phases, period):
    """Largest |Σ sin(2π f t + φ)| and |d/dt| of it over one period for unit amplitudes, found
    on a grid of 50 points per period of the highest frequency and raised by 1 % for what falls
    between the grid points."""
    import numpy as np
    n = max(2000, int(50 * max(freqs) * period))
    t = np.linspace(0.0, period, n, endpoint=False)
    f = np.asarray(freqs)[:, None]
    arg = 2.0 * np.pi * f * t + np.asarray(phases)[:, None]
    peak = float(np.max(np.abs(np.sin(arg).sum(axis=0))))
    rate = float(np.max(np.abs((2.0 * np.pi * f * np.cos(arg)).sum(axis=0))))
    return peak * 1.01, rate * 1.01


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
    throttle_min: float = float(MINCOMMAND)
    throttle_max: float = float(MAXTHROTTLE)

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
