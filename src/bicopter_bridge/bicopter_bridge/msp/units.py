"""Board units ↔ SI and the board's axes ↔ REP-103 FLU, per dialect and firmware version.

MultiWii's board frame (after its ``ACC_ORIENTATION``/``GYRO_ORIENTATION``), read from its
estimator and mixers: angles and rates are positive for right side down (roll), nose down
(pitch) and clockwise seen from above (yaw, heading); the accelerometer's ROLL slot measures along
the left axis and its PITCH slot along the tail (``rotateV`` in ``IMU.cpp`` rotates the gravity
estimate that way), Z up, +1 g at rest. In FLU (x forward, y left, z up) that is:

- specific force ``f = (-acc[1], acc[0], acc[2]) / acc_per_g · g``
- rate ``ω = (gyro[0], gyro[1], -gyro[2]) / gyro_per_dps`` (°/s → rad/s)
- roll = +roll, pitch = +pitch (FLU roll lowers the right side, FLU pitch lowers the nose),
  yaw = −heading.

The same layout as ``bicopter_estimation.multiwii`` (whose ``si_to_driver`` is the inverse, used
by the virtual board). Betaflight inherited these layouts from MultiWii through Baseflight; its
scales differ (:func:`imu_scale`).
"""

from dataclasses import dataclass
import math

from .messages import BETAFLIGHT, MULTIWII

G = 9.80665
DEG = math.pi / 180.0

#: MultiWii MPU6050 driver: accelerometer at ±8 g, raw >> 3 → 512 per g.
MULTIWII_ACC_PER_G = 512.0
#: MultiWii MPU6050 driver: gyro at ±2000 °/s (16.4 LSB per °/s), raw >> 2 → 4.1 per °/s.
MULTIWII_GYRO_PER_DPS = 16.4 / 4.0
#: Betaflight reports gyro in °/s.
BETAFLIGHT_GYRO_PER_DPS = 1.0
#: Betaflight's accelerometer scale before 4.5 (API < 1.46): rescaled to 512 per g.
BETAFLIGHT_OLD_ACC_PER_G = 512.0
#: Betaflight 4.5 on (API ≥ 1.46): the sensor's native units, 2048 per g on the common ±16 g.
BETAFLIGHT_ACC_PER_G = 2048.0


@dataclass(frozen=True)
class ImuScale:
    """RAW_IMU scales: ``acc_per_g`` (units per g), ``gyro_per_dps`` (units per °/s)."""

    acc_per_g: float
    gyro_per_dps: float


def imu_scale(dialect, api_version=None, acc_per_g=0.0, gyro_per_dps=0.0):
    """The RAW_IMU scale for a board; nonzero ``acc_per_g``/``gyro_per_dps`` override.

    ``api_version`` = (major, minor) from API_VERSION (Betaflight only): from 1.46 (BF 4.5) the
    accelerometer is reported in the sensor's native units, assumed 2048 per g.
    """
    if dialect == MULTIWII:
        acc, gyro = MULTIWII_ACC_PER_G, MULTIWII_GYRO_PER_DPS
    elif dialect == BETAFLIGHT:
        new = api_version is None or tuple(api_version) >= (1, 46)
        acc = BETAFLIGHT_ACC_PER_G if new else BETAFLIGHT_OLD_ACC_PER_G
        gyro = BETAFLIGHT_GYRO_PER_DPS
    else:
        raise ValueError(f'unknown dialect {dialect!r}')
    return ImuScale(acc_per_g or acc, gyro_per_dps or gyro)


def imu_to_flu(raw, scale):
    """RAW_IMU → (specific force (m/s², FLU), angular rate (rad/s, FLU)), tuples of 3."""
    a = G / scale.acc_per_g
    w = DEG / scale.gyro_per_dps
    acc, gyro = raw.acc, raw.gyro
    return ((-acc[1] * a, acc[0] * a, acc[2] * a),
            (gyro[0] * w, gyro[1] * w, -gyro[2] * w))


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
