"""Board units ↔ SI and the board's axes ↔ REP-103 FLU, per dialect and firmware version.

**MultiWii 2.4.** Its board frame (after ``ACC_ORIENTATION``/``GYRO_ORIENTATION``), read from its
estimator and mixers: angles and rates are positive for right side down (roll), nose down
(pitch) and clockwise seen from above (yaw, heading); the accelerometer's ROLL slot measures along
the left axis and its PITCH slot along the tail (``rotateV`` in ``IMU.cpp`` rotates the gravity
estimate that way), Z up, +1 g at rest. In FLU (x forward, y left, z up) that is:

- specific force ``f = (-acc[1], acc[0], acc[2]) / acc_per_g · g``
- rate ``ω = (gyro[0], gyro[1], -gyro[2]) / gyro_per_dps`` (°/s → rad/s)

The same layout as ``bicopter_estimation.multiwii`` (whose ``si_to_driver`` is the inverse).
Scales: accelerometer 512 per g (MPU6050 at ±8 g, raw >> 3), gyro 4.1 per °/s (±2000 °/s,
raw >> 2).

**Betaflight.** MSP_RAW_IMU is already in Betaflight's body frame, x forward, y left, z up (its
sensor alignment is applied before MSP sees the values): the mapping is the identity, checked
against the 4.5.2 simulator capture in ``test/data/betaflight_4.5.2_sitl``. The gyro is in raw
counts (``gyroRateDps()`` is the filtered rate divided by the sensor scale, 2000/32768 °/s per
count for the ±2000 °/s sensors: 16.384 counts per °/s), the same from 4.0 on. The accelerometer
is in the sensor's native counts per g since 4.5 (API 1.46): 2048 (MPU6000/6500, ICM426xx,
BMI270, LSM6DSO), 4096 (BMI160, BMA280), 256 (the simulator's virtual sensor, ADXL345). 4.4 and
earlier divided by a "hack scale" to about 512 per g (``acc_1G`` 1024–4096 → 512; 256 and 512 →
256). The reply does not carry the scale: :func:`imu_scale` takes it from the parameter, from
BOARD_INFO (the simulator says ``SITL``), or assumes it and says so.

**ATTITUDE** (both): roll and pitch in 0.1° with FLU's signs (right side down, nose down
positive), heading in ° clockwise from north, so yaw = −heading.
"""

from dataclasses import dataclass
import math

from bicopter_common.board_units import (BETAFLIGHT, BETAFLIGHT_ACC_PER_G,
                                         BETAFLIGHT_GYRO_PER_DPS, BETAFLIGHT_OLD_ACC_PER_G,
                                         BETAFLIGHT_SITL_ACC_PER_G, MULTIWII, MULTIWII_ACC_1G,
                                         MULTIWII_GYRO_PER_DPS)
from bicopter_common.physics import GRAVITY

G = GRAVITY  # m/s² per g of the boards' accelerometer units
DEG = math.pi / 180.0

MULTIWII_ACC_PER_G = float(MULTIWII_ACC_1G)
#: Counts per g a Betaflight accelerometer may report (for the at-rest scale check).
KNOWN_ACC_PER_G = (256.0, 512.0, 1024.0, 2048.0, 4096.0, 8192.0)

MULTIWII_AXES = 'multiwii'
FLU_AXES = 'flu'


@dataclass(frozen=True)
class ImuScale:
    """RAW_IMU units: ``acc_per_g`` (counts per g), ``gyro_per_dps`` (counts per °/s), ``axes``
    (``'multiwii'`` or ``'flu'``), and ``source``: where the accelerometer scale came from
    (``parameter``, ``board``, ``firmware`` or ``assumed``) with a readable ``reason``."""

    acc_per_g: float
    gyro_per_dps: float
    axes: str = MULTIWII_AXES
    source: str = 'firmware'
    reason: str = ''


def imu_scale(dialect, api_version=None, acc_per_g=0.0, gyro_per_dps=0.0, board_id=None):
    """The RAW_IMU units of a board; nonzero ``acc_per_g``/``gyro_per_dps`` override.

    ``api_version`` = (major, minor) from API_VERSION and ``board_id`` = BOARD_INFO's identifier
    (Betaflight only).
    """
    if dialect == MULTIWII:
        acc, gyro, axes = MULTIWII_ACC_PER_G, MULTIWII_GYRO_PER_DPS, MULTIWII_AXES
        source, reason = 'firmware', 'MultiWii 2.4 MPU6050 driver: 512 per g'
    elif dialect == BETAFLIGHT:
        gyro, axes = BETAFLIGHT_GYRO_PER_DPS, FLU_AXES
        if api_version is not None and tuple(api_version) < (1, 46):
            acc, source = BETAFLIGHT_OLD_ACC_PER_G, 'firmware'
            reason = 'Betaflight before 4.5 scales RAW_IMU to about 512 per g'
        elif board_id == 'SITL':
            acc, source = BETAFLIGHT_SITL_ACC_PER_G, 'board'
            reason = 'BOARD_INFO says SITL: the simulator\'s virtual accelerometer, 256 per g'
        else:
            acc, source = BETAFLIGHT_ACC_PER_G, 'assumed'
            reason = ('assumed 2048 per g (Betaflight 4.5 reports the sensor\'s own counts; '
                      '2048 on MPU6000/6500, ICM426xx, BMI270, LSM6DSO; set acc_per_g '
                      'otherwise)')
    else:
        raise ValueError(f'unknown dialect {dialect!r}')
    if acc_per_g:
        acc, source, reason = acc_per_g, 'parameter', f'acc_per_g = {acc_per_g:g}'
    return ImuScale(acc, gyro_per_dps or gyro, axes, source, reason)


def imu_to_flu(raw, scale):
    """RAW_IMU → (specific force (m/s², FLU), angular rate (rad/s, FLU)), tuples of 3."""
    a = G / scale.acc_per_g
    w = DEG / scale.gyro_per_dps
    acc, gyro = raw.acc, raw.gyro
    if scale.axes == FLU_AXES:
        return (acc[0] * a, acc[1] * a, acc[2] * a), (gyro[0] * w, gyro[1] * w, gyro[2] * w)
    return ((-acc[1] * a, acc[0] * a, acc[2] * a),
            (gyro[0] * w, gyro[1] * w, -gyro[2] * w))


def flu_to_imu(acc, gyro, scale):
    """The inverse of :func:`imu_to_flu`: FLU m/s² and rad/s → RAW_IMU ``(acc, gyro)`` integer
    tuples (rounded, clipped to i16), for boards that are simulated."""
    ka = scale.acc_per_g / G
    kw = scale.gyro_per_dps / DEG

    def i16(v):
        return int(max(-32768, min(32767, round(v))))
    if scale.axes == FLU_AXES:
        a = (acc[0], acc[1], acc[2])
        w = (gyro[0], gyro[1], gyro[2])
    else:
        a = (acc[1], -acc[0], acc[2])
        w = (gyro[0], gyro[1], -gyro[2])
    return tuple(i16(v * ka) for v in a), tuple(i16(v * kw) for v in w)


def nearest_acc_scale(norm_counts):
    """The :data:`KNOWN_ACC_PER_G` closest (in ratio) to a measured ``norm_counts`` at rest."""
    if not norm_counts > 0:
        return None
    return min(KNOWN_ACC_PER_G, key=lambda k: abs(math.log(norm_counts / k)))


def attitude_to_flu(att):
    """ATTITUDE → (roll, pitch, yaw) in rad, FLU signs (yaw = −heading, wrapped to ±π)."""
    yaw = -att.heading * DEG
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    return (att.roll * 0.1 * DEG, att.pitch * 0.1 * DEG, yaw)


def battery_volts(analog, dialect):
    """Battery voltage (V) from ANALOG: Betaflight's 0.01 V field when present, else vbat/10."""
    if dialect == BETAFLIGHT and analog.voltage is not None:
        return analog.voltage * 0.01
    return analog.vbat * 0.1


def battery_amps(analog):
    """Current (A) from ANALOG's ``amperage`` (0.01 A)."""
    return analog.amperage * 0.01


class AccRestCheck:
    """Does the accelerometer scale fit? At rest |a| must be g: a wrong counts-per-g shows as a
    constant factor (1.23 m/s² at rest is a 256-per-g sensor read as 2048).

    Samples count while the board is disarmed and the gyro reads below ``still`` rad/s; the
    verdict needs ``window`` of them (their median |a|). ``tolerance``: m/s² around g.
    """

    def __init__(self, window=50, still=math.radians(3.0), tolerance=0.5):
        self.window = window
        self.still = still
        self.tolerance = tolerance
        self._norms = []

    def reset(self):
        self._norms = []

    def add(self, acc, gyro, armed):
        """One sample: FLU ``acc`` (m/s²), ``gyro`` (rad/s); ``armed``: the board's state."""
        if armed or math.hypot(*gyro) > self.still:
            return
        self._norms.append(math.hypot(*acc))
        del self._norms[:-self.window]

    def median(self):
        """Median |a| at rest (m/s²), None until ``window`` samples."""
        if len(self._norms) < self.window:
            return None
        return sorted(self._norms)[len(self._norms) // 2]

    def verdict(self, scale):
        """``(ok, text)``: ok None until judged; the text names the likely scale when wrong."""
        med = self.median()
        if med is None:
            return None, 'not judged yet (needs the board at rest)'
        if abs(med - G) <= self.tolerance:
            return True, f'|a| at rest {med:.2f} m/s² with {scale.acc_per_g:g} per g'
        likely = nearest_acc_scale(med / G * scale.acc_per_g)
        return False, (f'|a| at rest is {med:.2f} m/s², not {G:.2f} ± {self.tolerance:g}: the '
                       f'accelerometer scale {scale.acc_per_g:g} per g ({scale.source}) is wrong; '
                       f'the board looks like {likely:g} per g (set acc_per_g)')
