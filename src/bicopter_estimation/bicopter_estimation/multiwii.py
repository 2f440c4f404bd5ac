"""MultiWii 2.4's attitude estimate (``IMU.cpp``: ``computeIMU``, ``getEstimatedAttitude``), in
its integer units and its arithmetic.

The board of the paper runs MultiWii 2.4 (docs/design.md): this is its gravity-vector filter,
ported line by line so that the virtual flight board runs the firmware's loop on the board's own
numbers (``tests/test_multiwii_conformance.py`` holds it to the original code's outputs, cycle by
cycle):

- accelerometer low-passed per axis with factor 1/16 (``ACC_LPF_FACTOR 4``): ``smooth = lpf >> 4``
  then ``lpf += acc − smooth`` (``lpf`` a ``uint32``);
- the 32-bit estimated gravity vector ``EstG`` (16.16 fixed point) is rotated by the gyro angle
  increments with the small-angle rotation ``rotateV32``;
- complementary step ``EstG += (smooth − EstG) << 6``, i.e. gyro weight 1 − 1/1024 per loop
  (``GYR_CMPF_FACTOR 10``), run only while ``870 < accMag >> 8 < 1177`` with ``accMag`` the
  squared magnitude of ``smooth`` (the gate; ``(int16)(0.85·ACC_1G²/256)`` and
  ``(int16)(1.15·ACC_1G²/256)``: |a| within 0.922–1.072 g, the code comment's "0.85–1.15 G" is
  for |a|²);
- roll = ``_atan2(X, Z)``, pitch = ``_atan2(Y, √(X² + Z²))`` in 0.1° with MultiWii's ``_atan2``
  approximation and ``InvSqrt``; heading (°) from the magnetometer vector ``EstM``, which without
  a magnetometer (``MAG`` off) is only rotated by the gyro, never renormalised.

Arithmetic as the firmware's (and the host build the golden outputs come from):

- ``float`` is IEEE single precision (AVR's ``double`` is 32-bit too): every float operation is
  rounded to float32 (:func:`f32`), constants included (``GYRO_SCALE`` folded in float32, one
  rounding per operation, as avr-gcc folds it);
- int32 wraps: ``EstG``/``EstM``, ``accMag`` and the heading's integer sub-expression
  ``EstM.Y·(X² + Z²) − (EstM.X·X + EstM.Z·Z)·Y``, which leaves int32 once ``EstM`` has grown
  during long fast rotations (the firmware's comment calls that risk "null with real values"; it
  is not: the heading then jumps, e.g. 156° → 20°); :attr:`MultiWiiIMU.heading_wrapped` says when;
- int16 where the firmware stores int16 (``accSmooth``, the angle increments, ``accMag >> 8``,
  ``_atan2``'s result, and the 16-bit ``int`` difference ``accSmooth − EstG.Y16`` of AVR);
- float → int conversions truncate toward zero; one that does not fit (NaN, from ``_atan2(0, 0)``)
  gives the x86 host's ``INT_MIN``, i.e. ``_atan2(0, 0) = 900``.

Units and axes (``MultiWiiIMU``), as after MultiWii's sensor orientation macros, in the order
``(ROLL, PITCH, YAW)``:

- accelerometer: MPU6050 at ±8 g, raw >> 3 = **512 LSB per g**; ``acc[ROLL]`` along body left
  (FLU +y), ``acc[PITCH]`` along body back (FLU −x), ``acc[YAW]`` up (FLU +z); level at rest
  reads ``(0, 0, 512)``;
- gyro: ±2000 °/s, raw >> 2 = **4.1 LSB per °/s** (``GYRO_SCALE = 4/16.4 · π/180 · 1e−6`` rad per
  LSB per µs); ``gyro[ROLL]`` = FLU p (right side down positive), ``gyro[PITCH]`` = FLU q (nose
  down positive), ``gyro[YAW]`` = −FLU r (nose right positive);
- out: ``angle_roll``, ``angle_pitch`` in 0.1° with REP-103 signs (roll right side down, pitch
  nose down positive), ``heading`` in whole degrees, nose right positive;
- ``dt_us``: loop period in µs as the firmware's ``uint16`` micros difference.

Two gyro values per loop, as ``computeIMU`` has them: the estimator reads ``gyroADC``, which in the
firmware is the *previous* loop's second gyro read, and the PID reads ``gyroData``, the weighted
mean of this loop's two reads and the last two (:class:`GyroInterleave`). The caller chooses what
it feeds to each (the virtual board: the firmware's way; the golden outputs: one value for both).

:class:`MultiWiiFilter` is the SI adapter with the same ``update`` signature as the other filters
(FLU rad/s and m/s² in, body→ENU quaternion out), used by the ``attitude_estimator`` node.
"""

import math
import struct

from bicopter_common.board_units import (MULTIWII_ACC_1G as ACC_1G, MULTIWII_ACC_LIMIT,
                                         MULTIWII_GYRO_LIMIT, MULTIWII_GYRO_PER_DPS)

from .quaternion import from_euler_zyx

STANDARD_GRAVITY = 9.80665

_F = struct.Struct('<f')
_I = struct.Struct('<i')
_INT32_MIN = -0x80000000


def f32(x):
    """``x`` rounded to IEEE single precision, as a C ``(float)`` cast (overflow → ±inf)."""
    try:
        return _F.unpack(_F.pack(x))[0]
    except OverflowError:
        return math.copysign(math.inf, x)


def int16(v):
    """Two's-complement wrap of an integer to int16."""
    return ((v + 0x8000) & 0xFFFF) - 0x8000


def int32(v):
    """Two's-complement wrap of an integer to int32."""
    return ((v + 0x80000000) & 0xFFFFFFFF) - 0x80000000


def trunc32(x):
    """float → int32 as the host converts it: toward zero; NaN or out of range → ``INT_MIN``."""
    if x != x or not -2147483648.0 <= x < 2147483648.0:
        return _INT32_MIN
    return int(x)


def cdiv(a, b):
    """C integer division (truncates toward zero)."""
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


#: ``GYRO_SCALE (4 / 16.4 * PI / 180.0 / 1000000.0)`` folded in float32, one rounding per step.
GYRO_SCALE = f32(f32(f32(f32(4.0 / f32(16.4)) * f32(math.pi)) / 180.0) / 1e6)
_ATAN_K = f32(2046.43)
_ATAN_C = f32(3.5714)
_INVSQRT_A = f32(1.68191409)
_INVSQRT_B = f32(0.703952253)


def mw_atan2(y, x):
    """MultiWii's ``_atan2(int32 y, int32 x)``: angle in 0.1° (int16), max error ≈ 0.3°."""
    z = f32(float(y))
    c = abs(y) < abs(x)
    if c:
        z = f32(z / f32(float(x)))
    elif z == 0.0:  # y = x = 0: 0/0 is NaN, which the host converts to INT_MIN, int16 0
        z = math.nan
    else:
        z = f32(f32(float(x)) / z)
    a = int16(trunc32(f32(_ATAN_K * f32(z / f32(_ATAN_C + f32(z * z))))))
    if c:
        if x < 0:
            a = int16(a - 1800 if y < 0 else a + 1800)
    else:
        a = int16(900 - a)
        if y < 0:
            a = int16(a - 1800)
    return a


def inv_sqrt(x):
    """MultiWii's ``InvSqrt`` (bit-trick 1/√x with one Newton step) on float32."""
    x = f32(x)
    i = _I.unpack(_F.pack(x))[0]
    f = _F.unpack(_I.pack(int32(0x5f1ffff9 - (i >> 1))))[0]
    return f32(f * f32(_INVSQRT_A - f32(f32(f32(_INVSQRT_B * x) * f) * f)))


class GyroInterleave:
    """``computeIMU``'s two gyro reads per loop → ``gyroData`` for the PID, int16 per axis.

    ``gyroData = (r1 + r2 + previous) / 3`` (C division) with ``previous = (r1 + r2) >> 1`` of the
    last loop, i.e. a weighted mean of the last four reads. State: :attr:`previous` (3 ints).
    """

    def __init__(self):
        self.previous = [0, 0, 0]

    def update(self, read1, read2):
        """This loop's two reads (3 ints each, ``(ROLL, PITCH, YAW)``) → ``gyroData`` (3 ints)."""
        prev = self.previous
        out = [0, 0, 0]
        for axis in (0, 1, 2):
            inter = int16(read1[axis] + read2[axis])
            out[axis] = int16(cdiv(inter + prev[axis], 3))
            prev[axis] = inter >> 1
        return out


def _gate_bound(factor, acc_1g):
    """``(int16_t)(factor * ACC_1G * ACC_1G / 256)`` in float32 (the gate's bounds)."""
    return int16(trunc32(f32(f32(f32(f32(factor) * acc_1g) * acc_1g) / 256.0)))


class MultiWiiIMU:
    """``getEstimatedAttitude()`` state and step, integer driver units (module docstring).

    ``update(acc, gyro, dt_us)`` takes two 3-sequences of ints in ``(ROLL, PITCH, YAW)`` order
    (``accADC`` and ``gyroADC``) and returns ``(angle_roll, angle_pitch, heading)`` (0.1°, 0.1°,
    °). State (explicit, ints): ``lpf_acc`` (3 × uint32), ``est_g`` and ``est_m`` (3 × int32,
    16.16). After a step: ``acc_smooth`` (low-passed accelerometer, 3 × int16), ``acc_used``
    (the gate let the accelerometer in), ``small_angles_25`` (tilt below 25°),
    ``heading_wrapped`` (the heading's integer sub-expression left int32 and wrapped).
    """

    def __init__(self, acc_lpf_factor=4, gyr_cmpf_factor=10, acc_1g=ACC_1G,
                 gyro_scale=GYRO_SCALE):
        self.acc_lpf_factor = int(acc_lpf_factor)
        self.gyr_cmpf_factor = int(gyr_cmpf_factor)
        self.acc_1g = int(acc_1g)
        self._scale16 = f32(f32(gyro_scale) * 65536.0)  # GYRO_SCALE * 65536
        self._mag_lo = _gate_bound(0.85, self.acc_1g)  # 870 at ACC_1G 512
        self._mag_hi = _gate_bound(1.15, self.acc_1g)  # 1177
        self._accz_25deg = int16(trunc32(f32(self.acc_1g * f32(0.90631))))  # ACC_1G·cos(25°)
        self.reset()

    def reset(self, acc=None):
        """Power-up state: ``EstG`` level and the accelerometer filter empty (as the firmware).

        With ``acc`` (a resting reading, driver units) the filter starts settled on it instead.
        """
        if acc is None:
            self.lpf_acc = [0, 0, 0]
            self.est_g = [0, 0, self.acc_1g << 16]
        else:
            self.lpf_acc = [(int(a) << self.acc_lpf_factor) & 0xFFFFFFFF for a in acc]
            self.est_g = [int32(int(a) << 16) for a in acc]
        self.est_m = [0, 1 << 24, 0]
        self.acc_smooth = [0, 0, 0]
        self.acc_used = False
        self.small_angles_25 = False
        self.heading_wrapped = False
        self.angle_roll = self.angle_pitch = 0
        self.heading = 0
        self._attitude()

    def _attitude(self):
        """Angles and heading of the current ``EstG``/``EstM`` (end of getEstimatedAttitude)."""
        g = self.est_g
        m = self.est_m
        gx, gy, gz = g[0] >> 16, g[1] >> 16, g[2] >> 16
        self.small_angles_25 = gz > self._accz_25deg
        sq_xz = int32(gx * gx + gz * gz)
        inv_g = inv_sqrt(float(int32(sq_xz + gy * gy)))
        self.angle_roll = mw_atan2(gx, gz)
        self.angle_pitch = mw_atan2(gy, trunc32(f32(inv_sqrt(float(sq_xz)) * f32(float(sq_xz)))))
        mx, my, mz = m[0] >> 16, m[1] >> 16, m[2] >> 16
        exact = my * sq_xz - (mx * gx + mz * gz) * gy
        wrapped = int32(exact)  # what int32 arithmetic leaves, intermediates wrapping included
        self.heading_wrapped = wrapped != exact
        heading = mw_atan2(int32(mz * gx - mx * gz), trunc32(f32(f32(float(wrapped)) * inv_g)))
        self.heading = cdiv(heading, 10)

    @staticmethod
    def _rotate(v, d):
        """``rotateV32``: small-angle rotation of a 16.16 vector by int16 angle increments."""
        x, y, z = v[0] >> 16, v[1] >> 16, v[2] >> 16
        v[2] = int32(v[2] - (d[0] * x + d[1] * y))
        v[0] = int32(v[0] + d[0] * z - d[2] * y)
        v[1] = int32(v[1] + d[1] * z + d[2] * x)

    def update(self, acc, gyro, dt_us):
        """One loop of ``getEstimatedAttitude``; returns ``(roll 0.1°, pitch 0.1°, heading °)``.

        ``acc=None`` (not the firmware's: it always has a reading): no accelerometer this loop,
        so its low-pass holds and the gravity estimate is only rotated by the gyro.
        """
        scale = f32(float(int(dt_us) & 0xFFFF) * self._scale16)
        shift = self.acc_lpf_factor
        lpf = self.lpf_acc
        smooth = self.acc_smooth
        acc_mag = 0
        delta = [0, 0, 0]
        for axis in (0, 1, 2):
            if acc is not None:
                s = int16(lpf[axis] >> shift)
                smooth[axis] = s
                lpf[axis] = (lpf[axis] + int(acc[axis]) - s) & 0xFFFFFFFF
                acc_mag += s * s
            delta[axis] = int16(trunc32(f32(float(int(gyro[axis])) * scale)))
        g = self.est_g
        self._rotate(g, delta)
        self._rotate(self.est_m, delta)
        mag = int16(int32(acc_mag) >> 8)
        self.acc_used = acc is not None and self._mag_lo < mag < self._mag_hi
        if self.acc_used:
            k = 16 - self.gyr_cmpf_factor
            for axis in (0, 1, 2):
                # AVR's int is 16-bit: the difference wraps there before the int32 cast
                g[axis] = int32(g[axis] + (int16(smooth[axis] - (g[axis] >> 16)) << k))
        self._attitude()
        return self.angle_roll, self.angle_pitch, self.heading


def si_to_driver(wx, wy, wz, fx, fy, fz, gravity=STANDARD_GRAVITY):
    """FLU rad/s and m/s² → MultiWii ``(acc, gyro)`` int tuples, ``(ROLL, PITCH, YAW)`` order.

    Rounded to the driver's LSB and clipped to its range (±8 g, ±2000 °/s) as the sensor would.
    """
    ka = ACC_1G / gravity
    kg = MULTIWII_GYRO_PER_DPS * 180.0 / math.pi

    def clip(v, lim):
        return lim if v > lim else (-lim if v < -lim else v)
    acc = (clip(round(fy * ka), MULTIWII_ACC_LIMIT), clip(round(-fx * ka), MULTIWII_ACC_LIMIT),
           clip(round(fz * ka), MULTIWII_ACC_LIMIT))
    gyro = (clip(round(wx * kg), MULTIWII_GYRO_LIMIT), clip(round(wy * kg), MULTIWII_GYRO_LIMIT),
            clip(round(-wz * kg), MULTIWII_GYRO_LIMIT))
    return acc, gyro


class MultiWiiFilter:
    """SI adapter around :class:`MultiWiiIMU` with the common filter interface.

    ``update(wx, wy, wz, fx, fy, fz, dt, acc_ok=True)``: FLU gyro (rad/s, the bias set with
    ``set_bias`` is subtracted as MultiWii subtracts its gyro calibration), accelerometer (m/s²),
    dt (s). ``acc_ok=False``: no accelerometer for this sample (pure gyro propagation, the
low-pass holds). ``quaternion`` is the
    body→ENU quaternion of (roll, pitch, −heading) — yaw starts at 0 and follows the gyro.
    ``firmware_start=True`` starts like the board (level, empty filter); otherwise the first
    sample (or :meth:`start`) seeds the filter with the accelerometer.
    """

    def __init__(self, firmware_start=False, gravity=STANDARD_GRAVITY):
        self.core = MultiWiiIMU()
        self.firmware_start = bool(firmware_start)
        self.gravity = float(gravity)
        self.bx = self.by = self.bz = 0.0
        self.reset()

    def reset(self, keep_bias=True):
        if not keep_bias:
            self.bx = self.by = self.bz = 0.0
        self.core.reset()
        self.initialized = self.firmware_start

    def set_bias(self, bx, by, bz):
        self.bx, self.by, self.bz = float(bx), float(by), float(bz)

    @property
    def bias(self):
        return self.bx, self.by, self.bz

    def start(self, fx, fy, fz, dt=None):
        """Seed the firmware state with a resting accelerometer reading (m/s², FLU)."""
        acc, _ = si_to_driver(0.0, 0.0, 0.0, fx, fy, fz, self.gravity)
        self.core.reset(acc)
        self.initialized = True

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        if not self.initialized:
            self.start(fx, fy, fz)
        acc, gyro = si_to_driver(wx - self.bx, wy - self.by, wz - self.bz, fx, fy, fz,
                                 self.gravity)
        self.core.update(acc if acc_ok else None, gyro, round(dt * 1e6))

    @property
    def acc_used(self):
        """The accelerometer entered the last update (the firmware's gate, and a reading)."""
        return self.core.acc_used

    @property
    def roll_pitch_yaw(self):
        """REP-103 ``(roll, pitch, yaw)`` in rad from the firmware's 0.1° and ° outputs."""
        c = self.core
        return (math.radians(c.angle_roll * 0.1), math.radians(c.angle_pitch * 0.1),
                -math.radians(c.heading))

    @property
    def quaternion(self):
        return from_euler_zyx(*self.roll_pitch_yaw)
