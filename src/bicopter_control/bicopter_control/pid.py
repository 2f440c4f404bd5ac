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
* :class:`MultiWiiAnglePid` is MultiWii 2.4's ``PID_CONTROLLER 1`` (angle, horizon and acro
  mode, ``rollPitchRate``, ``yawRate``, TPA) on the board's integer units (angles in 0.1°, gyro in
  MPU6050 driver units ≈ 4.1 per °/s, stick ±500 "µs", u8 gains P8/I8/D8, the same shifts,
  windups and integer types, docs/anchors.md, docs/control.md "Integer edges").
  :class:`MultiWiiSI` adapts it (angle mode) to SI inputs for the node.

The arithmetic of one update is a kernel (:mod:`bicopter_common.jit`) on explicit arrays —
:func:`textbook_update`, :func:`multiwii_update`, :func:`multiwii_si_update` — and the classes are
their Python faces (state and gains packed in small arrays), so the nodes, the virtual board and
the whole-loop kernel run the same code.
"""

from dataclasses import dataclass
import math

import numpy as np

from bicopter_common.board_units import (MULTIWII_ANGLE_PER_DEG, MULTIWII_DEFAULT_PID,
                                         MULTIWII_GYRO_PER_DPS, PID_LEVEL, PID_MAG, PID_PITCH,
                                         PID_ROLL, PID_YAW, TERMS, gain_to_board)
from bicopter_common.jit import kernel, state_field


@kernel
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


D_SOURCES = ('error', 'measurement', 'gyro')
# textbook state: the I term (µs), previous error and measurement, filtered derivative, flags
T_I, T_PREV_ERROR, T_PREV_MEASURED, T_D_FILTERED, T_HAS_PREV, T_HAS_FILTERED = range(6)
NT = 6
# textbook gains array
(TG_KP, TG_KI, TG_KD, TG_I_LIMIT, TG_OUT_LIMIT, TG_D_SOURCE, TG_D_LPF_HZ, TG_WRAP) = range(8)
NTG = 8


def textbook_params(gains):
    """The gains array (NTG,) of :class:`TextbookGains`."""
    g = gains
    return np.array([g.kp, g.ki, g.kd, g.i_limit, g.out_limit, D_SOURCES.index(g.d_source),
                     g.d_lpf_hz, 1.0 if g.wrap else 0.0], dtype=float)


@kernel
def textbook_update(st, g, measured, setpoint, dt, has_rate, rate):
    """One sample of :class:`TextbookPid` on its state ``st`` (NT,) with gains ``g`` (NTG,):
    (output, P, I, D, error, saturated); µs and rad."""
    error = measured - setpoint
    wrap = g[TG_WRAP] != 0.0
    if wrap:
        error = wrap_pi(error)
    source = g[TG_D_SOURCE]
    # Derivative of the error e = measured − setpoint, in rad/s.
    if source == 2 and has_rate:
        de = rate
    elif st[T_HAS_PREV] == 0.0:
        de = 0.0
    elif source == 1:
        dm = measured - st[T_PREV_MEASURED]
        de = (wrap_pi(dm) if wrap else dm) / dt
    else:
        dd = error - st[T_PREV_ERROR]
        de = (wrap_pi(dd) if wrap else dd) / dt
    hz = g[TG_D_LPF_HZ]
    if hz > 0.0:
        alpha = dt / (dt + 1.0 / (2.0 * math.pi * hz))
        if st[T_HAS_FILTERED] == 0.0:
            st[T_D_FILTERED] = de
            st[T_HAS_FILTERED] = 1.0
        else:
            st[T_D_FILTERED] = st[T_D_FILTERED] + alpha * (de - st[T_D_FILTERED])
        de = st[T_D_FILTERED]
    st[T_PREV_ERROR] = error
    st[T_PREV_MEASURED] = measured
    st[T_HAS_PREV] = 1.0

    p = -g[TG_KP] * error
    d = -g[TG_KD] * de
    i_lim = g[TG_I_LIMIT]
    candidate = st[T_I] - g[TG_KI] * error * dt
    candidate = min(max(candidate, -i_lim), i_lim)
    unclamped = p + candidate + d
    lim = g[TG_OUT_LIMIT]
    # Conditional integration: while the output saturates, the integral may only shrink.
    if abs(unclamped) <= lim or abs(candidate) < abs(st[T_I]) or (
            math.copysign(1.0, candidate - st[T_I]) != math.copysign(1.0, unclamped)):
        st[T_I] = candidate
    out = p + st[T_I] + d
    saturated = abs(out) > lim
    out = min(max(out, -lim), lim)
    return out, p, st[T_I], d, error, saturated


class TextbookPid:
    """The paper's discrete PID (``pid_diskrit``), corrected, with anti-windup and a D filter:
    the Python face of :func:`textbook_update` (``state`` (NT,), ``params`` the gains array)."""

    D_SOURCES = D_SOURCES

    def __init__(self, gains=None):
        self.state = np.zeros(NT)
        self.gains = gains or TextbookGains()

    i_term = state_field(T_I)

    @property
    def gains(self):
        return self._gains

    @gains.setter
    def gains(self, gains):
        self._gains = gains
        self.params = textbook_params(gains)

    def reset(self):
        """Forget the integral, the previous error and the derivative filter (on disarm)."""
        self.state[:] = 0.0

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
        out, p, i, d, error, saturated = textbook_update(
            self.state, self.params, float(measured), float(setpoint), float(dt),
            rate is not None, 0.0 if rate is None else float(rate))
        return PidResult(out, p, i, d, error, saturated)


# ----------------------------------------------------------------------------------------------
# MultiWii 2.4 PID_CONTROLLER 1 (angle, horizon and acro), integer units


@kernel
def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


@kernel
def _int16(v):
    """Two's-complement wrap to int16: the firmware's int16 variables and AVR's 16-bit ``int``
    arithmetic (``>>`` on negative ints is arithmetic, as avr-gcc does it)."""
    return ((v + 0x8000) & 0xFFFF) - 0x8000


@kernel
def _u8(v):
    """Wrap to uint8 (the firmware's ``uint8_t``)."""
    return v & 0xFF


@kernel
def _u16(v):
    """Wrap to uint16 (AVR's 16-bit ``unsigned int`` arithmetic)."""
    return v & 0xFFFF


@dataclass
class MultiWiiGains:
    """u8 settings of one axis as MultiWii stores them (its GUI shows P8/10, I8/1000, D8).

    ``level_*`` are the LEVEL (angle) gains, used by roll and pitch in angle and horizon mode;
    ``dyn_thr_pid`` is MultiWii's throttle PID attenuation (TPA, 0 = none, the default);
    ``mag_p8`` is the heading-hold gain (PIDMAG P8) used by yaw when heading hold is on;
    ``roll_pitch_rate`` (``conf.rollPitchRate``) scales roll and pitch's gyro P and D down with
    the stick's deflection; ``yaw_rate`` (``conf.yawRate``) is yaw's stick rate. The defaults
    are MultiWii's roll row (:data:`~bicopter_common.board_units.MULTIWII_DEFAULT_PID`).
    """

    p8: int = MULTIWII_DEFAULT_PID[PID_ROLL][0]
    i8: int = MULTIWII_DEFAULT_PID[PID_ROLL][1]
    d8: int = MULTIWII_DEFAULT_PID[PID_ROLL][2]
    level_p8: int = MULTIWII_DEFAULT_PID[PID_LEVEL][0]
    level_i8: int = MULTIWII_DEFAULT_PID[PID_LEVEL][1]
    level_d8: int = MULTIWII_DEFAULT_PID[PID_LEVEL][2]
    dyn_thr_pid: int = 0
    mag_p8: int = MULTIWII_DEFAULT_PID[PID_MAG][0]
    roll_pitch_rate: int = 0
    yaw_rate: int = 0


#: The paper's test-bed table (= MultiWii 2.4's defaults) and its flight table, per axis.
PRESETS = {
    'testbed': {
        'roll': MultiWiiGains(*MULTIWII_DEFAULT_PID[PID_ROLL]),
        'pitch': MultiWiiGains(*MULTIWII_DEFAULT_PID[PID_PITCH]),
        'yaw': MultiWiiGains(*MULTIWII_DEFAULT_PID[PID_YAW]),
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


AXES = ('roll', 'pitch', 'yaw')
#: Flight modes of roll and pitch: the firmware's ``f.ANGLE_MODE`` (angle), ``f.HORIZON_MODE``
#: (horizon, which the firmware lets win over angle) and neither (acro).
MODES = ('angle', 'horizon', 'acro')
MODE_ANGLE, MODE_HORIZON, MODE_ACRO = range(3)
# MultiWii state (int64): errorGyroI, errorAngleI, errorGyroI_YAW, lastGyro, delta1, delta2,
# and this axis's dynP8, dynD8 as annexCode last set them
(W_GYRO_I, W_ANGLE_I, W_GYRO_I_YAW, W_LAST_GYRO, W_DELTA1, W_DELTA2, W_DYN_P8,
 W_DYN_D8) = range(8)
NW = 8
# MultiWii gains array (int64): the u8 settings, then the axis (0 roll, 1 pitch, 2 yaw), heading
# hold and the flight mode (MODES)
(WG_P8, WG_I8, WG_D8, WG_LEVEL_P8, WG_LEVEL_I8, WG_LEVEL_D8, WG_DYN_THR_PID, WG_MAG_P8,
 WG_ROLL_PITCH_RATE, WG_YAW_RATE, WG_AXIS, WG_HEADING_HOLD, WG_MODE) = range(13)
NWG = 13


def multiwii_params(axis, gains, heading_hold, mode='angle'):
    """The gains array (NWG,) of one axis."""
    g = gains
    return np.array([g.p8, g.i8, g.d8, g.level_p8, g.level_i8, g.level_d8, g.dyn_thr_pid,
                     g.mag_p8, g.roll_pitch_rate, g.yaw_rate, AXES.index(axis),
                     int(bool(heading_hold)), MODES.index(mode)], dtype=np.int64)


@kernel
def dyn_pd(g, deflection, throttle):
    """``annexCode``'s ``dynP8``, ``dynD8`` of a roll or pitch axis (uint8 each).

    ``deflection``: ``min(|rcData[axis] − 1500|, 500)``; ``throttle``: ``rcData[THROTTLE]``
    (µs). TPA: ``prop2 = 128 − dynThrPID·(throttle − 1500) >> 9`` above 1500 µs, ``128 −
    dynThrPID`` from 2000 µs; ``prop1 = (128 − rollPitchRate·deflection >> 9)·prop2 >> 7``;
    ``dynP8 = P8·prop1 >> 7``. In the firmware's types: ``prop1``, ``prop2``, ``dynP8`` and
    ``dynD8`` are ``uint8_t`` (so ``dynThrPID`` or ``rollPitchRate`` above 128 wrap them), and
    the ``(uint16_t)`` products are AVR's 16-bit ``unsigned int`` (they wrap above 65535, e.g.
    ``dynThrPID`` 132 at 1999 µs)."""
    prop2 = 128
    if throttle > 1500:
        if throttle < 2000:
            prop2 = _u8(prop2 - (_u16(g[WG_DYN_THR_PID] * (throttle - 1500)) >> 9))
        else:
            prop2 = _u8(prop2 - g[WG_DYN_THR_PID])
    prop1 = _u8(128 - (_u16(g[WG_ROLL_PITCH_RATE] * deflection) >> 9))
    prop1 = _u8((prop1 * prop2) >> 7)
    return _u8((g[WG_P8] * prop1) >> 7), _u8((g[WG_D8] * prop1) >> 7)


@kernel
def multiwii_update(st, g, angle, gyro, stick, throttle, trim, heading_error, deflection,
                    prop):
    """One loop of :class:`MultiWiiAnglePid` on its state ``st`` (NW, int64) with gains ``g``
    (NWG, int64), all ints: returns (output, PTerm, ITerm, −DTerm).

    ``deflection`` is this axis's stick deflection for ``dynP8``/``dynD8`` (:func:`dyn_pd`);
    ``prop`` the horizon blend (``min(max(|rcCommand[PITCH]|, |rcCommand[ROLL]|), 512)`` in
    horizon mode, else 0). The arithmetic is the firmware's (MultiWii.cpp, ``PID_CONTROLLER 1``)
    in its types, with AVR's 16-bit ``int`` where an expression is ``int``."""
    if g[WG_AXIS] == 2:
        if g[WG_HEADING_HOLD]:
            dif = heading_error
            dif = (dif + 180) % 360 - 180
            stick -= (dif * g[WG_MAG_P8]) >> 5
        rc = _int16((stick * (2 * g[WG_YAW_RATE] + 30)) >> 5)
        error = _int16(rc - gyro)
        st[W_GYRO_I_YAW] = _clamp(st[W_GYRO_I_YAW] + error * g[WG_I8], 2 - (1 << 28),
                                  -2 + (1 << 28))
        if abs(rc) > 50:
            st[W_GYRO_I_YAW] = 0
        p_term = _int16((error * g[WG_P8]) >> 6)  # COPTER_WITH_SERVO: no GYRO_P_MAX on a BI
        i_term = _clamp(_int16(st[W_GYRO_I_YAW] >> 13), -250, 250)
        return _int16(p_term + i_term), p_term, i_term, 0

    dyn_p8, dyn_d8 = dyn_pd(g, deflection, throttle)
    st[W_DYN_P8] = dyn_p8
    st[W_DYN_D8] = dyn_d8
    rc = _int16(stick << 1)
    error = _int16(rc - gyro)
    st[W_GYRO_I] = _clamp(_int16(st[W_GYRO_I] + error), -16000, 16000)
    if abs(gyro) > 640:
        st[W_GYRO_I] = 0
    i_term = _int16(((st[W_GYRO_I] >> 7) * g[WG_I8]) >> 6)
    p_term = _int16((rc * g[WG_P8]) >> 6)
    if g[WG_MODE] != MODE_ACRO:
        error_angle = _int16(_clamp(rc, -500, 500) - angle + trim)
        st[W_ANGLE_I] = _clamp(_int16(st[W_ANGLE_I] + error_angle), -10000, 10000)
        p_acc = _int16((error_angle * g[WG_LEVEL_P8]) >> 7)
        limit = _int16(g[WG_LEVEL_D8] * 5)
        p_acc = _clamp(p_acc, -limit, limit)
        i_acc = _int16((st[W_ANGLE_I] * g[WG_LEVEL_I8]) >> 12)
        i_term = _int16(i_acc + ((_int16(i_term - i_acc) * prop) >> 9))
        p_term = _int16(p_acc + ((_int16(p_term - p_acc) * prop) >> 9))
    p_term = _int16(p_term - ((gyro * dyn_p8) >> 6))
    delta = _int16(gyro - st[W_LAST_GYRO])
    st[W_LAST_GYRO] = gyro
    d_sum = _int16(st[W_DELTA1] + st[W_DELTA2] + delta)  # int16: wraps on three big steps
    st[W_DELTA2] = st[W_DELTA1]
    st[W_DELTA1] = delta
    d_term = _int16((d_sum * dyn_d8) >> 5)
    return _int16(p_term + i_term - d_term), p_term, i_term, -d_term


class MultiWiiAnglePid:
    """One axis of MultiWii 2.4 ``PID_CONTROLLER 1``, in the board's integer units.

    ``axis`` is 'roll', 'pitch' or 'yaw'. Roll and pitch fly in ``mode`` (:data:`MODES`):
    'angle' (LEVEL P/I on the angle error, minus the axis P on the gyro, minus D on three gyro
    differences), 'acro' (the rate loop: P and I on stick rate − gyro, minus the same gyro P and
    D) or 'horizon' (the two blended by the stick deflection: angle at centre, acro at full
    stick). Yaw is a rate loop; with ``heading_hold`` the MultiWii MAG mode turns a heading error
    into a rate command. Call :meth:`update` once per loop (2.8 ms on the board; MultiWii ignores
    dt). The Python face of :func:`multiwii_update` (``state`` (NW,), ``params`` the gains array).
    """

    def __init__(self, axis, gains=None, heading_hold=False, mode='angle'):
        if axis not in AXES:
            raise ValueError(f'axis must be roll, pitch or yaw, not {axis!r}')
        if mode not in MODES:
            raise ValueError(f'mode must be angle, horizon or acro, not {mode!r}')
        self.axis = axis
        self.state = np.zeros(NW, dtype=np.int64)
        self._gains = gains or MultiWiiGains()
        self._heading_hold = bool(heading_hold)
        self._mode = mode
        self._pack()

    def _pack(self):
        self.params = multiwii_params(self.axis, self._gains, self._heading_hold, self._mode)

    error_gyro_i = state_field(W_GYRO_I, int)
    error_angle_i = state_field(W_ANGLE_I, int)
    error_gyro_i_yaw = state_field(W_GYRO_I_YAW, int)
    last_gyro = state_field(W_LAST_GYRO, int)
    delta1 = state_field(W_DELTA1, int)
    delta2 = state_field(W_DELTA2, int)
    dyn_p8 = state_field(W_DYN_P8, int)
    dyn_d8 = state_field(W_DYN_D8, int)

    @property
    def gains(self):
        return self._gains

    @gains.setter
    def gains(self, gains):
        self._gains = gains
        self._pack()

    @property
    def heading_hold(self):
        return self._heading_hold

    @heading_hold.setter
    def heading_hold(self, on):
        self._heading_hold = bool(on)
        self._pack()

    @property
    def mode(self):
        """'angle', 'horizon' or 'acro' (:data:`MODES`); the firmware's mode flags. A change
        keeps the integrators: the firmware's RC block zeroes them itself
        (``bicopter_virtual_board.board_firmware.FlightLoop.set_boxes``)."""
        return self._mode

    @mode.setter
    def mode(self, mode):
        if mode not in MODES:
            raise ValueError(f'mode must be angle, horizon or acro, not {mode!r}')
        self._mode = mode
        self._pack()

    def reset(self):
        """Zero the integrators and the gyro history (a fresh start)."""
        self.state[:] = 0

    def reset_integrators(self):
        """Zero the I terms only, as the firmware's RC block does while the throttle stick is at
        or below MINCHECK (``errorGyroI``, ``errorGyroI_YAW``, ``errorAngleI``)."""
        self.state[W_GYRO_I] = self.state[W_ANGLE_I] = self.state[W_GYRO_I_YAW] = 0

    def set_gains(self, gains):
        """New gains; integrators are rescaled so the I term does not jump (bumpless)."""
        old = self.gains
        if gains.level_i8 != old.level_i8 and gains.level_i8 > 0:
            self.error_angle_i = _clamp(self.error_angle_i * old.level_i8 // gains.level_i8,
                                        -10000, 10000)
        if gains.i8 != old.i8 and gains.i8 > 0 and self.axis == 'yaw':
            self.error_gyro_i_yaw = self.error_gyro_i_yaw * old.i8 // gains.i8
        self.gains = gains

    def update(self, angle, gyro, stick=0, throttle=1000, trim=0, heading_error=0, deflection=0,
               prop=0):
        """One loop; returns (output, PTerm, ITerm, −DTerm) as ints (µs).

        ``angle``: this axis's attitude in 0.1° (roll/pitch); ``gyro``: rate in driver units;
        ``stick``: rcCommand (±500; angle setpoint = 2·stick in 0.1°, or a rate command);
        ``throttle``: rcData[THROTTLE] µs for the TPA; ``trim``: angle trim in 0.1°;
        ``heading_error``: heading − hold heading in degrees (yaw with heading hold);
        ``deflection``: ``min(|rcData[axis] − 1500|, 500)`` for ``rollPitchRate``; ``prop``:
        the horizon blend, 0…512 (:func:`multiwii_update`).
        """
        return multiwii_update(self.state, self.params, int(angle), int(gyro), int(stick),
                               int(throttle), int(trim), int(heading_error), int(deflection),
                               int(prop))


@kernel
def multiwii_si_update(st, g, out_limit, measured, setpoint, rate, throttle):
    """:class:`MultiWiiSI`'s update on the core's arrays: SI in (rad, rad/s, µs), (output µs,
    P, I, D, error rad, saturated) out."""
    deg = 180.0 / math.pi
    gyro = round(rate * deg * MULTIWII_GYRO_PER_DPS)
    if g[WG_AXIS] == 2:
        error = wrap_pi(measured - setpoint)
        out, p, i, d = multiwii_update(st, g, 0, gyro, 0, int(throttle), 0,
                                       round(error * deg), 0, 0)
    else:
        error = measured - setpoint
        angle = round(measured * deg * MULTIWII_ANGLE_PER_DEG)
        stick = round(setpoint * deg * MULTIWII_ANGLE_PER_DEG / 2.0)
        out, p, i, d = multiwii_update(st, g, angle, gyro, stick, int(throttle), 0, 0, 0, 0)
    saturated = abs(out) > out_limit
    o = min(max(float(out), -out_limit), out_limit)
    return o, float(p), float(i), float(d), error, saturated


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
        """``measured``/``setpoint`` rad, ``rate`` rad/s, ``throttle`` µs → :class:`PidResult`
        (:func:`multiwii_si_update`)."""
        c = self.core
        return PidResult(*multiwii_si_update(c.state, c.params, float(self.out_limit),
                                             float(measured), float(setpoint), float(rate),
                                             float(throttle)))


def load_kernels(form):
    """One update of a throwaway controller of ``form`` ('multiwii' or 'textbook'): its compiled
    kernels load now (from the JIT cache, or compile on a first run), not on a first sample."""
    if form == 'multiwii':
        MultiWiiSI('roll').update(0.0, 0.0, 0.0, 1000.0)
    else:
        TextbookPid().update(0.0, 0.0, 0.01, 0.0)
