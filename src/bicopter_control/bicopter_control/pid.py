"""The two PID forms of the attitude loop, ROS-free.

Sign convention shared by both forms and by ``control/<axis>``: the output is a *torque demand* in
the frame of the measurement (FLU body axes on the graph): a positive output asks for a positive
torque about that axis. Terms P, I, D are reported with the same sign and sum to the output.

* :class:`TextbookPid` is the paper's ``pid_diskrit`` with the parentheses put back, in SI inputs
  and a µs output: with e = measured − setpoint (the paper's ``eror``)
  ``u = −(Kp·e + Ki·T·Σe + Kd·(e(k) − e(k−1))/T)``. Kp is in µs/rad, Ki in µs/(rad·s), Kd in
  µs·s/rad. The minus sign turns the paper's error convention into a torque demand.
  Added what mature stacks add: integrator clamp, integration frozen while the output saturates
  (conditional integration), derivative on error, on measurement or from the gyro, a first-order
  derivative low-pass, output clamp, reset, dt from stamps, bumpless gain changes (the integral is
  stored as a term in µs, so a new Ki changes only its future growth), angle wrap for yaw.
* :class:`MultiWiiAnglePid` is MultiWii 2.4's ``PID_CONTROLLER 1`` in angle mode on the board's
  integer units (angles in 0.1°, gyro in MPU6050 driver units ≈ 4.1 per °/s, stick ±500 "µs",
  u8 gains P8/I8/D8, the same shifts and windups, docs/anchors.md). :class:`MultiWiiSI` adapts it to
  SI inputs for the node.
"""

from dataclasses import dataclass
import math

from bicopter_common.board_units import (MULTIWII_ANGLE_PER_DEG, MULTIWII_GYRO_PER_DPS, TERMS,
                                         gain_to_board)


def wrap_pi(angle):
    """Wrap an angle in radians to [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class PidResult:
    """One update's output (µs) and its terms (µs); ``error`` = measured − setpoint (rad)."""

    output: float
    p: float
    i: float
    d: float
    error: float
    saturated: bool = False


@dataclass
class TextbookGains:
    """Gains of the textbook form: kp µs/rad, ki µs/(rad·s), kd µs·s/rad; limits in µs."""

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    i_limit: float = 100.0
    out_limit: float = 500.0
    d_source: str = 'error'  # 'error' (paper), 'measurement', 'gyro'
    d_lpf_hz: float = 0.0  # 0: no derivative filter
    wrap: bool = False  # wrap the error to ±π (yaw)


class TextbookPid:
    """The paper's discrete PID (``pid_diskrit``), corrected, with anti-windup and a D filter."""

    D_SOURCES = ('error', 'measurement', 'gyro')

    def __init__(self, gains=None):
        self.gains = gains or TextbookGains()
        self.reset()

    def reset(self):
        """Forget the integral, the previous error and the derivative filter (on disarm)."""
        self.i_term = 0.0
        self._prev_error = None
        self._prev_measured = None
        self._d_filtered = None

    def set_gains(self, gains):
        """Take new gains on the next update without a jump: the stored I term is kept, clamped."""
        self.gains = gains
        lim = gains.i_limit
        self.i_term = min(max(self.i_term, -lim), lim)

    def update(self, measured, setpoint, dt, rate=None):
        """One sample. ``measured``/``setpoint`` in rad, ``dt`` in s (> 0), ``rate`` in rad/s.

        ``rate`` (the gyro) is used by ``d_source='gyro'``; it falls back to the error difference
        when absent.
        """
        g = self.gains
        error = measured - setpoint
        if g.wrap:
            error = wrap_pi(error)
        # Derivative of the error e = measured − setpoint, in rad/s.
        if g.d_source == 'gyro' and rate is not None:
            de = rate
        elif self._prev_error is None:
            de = 0.0
        elif g.d_source == 'measurement':
            dm = measured - self._prev_measured
            de = (wrap_pi(dm) if g.wrap else dm) / dt
        else:
            dd = error - self._prev_error
            de = (wrap_pi(dd) if g.wrap else dd) / dt
        if g.d_lpf_hz > 0.0:
            alpha = dt / (dt + 1.0 / (2.0 * math.pi * g.d_lpf_hz))
            self._d_filtered = de if self._d_filtered is None else (
                self._d_filtered + alpha * (de - self._d_filtered))
            de = self._d_filtered
        self._prev_error = error
        self._prev_measured = measured

        p = -g.kp * error
        d = -g.kd * de
        candidate = self.i_term - g.ki * error * dt
        candidate = min(max(candidate, -g.i_limit), g.i_limit)
        unclamped = p + candidate + d
        lim = g.out_limit
        # Conditional integration: while the output saturates, the integral may only shrink.
        if abs(unclamped) <= lim or abs(candidate) < abs(self.i_term) or (
                math.copysign(1.0, candidate - self.i_term) != math.copysign(1.0, unclamped)):
            self.i_term = candidate
        out = p + self.i_term + d
        saturated = abs(out) > lim
        out = min(max(out, -lim), lim)
        return PidResult(out, p, self.i_term, d, error, saturated)


# ----------------------------------------------------------------------------------------------
# MultiWii 2.4 angle mode, integer units


def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


def _int16(v):
    """Two's-complement wrap to int16: the firmware's int16 variables (``>>`` on negative ints is
    arithmetic, as avr-gcc does it)."""
    return ((v + 0x8000) & 0xFFFF) - 0x8000


@dataclass
class MultiWiiGains:
    """u8 gains of one axis as MultiWii stores them (its GUI shows P8/10, I8/1000, D8).

    ``level_*`` are the LEVEL (angle) gains, used by roll and pitch in angle mode; ``dyn_thr_pid``
    is MultiWii's throttle PID attenuation (0 = none, the default); ``mag_p8`` is the heading-hold
    gain (PIDMAG P8) used by yaw when heading hold is on.
    """

    p8: int = 33
    i8: int = 30
    d8: int = 23
    level_p8: int = 90
    level_i8: int = 10
    level_d8: int = 100
    dyn_thr_pid: int = 0
    mag_p8: int = 40


#: The paper's test-bed table (= MultiWii 2.4's defaults) and its flight table, per axis.
PRESETS = {
    'testbed': {
        'roll': MultiWiiGains(33, 30, 23),
        'pitch': MultiWiiGains(33, 30, 23),
        'yaw': MultiWiiGains(68, 45, 0),
    },
    'flight': {
        'roll': MultiWiiGains(13, 30, 20),
        'pitch': MultiWiiGains(13, 108, 12),
        'yaw': MultiWiiGains(1, 10, 16),
    },
}


def gui_to_u8(kp, ki, kd):
    """MultiWii GUI values (P, I, D as shown) → (P8, I8, D8); ValueError with the reason when
    the board cannot hold one (:func:`bicopter_common.board_units.gain_to_board`, the same
    conversion as the serial bridge's)."""
    out = []
    for term, value in zip(TERMS, (kp, ki, kd)):
        n, reason = gain_to_board(value, term)
        if reason:
            raise ValueError(f'{term}: {reason}')
        out.append(n)
    return tuple(out)


class MultiWiiAnglePid:
    """One axis of MultiWii 2.4 ``PID_CONTROLLER 1`` in angle mode, in the board's integer units.

    ``axis`` is 'roll', 'pitch' (angle mode: LEVEL P/I on the angle error, minus the axis P on the
    gyro, minus D on three gyro differences) or 'yaw' (rate loop; with ``heading_hold`` the
    MultiWii MAG mode turns a heading error into a rate command). Call :meth:`update` once per loop
    (2.8 ms on the board; MultiWii ignores dt).
    """

    def __init__(self, axis, gains=None, heading_hold=False):
        if axis not in ('roll', 'pitch', 'yaw'):
            raise ValueError(f'axis must be roll, pitch or yaw, not {axis!r}')
        self.axis = axis
        self.gains = gains or MultiWiiGains()
        self.heading_hold = heading_hold
        self.reset()

    def reset(self):
        """Zero the integrators and the gyro history (a fresh start)."""
        self.reset_integrators()
        self.last_gyro = 0
        self.delta1 = 0
        self.delta2 = 0

    def reset_integrators(self):
        """Zero the I terms only, as the firmware's RC block does while the throttle stick is at
        or below MINCHECK (``errorGyroI``, ``errorGyroI_YAW``, ``errorAngleI``)."""
        self.error_gyro_i = 0
        self.error_angle_i = 0
        self.error_gyro_i_yaw = 0

    def set_gains(self, gains):
        """New gains; integrators are rescaled so the I term does not jump (bumpless)."""
        old = self.gains
        if gains.level_i8 != old.level_i8 and gains.level_i8 > 0:
            self.error_angle_i = _clamp(self.error_angle_i * old.level_i8 // gains.level_i8,
                                        -10000, 10000)
        if gains.i8 != old.i8 and gains.i8 > 0 and self.axis == 'yaw':
            self.error_gyro_i_yaw = self.error_gyro_i_yaw * old.i8 // gains.i8
        self.gains = gains

    def _dyn(self, value, throttle):
        prop2 = 128
        if throttle > 1500:
            if throttle < 2000:
                prop2 -= (self.gains.dyn_thr_pid * (throttle - 1500)) >> 9
            else:
                prop2 -= self.gains.dyn_thr_pid
        return (value * prop2) >> 7

    def update(self, angle, gyro, stick=0, throttle=1000, trim=0, heading_error=0):
        """One loop; returns (output, PTerm, ITerm, −DTerm) as ints (µs).

        ``angle``: this axis's attitude in 0.1° (roll/pitch); ``gyro``: rate in driver units;
        ``stick``: rcCommand (±500; angle setpoint = 2·stick in 0.1°, or a yaw rate command);
        ``throttle``: rcData[THROTTLE] µs for the TPA; ``trim``: angle trim in 0.1°;
        ``heading_error``: heading − hold heading in degrees (yaw with heading hold).
        """
        g = self.gains
        angle, gyro, stick = int(angle), int(gyro), int(stick)
        if self.axis == 'yaw':
            if self.heading_hold:
                dif = int(heading_error)
                dif = (dif + 180) % 360 - 180
                stick -= (dif * g.mag_p8) >> 5
            rc = _int16((stick * (2 * 0 + 30)) >> 5)  # conf.yawRate = 0
            error = _int16(rc - gyro)
            self.error_gyro_i_yaw += error * g.i8
            self.error_gyro_i_yaw = _clamp(self.error_gyro_i_yaw, 2 - (1 << 28), -2 + (1 << 28))
            if abs(rc) > 50:
                self.error_gyro_i_yaw = 0
            p_term = _int16((error * g.p8) >> 6)  # COPTER_WITH_SERVO: no GYRO_P_MAX on a BI
            i_term = _clamp(_int16(self.error_gyro_i_yaw >> 13), -250, 250)
            return _int16(p_term + i_term), p_term, i_term, 0

        rc = _int16(stick << 1)
        error = _int16(rc - gyro)
        self.error_gyro_i = _clamp(self.error_gyro_i + error, -16000, 16000)
        if abs(gyro) > 640:
            self.error_gyro_i = 0
        error_angle = _int16(_clamp(rc, -500, 500) - angle + trim)
        self.error_angle_i = _clamp(self.error_angle_i + error_angle, -10000, 10000)
        p_term = _int16((error_angle * g.level_p8) >> 7)
        limit = g.level_d8 * 5
        p_term = _clamp(p_term, -limit, limit)
        i_term = _int16((self.error_angle_i * g.level_i8) >> 12)
        p_term = _int16(p_term - ((gyro * self._dyn(g.p8, throttle)) >> 6))
        delta = _int16(gyro - self.last_gyro)
        self.last_gyro = gyro
        d_sum = _int16(self.delta1 + self.delta2 + delta)  # int16: wraps on three big steps
        self.delta2 = self.delta1
        self.delta1 = delta
        d_term = _int16((d_sum * self._dyn(g.d8, throttle)) >> 5)
        return _int16(p_term + i_term - d_term), p_term, i_term, -d_term


class MultiWiiSI:
    """:class:`MultiWiiAnglePid` fed with SI values the way the board would see them.

    Angles (rad) become 0.1° and rates (rad/s) driver units, both rounded to integers as the
    board's sensor path does; the roll/pitch setpoint (rad) becomes the stick (2·stick = setpoint
    in 0.1°); yaw holds zero rate, or with ``heading_hold`` the yaw setpoint heading.
    ``out_limit`` clamps the output (µs) like the textbook form; MultiWii itself leaves the clamp
    to the mixer.
    """

    def __init__(self, axis, gains=None, heading_hold=False, out_limit=500.0):
        self.core = MultiWiiAnglePid(axis, gains, heading_hold)
        self.out_limit = out_limit

    @property
    def gains(self):
        return self.core.gains

    def set_gains(self, gains):
        self.core.set_gains(gains)

    def reset(self):
        self.core.reset()

    def update(self, measured, setpoint, rate, throttle=1000.0):
        """``measured``/``setpoint`` rad, ``rate`` rad/s, ``throttle`` µs → :class:`PidResult`."""
        deg = 180.0 / math.pi
        gyro = int(round(rate * deg * MULTIWII_GYRO_PER_DPS))
        if self.core.axis == 'yaw':
            error = wrap_pi(measured - setpoint)
            out, p, i, d = self.core.update(0, gyro, 0, int(throttle),
                                            heading_error=int(round(error * deg)))
        else:
            error = measured - setpoint
            angle = int(round(measured * deg * MULTIWII_ANGLE_PER_DEG))
            stick = int(round(setpoint * deg * MULTIWII_ANGLE_PER_DEG / 2.0))
            out, p, i, d = self.core.update(angle, gyro, stick, int(throttle))
        lim = self.out_limit
        saturated = abs(out) > lim
        out = min(max(float(out), -lim), lim)
        return PidResult(out, float(p), float(i), float(d), error, saturated)
