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

The arithmetic is kernels (:mod:`bicopter_common.jit`) on one float64 state array (every value an
integer held exactly, offsets below): :func:`mw_update`, :func:`mw_reset` for the firmware's
filter, :func:`mwf_update`, :func:`mwf_start` for the SI adapter; the classes are their Python
faces, and the estimator's and the whole-loop kernels call them directly.
"""

import math

import numpy as np

from bicopter_common.board_units import (MULTIWII_ACC_1G as ACC_1G,
                                         MULTIWII_ACC_LIMIT as ACC_LIMIT,
                                         MULTIWII_GYRO_LIMIT as GYRO_LIMIT,
                                         MULTIWII_GYRO_PER_DPS as GYRO_LSB_PER_DPS)
from bicopter_common.jit import kernel, state_field
from bicopter_common.physics import GRAVITY
from bicopter_common.rotations import quat_from_rpy

STANDARD_GRAVITY = GRAVITY  # m/s²: the name the filter's API uses

_INT32_MIN = -0x80000000


@kernel
def f32(x):
    """``x`` rounded to IEEE single precision, as a C ``(float)`` cast (overflow → ±inf)."""
    return float(np.float32(x))


@kernel
def int16(v):
    """Two's-complement wrap of an integer to int16."""
    return ((v + 0x8000) & 0xFFFF) - 0x8000


@kernel
def int32(v):
    """Two's-complement wrap of an integer to int32."""
    return ((v + 0x80000000) & 0xFFFFFFFF) - 0x80000000


@kernel
def trunc32(x):
    """float → int32 as the host converts it: toward zero; NaN or out of range → ``INT_MIN``."""
    if x != x or not -2147483648.0 <= x < 2147483648.0:
        return _INT32_MIN
    return int(x)


@kernel
def cdiv(a, b):
    """C integer division (truncates toward zero)."""
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


def _f32(x):
    return float(np.float32(x))


#: ``GYRO_SCALE (4 / 16.4 * PI / 180.0 / 1000000.0)`` folded in float32, one rounding per step.
GYRO_SCALE = _f32(_f32(_f32(_f32(4.0 / _f32(16.4)) * _f32(math.pi)) / 180.0) / 1e6)
_ATAN_K = _f32(2046.43)
_ATAN_C = _f32(3.5714)
_INVSQRT_A = _f32(1.68191409)
_INVSQRT_B = _f32(0.703952253)


@kernel
def cabs32(v):
    """C's ``abs`` of an int32 (Arduino's macro ``x > 0 ? x : -x``): ``abs(INT_MIN)`` wraps to
    ``INT_MIN``, a negative number."""
    return int32(-v) if v < 0 else v


@kernel
def mw_atan2(y, x):
    """MultiWii's ``_atan2(int32 y, int32 x)``: angle in 0.1° (int16), max error ≈ 0.3°. Its
    ``abs(y) < abs(x)`` is C's (:func:`cabs32`): an ``INT_MIN`` argument (the heading's divisor
    out of int32 range, after ``EstM`` has grown) compares as negative, as on the board."""
    z = f32(float(y))
    c = cabs32(y) < cabs32(x)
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


@kernel
def inv_sqrt(x):
    """MultiWii's ``InvSqrt`` (bit-trick 1/√x with one Newton step) on float32."""
    x = f32(x)
    i = int(np.float32(x).view(np.int32))
    f = float(np.int32(int32(0x5f1ffff9 - (i >> 1))).view(np.float32))
    return f32(f * f32(_INVSQRT_A - f32(f32(f32(_INVSQRT_B * x) * f) * f)))


@kernel
def gyro_interleave(previous, r0, r1, r2, s0, s1, s2):
    """``computeIMU``'s ``gyroData`` (3 ints) of this loop's two reads (r, s; ``(ROLL, PITCH,
    YAW)``); ``previous`` (3, int64): ``(r1 + r2) >> 1`` of the last loop, updated."""
    a = int16(r0 + s0)
    b = int16(r1 + s1)
    c = int16(r2 + s2)
    out = (int16(cdiv(a + previous[0], 3)), int16(cdiv(b + previous[1], 3)),
           int16(cdiv(c + previous[2], 3)))
    previous[0], previous[1], previous[2] = a >> 1, b >> 1, c >> 1
    return out


class GyroInterleave:
    """``computeIMU``'s two gyro reads per loop → ``gyroData`` for the PID, int16 per axis.

    ``gyroData = (r1 + r2 + previous) / 3`` (C division) with ``previous = (r1 + r2) >> 1`` of the
    last loop, i.e. a weighted mean of the last four reads. State: :attr:`previous` (3 ints).
    """

    def __init__(self):
        self._previous = np.zeros(3, dtype=np.int64)

    @property
    def previous(self):
        return self._previous.tolist()

    def update(self, read1, read2):
        """This loop's two reads (3 ints each, ``(ROLL, PITCH, YAW)``) → ``gyroData`` (3 ints)."""
        return list(gyro_interleave(self._previous, int(read1[0]), int(read1[1]), int(read1[2]),
                                    int(read2[0]), int(read2[1]), int(read2[2])))


@kernel
def _gate_bound(factor, acc_1g):
    """``(int16_t)(factor * ACC_1G * ACC_1G / 256)`` in float32 (the gate's bounds)."""
    return int16(trunc32(f32(f32(f32(f32(factor) * acc_1g) * acc_1g) / 256.0)))


# -- the firmware filter's state array (integers, held exactly in float64) --------------------
(M_LPF_FACTOR, M_CMPF_FACTOR, M_ACC_1G, M_SCALE16, M_MAG_LO, M_MAG_HI, M_ACCZ_25) = range(7)
M_LPF = 7          # lpf_acc (3 × uint32)
M_EST_G = 10       # EstG (3 × int32, 16.16)
M_EST_M = 13       # EstM (3 × int32, 16.16)
M_SMOOTH = 16      # accSmooth (3 × int16)
M_ACC_USED, M_SMALL_25, M_HEADING_WRAPPED = 19, 20, 21
M_ROLL, M_PITCH, M_HEADING = 22, 23, 24
NM = 25


@kernel
def _attitude(m):
    """Angles and heading of the current ``EstG``/``EstM`` (end of getEstimatedAttitude)."""
    gx, gy, gz = int(m[M_EST_G]) >> 16, int(m[M_EST_G + 1]) >> 16, int(m[M_EST_G + 2]) >> 16
    m[M_SMALL_25] = 1.0 if gz > m[M_ACCZ_25] else 0.0
    sq_xz = int32(gx * gx + gz * gz)
    inv_g = inv_sqrt(float(int32(sq_xz + gy * gy)))
    m[M_ROLL] = mw_atan2(gx, gz)
    m[M_PITCH] = mw_atan2(gy, trunc32(f32(inv_sqrt(float(sq_xz)) * f32(float(sq_xz)))))
    mx, my, mz = int(m[M_EST_M]) >> 16, int(m[M_EST_M + 1]) >> 16, int(m[M_EST_M + 2]) >> 16
    exact = my * sq_xz - (mx * gx + mz * gz) * gy
    wrapped = int32(exact)  # what int32 arithmetic leaves, intermediates wrapping included
    m[M_HEADING_WRAPPED] = 1.0 if wrapped != exact else 0.0
    heading = mw_atan2(int32(mz * gx - mx * gz), trunc32(f32(f32(float(wrapped)) * inv_g)))
    m[M_HEADING] = cdiv(heading, 10)


@kernel
def mw_init(m, acc_lpf_factor, gyr_cmpf_factor, acc_1g, gyro_scale):
    """A new filter in ``m`` (NM,): its settings (the firmware's #defines) and a reset."""
    m[:] = 0.0
    m[M_LPF_FACTOR], m[M_CMPF_FACTOR], m[M_ACC_1G] = acc_lpf_factor, gyr_cmpf_factor, acc_1g
    m[M_SCALE16] = f32(f32(gyro_scale) * 65536.0)  # GYRO_SCALE * 65536
    m[M_MAG_LO] = _gate_bound(0.85, acc_1g)  # 870 at ACC_1G 512
    m[M_MAG_HI] = _gate_bound(1.15, acc_1g)  # 1177
    m[M_ACCZ_25] = int16(trunc32(f32(acc_1g * f32(0.90631))))  # ACC_1G·cos(25°)
    mw_reset(m, False, 0, 0, 0)


@kernel
def mw_reset(m, settled, a0, a1, a2):
    """Power-up state: ``EstG`` level and the accelerometer filter empty (as the firmware); with
    ``settled`` the filter starts settled on the resting reading (a0, a1, a2) (driver units)."""
    acc_1g = int(m[M_ACC_1G])
    if not settled:
        m[M_LPF] = m[M_LPF + 1] = m[M_LPF + 2] = 0.0
        m[M_EST_G], m[M_EST_G + 1], m[M_EST_G + 2] = 0.0, 0.0, acc_1g << 16
    else:
        k = int(m[M_LPF_FACTOR])
        m[M_LPF], m[M_LPF + 1], m[M_LPF + 2] = ((a0 << k) & 0xFFFFFFFF, (a1 << k) & 0xFFFFFFFF,
                                                (a2 << k) & 0xFFFFFFFF)
        m[M_EST_G], m[M_EST_G + 1], m[M_EST_G + 2] = int32(a0 << 16), int32(a1 << 16), int32(
            a2 << 16)
    m[M_EST_M], m[M_EST_M + 1], m[M_EST_M + 2] = 0.0, 1 << 24, 0.0
    m[M_SMOOTH] = m[M_SMOOTH + 1] = m[M_SMOOTH + 2] = 0.0
    m[M_ACC_USED] = m[M_SMALL_25] = m[M_HEADING_WRAPPED] = 0.0
    m[M_ROLL] = m[M_PITCH] = m[M_HEADING] = 0.0
    _attitude(m)


@kernel
def _rotate(m, o, d0, d1, d2):
    """``rotateV32``: small-angle rotation of the 16.16 vector at ``m[o:o + 3]`` by int16 angle
    increments."""
    v0, v1, v2 = int(m[o]), int(m[o + 1]), int(m[o + 2])
    x, y, z = v0 >> 16, v1 >> 16, v2 >> 16
    m[o + 2] = int32(v2 - (d0 * x + d1 * y))
    m[o] = int32(v0 + d0 * z - d2 * y)
    m[o + 1] = int32(v1 + d1 * z + d2 * x)


@kernel
def _smooth(m, axis, a, shift):
    """One axis of the accelerometer low-pass (``smooth = lpf >> shift; lpf += acc − smooth``);
    returns smooth²."""
    lpf = int(m[M_LPF + axis])
    s = int16(lpf >> shift)
    m[M_SMOOTH + axis] = s
    m[M_LPF + axis] = (lpf + a - s) & 0xFFFFFFFF
    return s * s


@kernel
def mw_update(m, has_acc, a0, a1, a2, g0, g1, g2, dt_us):
    """One loop of ``getEstimatedAttitude`` on ``m`` with ``accADC`` (a0…a2; ``has_acc`` False:
    no accelerometer this loop, not the firmware's: its low-pass holds and the gravity estimate
    is only rotated by the gyro), ``gyroADC`` (g0…g2) and the loop time (µs)."""
    scale = f32(float(dt_us & 0xFFFF) * m[M_SCALE16])
    shift = int(m[M_LPF_FACTOR])
    acc_mag = 0
    if has_acc:
        acc_mag = _smooth(m, 0, a0, shift) + _smooth(m, 1, a1, shift) + _smooth(m, 2, a2, shift)
    d0 = int16(trunc32(f32(float(g0) * scale)))
    d1 = int16(trunc32(f32(float(g1) * scale)))
    d2 = int16(trunc32(f32(float(g2) * scale)))
    _rotate(m, M_EST_G, d0, d1, d2)
    _rotate(m, M_EST_M, d0, d1, d2)
    mag = int16(int32(acc_mag) >> 8)
    used = has_acc and m[M_MAG_LO] < mag < m[M_MAG_HI]
    m[M_ACC_USED] = 1.0 if used else 0.0
    if used:
        k = 16 - int(m[M_CMPF_FACTOR])
        for axis in range(3):
            g = int(m[M_EST_G + axis])
            # AVR's int is 16-bit: the difference wraps there before the int32 cast
            m[M_EST_G + axis] = int32(g + (int16(int(m[M_SMOOTH + axis]) - (g >> 16)) << k))
    _attitude(m)


def _ints(offset, n=3):
    def get(self):
        return [int(v) for v in self.state[offset:offset + n]]

    def set_(self, values):
        self.state[offset:offset + n] = [int(v) for v in values]

    return property(get, set_)


class MultiWiiIMU:
    """``getEstimatedAttitude()`` state and step, integer driver units (module docstring).

    ``update(acc, gyro, dt_us)`` takes two 3-sequences of ints in ``(ROLL, PITCH, YAW)`` order
    (``accADC`` and ``gyroADC``) and returns ``(angle_roll, angle_pitch, heading)`` (0.1°, 0.1°,
    °). State (explicit, ints): ``lpf_acc`` (3 × uint32), ``est_g`` and ``est_m`` (3 × int32,
    16.16). After a step: ``acc_smooth`` (low-passed accelerometer, 3 × int16), ``acc_used``
    (the gate let the accelerometer in), ``small_angles_25`` (tilt below 25°),
    ``heading_wrapped`` (the heading's integer sub-expression left int32 and wrapped).
    ``state``: the kernels' array (NM,), e.g. a view into a larger state.
    """

    def __init__(self, acc_lpf_factor=4, gyr_cmpf_factor=10, acc_1g=ACC_1G,
                 gyro_scale=GYRO_SCALE, state=None):
        self.state = np.zeros(NM) if state is None else state
        mw_init(self.state, int(acc_lpf_factor), int(gyr_cmpf_factor), int(acc_1g),
                float(gyro_scale))

    acc_lpf_factor = state_field(M_LPF_FACTOR, int)
    gyr_cmpf_factor = state_field(M_CMPF_FACTOR, int)
    acc_1g = state_field(M_ACC_1G, int)
    lpf_acc = _ints(M_LPF)
    est_g = _ints(M_EST_G)
    est_m = _ints(M_EST_M)
    acc_smooth = _ints(M_SMOOTH)
    acc_used = state_field(M_ACC_USED, bool)
    small_angles_25 = state_field(M_SMALL_25, bool)
    heading_wrapped = state_field(M_HEADING_WRAPPED, bool)
    angle_roll = state_field(M_ROLL, int)
    angle_pitch = state_field(M_PITCH, int)
    heading = state_field(M_HEADING, int)

    def reset(self, acc=None):
        """Power-up state: ``EstG`` level and the accelerometer filter empty (as the firmware).

        With ``acc`` (a resting reading, driver units) the filter starts settled on it instead.
        """
        if acc is None:
            mw_reset(self.state, False, 0, 0, 0)
        else:
            mw_reset(self.state, True, int(acc[0]), int(acc[1]), int(acc[2]))

    def update(self, acc, gyro, dt_us):
        """One loop of ``getEstimatedAttitude``; returns ``(roll 0.1°, pitch 0.1°, heading °)``.

        ``acc=None`` (not the firmware's: it always has a reading): no accelerometer this loop,
        so its low-pass holds and the gravity estimate is only rotated by the gyro.
        """
        a = (0, 0, 0) if acc is None else acc
        mw_update(self.state, acc is not None, int(a[0]), int(a[1]), int(a[2]), int(gyro[0]),
                  int(gyro[1]), int(gyro[2]), int(dt_us))
        return self.angle_roll, self.angle_pitch, self.heading


@kernel
def si_to_driver(wx, wy, wz, fx, fy, fz, gravity=STANDARD_GRAVITY):
    """FLU rad/s and m/s² → MultiWii ``(acc, gyro)`` int tuples, ``(ROLL, PITCH, YAW)`` order.

    Rounded to the driver's LSB (half to even) and clipped to its range (±8 g, ±2000 °/s) as the
    sensor would.
    """
    ka = ACC_1G / gravity
    kg = GYRO_LSB_PER_DPS * 180.0 / math.pi
    acc = (_clip(round(fy * ka), ACC_LIMIT), _clip(round(-fx * ka), ACC_LIMIT),
           _clip(round(fz * ka), ACC_LIMIT))
    gyro = (_clip(round(wx * kg), GYRO_LIMIT), _clip(round(wy * kg), GYRO_LIMIT),
            _clip(round(-wz * kg), GYRO_LIMIT))
    return acc, gyro


@kernel
def _clip(v, lim):
    return lim if v > lim else (-lim if v < -lim else v)


# -- the SI adapter: the firmware filter's state, then the adapter's --------------------------
W_FIRMWARE_START = NM
W_GRAVITY = NM + 1
W_BIAS = NM + 2            # (3) rad/s
W_INITIALIZED = NM + 5
NMF = NM + 6


@kernel
def mwf_init(w, firmware_start, gravity):
    """A new adapter in ``w`` (NMF,): MultiWii's #defines, bias 0."""
    mw_init(w[:NM], 4, 10, ACC_1G, GYRO_SCALE)
    w[W_FIRMWARE_START] = 1.0 if firmware_start else 0.0
    w[W_GRAVITY] = gravity
    w[W_INITIALIZED] = w[W_FIRMWARE_START]


@kernel
def mwf_reset(w, keep_bias):
    if not keep_bias:
        w[W_BIAS] = w[W_BIAS + 1] = w[W_BIAS + 2] = 0.0
    mw_reset(w[:NM], False, 0, 0, 0)
    w[W_INITIALIZED] = w[W_FIRMWARE_START]


@kernel
def mwf_start(w, fx, fy, fz):
    """Seed the firmware state with a resting accelerometer reading (m/s², FLU)."""
    acc, _ = si_to_driver(0.0, 0.0, 0.0, fx, fy, fz, w[W_GRAVITY])
    mw_reset(w[:NM], True, acc[0], acc[1], acc[2])
    w[W_INITIALIZED] = 1.0


@kernel
def mwf_update(w, wx, wy, wz, fx, fy, fz, dt, acc_ok):
    """One sample: FLU gyro (rad/s, the bias subtracted), accelerometer (m/s²), dt (s)."""
    if w[W_INITIALIZED] == 0.0:
        mwf_start(w, fx, fy, fz)
    acc, gyro = si_to_driver(wx - w[W_BIAS], wy - w[W_BIAS + 1], wz - w[W_BIAS + 2], fx, fy, fz,
                             w[W_GRAVITY])
    mw_update(w[:NM], acc_ok, acc[0], acc[1], acc[2], gyro[0], gyro[1], gyro[2],
              round(dt * 1e6))


@kernel
def mwf_roll_pitch_yaw(w):
    """REP-103 ``(roll, pitch, yaw)`` in rad from the firmware's 0.1° and ° outputs."""
    return (math.radians(w[M_ROLL] * 0.1), math.radians(w[M_PITCH] * 0.1),
            -math.radians(w[M_HEADING]))


@kernel
def mwf_quaternion(w):
    """The body→ENU quaternion of (roll, pitch, −heading)."""
    r, p, y = mwf_roll_pitch_yaw(w)
    return quat_from_rpy(r, p, y)


class MultiWiiFilter:
    """SI adapter around :class:`MultiWiiIMU` with the common filter interface.

    ``update(wx, wy, wz, fx, fy, fz, dt, acc_ok=True)``: FLU gyro (rad/s, the bias set with
    ``set_bias`` is subtracted as MultiWii subtracts its gyro calibration), accelerometer (m/s²),
    dt (s). ``acc_ok=False``: no accelerometer for this sample (pure gyro propagation, the
    low-pass holds). ``quaternion`` is the body→ENU quaternion of (roll, pitch, −heading) — yaw
    starts at 0 and follows the gyro. ``firmware_start=True`` starts like the board (level, empty
    filter); otherwise the first sample (or :meth:`start`) seeds the filter with the
    accelerometer. ``state``: the kernels' array (NMF,).
    """

    def __init__(self, firmware_start=False, gravity=STANDARD_GRAVITY, state=None):
        self.state = np.zeros(NMF) if state is None else state
        mwf_init(self.state, bool(firmware_start), float(gravity))
        self.core = MultiWiiIMU.__new__(MultiWiiIMU)
        self.core.state = self.state[:NM]

    @classmethod
    def over(cls, state):
        """The filter whose state is the array ``state`` as it is (e.g. the estimator's)."""
        self = cls.__new__(cls)
        self.state = state[:NMF]
        self.core = MultiWiiIMU.__new__(MultiWiiIMU)
        self.core.state = self.state[:NM]
        return self

    firmware_start = state_field(W_FIRMWARE_START, bool)
    gravity = state_field(W_GRAVITY)
    bx, by, bz = (state_field(W_BIAS + j) for j in range(3))
    initialized = state_field(W_INITIALIZED, bool)

    def reset(self, keep_bias=True):
        mwf_reset(self.state, bool(keep_bias))

    def set_bias(self, bx, by, bz):
        self.state[W_BIAS:W_BIAS + 3] = (float(bx), float(by), float(bz))

    @property
    def bias(self):
        return self.bx, self.by, self.bz

    def start(self, fx, fy, fz, dt=None):
        """Seed the firmware state with a resting accelerometer reading (m/s², FLU)."""
        mwf_start(self.state, float(fx), float(fy), float(fz))

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        mwf_update(self.state, float(wx), float(wy), float(wz), float(fx), float(fy), float(fz),
                   float(dt), bool(acc_ok))

    @property
    def acc_used(self):
        """The accelerometer entered the last update (the firmware's gate, and a reading)."""
        return self.core.acc_used

    @property
    def roll_pitch_yaw(self):
        """REP-103 ``(roll, pitch, yaw)`` in rad from the firmware's 0.1° and ° outputs."""
        return mwf_roll_pitch_yaw(self.state)

    @property
    def quaternion(self):
        return mwf_quaternion(self.state)
