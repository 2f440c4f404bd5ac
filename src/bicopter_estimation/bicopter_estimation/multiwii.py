"""MultiWii 2.4's attitude estimate (``IMU.cpp``, ``getEstimatedAttitude``), in its integer units.

The paper's board runs MultiWii 2.4 (DESIGN.md); this is its gravity-vector complementary filter,
re-implemented from the published algorithm so that the virtual flight board can run the
firmware's loop on the board's own numbers:

- accelerometer low-passed per axis with factor 1/16 (``ACC_LPF_FACTOR 4``): ``smooth = lpf >> 4``
  then ``lpf += acc − smooth``;
- the 32-bit estimated gravity vector ``EstG`` (16.16 fixed point) is rotated by the gyro angle
  increments with the small-angle rotation ``rotateV32``;
- complementary step ``EstG += (smooth − EstG) << 6``, i.e. gyro weight 1 − 1/1024 per loop
  (``GYR_CMPF_FACTOR 10``), skipped while the squared magnitude of ``smooth`` is outside
  (0.85, 1.15)·1 g² (``accMag >> 8`` against ``0.85·ACC_1G²/256``; so |a| within ≈ 0.92–1.07 g);
- roll = ``_atan2(X, Z)``, pitch = ``_atan2(Y, √(X² + Z²))`` in 0.1° with MultiWii's ``_atan2``
  approximation and ``InvSqrt``; heading (°) from the magnetometer vector ``EstM``, which without
  a magnetometer (``MAG`` off) is only rotated by the gyro.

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

Not reproduced: AVR float32 rounding in ``_atan2``/``InvSqrt``/``scale`` (Python floats are
doubles; the integer parts are exact), and int32 overflow, which real values do not reach.

:class:`MultiWiiFilter` is the SI adapter with the same ``update`` signature as the other filters
(FLU rad/s and m/s² in, body→ENU quaternion out), used by the ``attitude_estimator`` node.
"""

import math
import struct

from .quaternion import from_euler_zyx

ACC_1G = 512
GYRO_LSB_PER_DPS = 16.4 / 4.0
GYRO_SCALE = 4.0 / 16.4 * math.pi / 180.0 / 1e6
ACC_LIMIT = 4096      # ±8 g at 512 LSB/g
GYRO_LIMIT = 8191     # ±2000 °/s: int16 raw >> 2
STANDARD_GRAVITY = 9.80665

_PACK_F = struct.Struct('<f')
_PACK_I = struct.Struct('<i')


def _int16(v):
    return ((v + 32768) & 0xFFFF) - 32768


def mw_atan2(y, x):
    """MultiWii's ``_atan2(int32 y, int32 x)``: angle in 0.1° (int16), max error ≈ 0.3°."""
    if x == 0 and y == 0:
        return 0
    c = abs(y) < abs(x)
    z = float(y) / x if c else float(x) / y
    a = int(2046.43 * (z / (3.5714 + z * z)))
    if c:
        if x < 0:
            a += -1800 if y < 0 else 1800
    else:
        a = 900 - a
        if y < 0:
            a -= 1800
    return a


def inv_sqrt(x):
    """MultiWii's ``InvSqrt`` (bit-trick 1/√x with one Newton step), on float32 bits."""
    if not x > 0.0:
        return 0.0
    i = _PACK_I.unpack(_PACK_F.pack(x))[0]
    i = 0x5f1ffff9 - (i >> 1)
    f = _PACK_F.unpack(_PACK_I.pack(i))[0]
    return f * (1.68191409 - 0.703952253 * x * f * f)


class MultiWiiIMU:
    """``getEstimatedAttitude()`` state and step, integer driver units (module docstring).

    ``update(acc, gyro, dt_us)`` takes two 3-sequences of ints in ``(ROLL, PITCH, YAW)`` order and
    returns ``(angle_roll, angle_pitch, heading)`` (0.1°, 0.1°, °). Attributes after a step:
    ``acc_smooth`` (low-passed accelerometer, 3 ints), ``est_g`` (32-bit gravity vector),
    ``acc_used`` (whether the complementary step ran), ``small_angles_25`` (tilt below 25°).
    """

    def __init__(self, acc_lpf_factor=4, gyr_cmpf_factor=10, acc_1g=ACC_1G,
                 gyro_scale=GYRO_SCALE):
        self.acc_lpf_factor = int(acc_lpf_factor)
        self.gyr_cmpf_factor = int(gyr_cmpf_factor)
        self.acc_1g = int(acc_1g)
        self.gyro_scale = float(gyro_scale)
        self._mag_lo = _int16(int(0.85 * acc_1g * acc_1g / 256))
        self._mag_hi = _int16(int(1.15 * acc_1g * acc_1g / 256))
        self._accz_25deg = int(acc_1g * 0.90631)  # ACCZ_25deg = ACC_1G · cos(25°)
        self.reset()

    def reset(self, acc=None):
        """Power-up state: ``EstG`` level and the accelerometer filter empty (as the firmware).

        With ``acc`` (a resting reading, driver units) the filter starts settled on it instead.
        """
        if acc is None:
            self.lpf_acc = [0, 0, 0]
            self.est_g = [0, 0, self.acc_1g << 16]
        else:
            self.lpf_acc = [int(a) << self.acc_lpf_factor for a in acc]
            self.est_g = [int(a) << 16 for a in acc]
        self.est_m = [0, 1 << 24, 0]
        self.acc_smooth = [0, 0, 0]
        self.acc_used = False
        self.small_angles_25 = False
        self.angle_roll = self.angle_pitch = 0
        self.heading = 0
        self._attitude()

    def _attitude(self):
        """Angles and heading of the current ``EstG``/``EstM`` (end of getEstimatedAttitude)."""
        g = self.est_g
        m = self.est_m
        gx, gy, gz = g[0] >> 16, g[1] >> 16, g[2] >> 16
        self.small_angles_25 = gz > self._accz_25deg
        sq_xz = gx * gx + gz * gz
        inv_g = inv_sqrt(float(sq_xz + gy * gy))
        self.angle_roll = mw_atan2(gx, gz)
        self.angle_pitch = mw_atan2(gy, int(inv_sqrt(float(sq_xz)) * sq_xz))
        mx, my, mz = m[0] >> 16, m[1] >> 16, m[2] >> 16
        heading = mw_atan2(mz * gx - mx * gz, int((my * sq_xz - (mx * gx + mz * gz) * gy) * inv_g))
        self.heading = int(heading / 10)  # C integer division truncates toward zero

    @staticmethod
    def _rotate(v, d):
        """``rotateV32``: small-angle rotation of a 16.16 vector by int16 angle increments."""
        x, y, z = v[0] >> 16, v[1] >> 16, v[2] >> 16
        v[2] -= d[0] * x + d[1] * y
        v[0] += d[0] * z - d[2] * y
        v[1] += d[1] * z + d[2] * x

    def update(self, acc, gyro, dt_us):
        """One loop of ``getEstimatedAttitude``; returns ``(roll 0.1°, pitch 0.1°, heading °)``."""
        scale = (int(dt_us) & 0xFFFF) * (self.gyro_scale * 65536.0)
        shift = self.acc_lpf_factor
        lpf = self.lpf_acc
        smooth = self.acc_smooth
        acc_mag = 0
        delta = [0, 0, 0]
        for axis in (0, 1, 2):
            s = _int16(lpf[axis] >> shift)
            smooth[axis] = s
            lpf[axis] += int(acc[axis]) - s
            acc_mag += s * s
            delta[axis] = _int16(int(int(gyro[axis]) * scale))
        g = self.est_g
        m = self.est_m
        self._rotate(g, delta)
        self._rotate(m, delta)
        mag = _int16(acc_mag >> 8)
        self.acc_used = self._mag_lo < mag < self._mag_hi
        if self.acc_used:
            k = 16 - self.gyr_cmpf_factor
            for axis in (0, 1, 2):
                g[axis] += (smooth[axis] - (g[axis] >> 16)) << k
        self._attitude()
        return self.angle_roll, self.angle_pitch, self.heading


def si_to_driver(wx, wy, wz, fx, fy, fz, gravity=STANDARD_GRAVITY):
    """FLU rad/s and m/s² → MultiWii ``(acc, gyro)`` int tuples, ``(ROLL, PITCH, YAW)`` order.

    Rounded to the driver's LSB and clipped to its range (±8 g, ±2000 °/s) as the sensor would.
    """
    ka = ACC_1G / gravity
    kg = GYRO_LSB_PER_DPS * 180.0 / math.pi

    def clip(v, lim):
        return lim if v > lim else (-lim if v < -lim else v)
    acc = (clip(round(fy * ka), ACC_LIMIT), clip(round(-fx * ka), ACC_LIMIT),
           clip(round(fz * ka), ACC_LIMIT))
    gyro = (clip(round(wx * kg), GYRO_LIMIT), clip(round(wy * kg), GYRO_LIMIT),
            clip(round(-wz * kg), GYRO_LIMIT))
    return acc, gyro


class MultiWiiFilter:
    """SI adapter around :class:`MultiWiiIMU` with the common filter interface.

    ``update(wx, wy, wz, fx, fy, fz, dt, acc_ok=True)``: FLU gyro (rad/s, the bias set with
    ``set_bias`` is subtracted as MultiWii subtracts its gyro calibration), accelerometer (m/s²),
    dt (s). ``acc_ok=False`` repeats the previous accelerometer reading. ``quaternion`` is the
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
        self._acc = (0, 0, ACC_1G)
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
        self._acc = acc
        self.initialized = True

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        if not self.initialized:
            self.start(fx, fy, fz)
        acc, gyro = si_to_driver(wx - self.bx, wy - self.by, wz - self.bz, fx, fy, fz,
                                 self.gravity)
        if acc_ok:
            self._acc = acc
        self.core.update(self._acc, gyro, round(dt * 1e6))

    @property
    def roll_pitch_yaw(self):
        """REP-103 ``(roll, pitch, yaw)`` in rad from the firmware's 0.1° and ° outputs."""
        c = self.core
        return (math.radians(c.angle_roll * 0.1), math.radians(c.angle_pitch * 0.1),
                -math.radians(c.heading))

    @property
    def quaternion(self):
        return from_euler_zyx(*self.roll_pitch_yaw)
