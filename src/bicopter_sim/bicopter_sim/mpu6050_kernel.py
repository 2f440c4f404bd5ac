"""The MPU6050 model, compiled: mounting rotation, white noise, DLPF, bias, LSB, saturation.

Kernels (:mod:`.jit`) on the sensor's state array ``s`` (NS,) and parameter array ``q`` (NQ,) of
:mod:`.layout`; :class:`~bicopter_sim.mpu6050.Mpu6050` is their Python face and documents the
signal chain. Random numbers come in as standard normals ``noise`` with a read index.
"""

import math

import numpy as np

from bicopter_common.jit import kernel
from bicopter_common.rotations import rotate_t

from .layout import (Q_ACCEL_BANDWIDTH, Q_ACCEL_DENSITY, Q_ACCEL_LSB, Q_ACCEL_WALK,
                     Q_GYRO_BANDWIDTH, Q_GYRO_DENSITY, Q_GYRO_LSB, Q_GYRO_WALK, Q_MOUNT,
                     Q_QUANTIZE, S_ACCEL_BIAS, S_ACCEL_POLE, S_ACCEL_SIGMA, S_COEF_DT,
                     S_FILTER, S_GYRO_BIAS, S_GYRO_POLE, S_GYRO_SIGMA, S_SINCE_READ, S_STARTED)

POLE_FACTOR = 1.0 / math.sqrt(math.sqrt(2.0) - 1.0)  # two equal poles: −3 dB at f


@kernel
def pole(bandwidth_hz, dt):
    """Coefficient a of y ← a·y + (1 − a)·x for one of the two DLPF poles at step ``dt``."""
    return math.exp(-2.0 * math.pi * bandwidth_hz * POLE_FACTOR * dt)


@kernel
def _mount(q):
    return (q[Q_MOUNT], q[Q_MOUNT + 1], q[Q_MOUNT + 2], q[Q_MOUNT + 3], q[Q_MOUNT + 4],
            q[Q_MOUNT + 5], q[Q_MOUNT + 6], q[Q_MOUNT + 7], q[Q_MOUNT + 8])


@kernel
def update(s, q, f0, f1, f2, w0, w1, w2, dt, noise, i):
    """Feed one true sample (base_link: specific force m/s², rates rad/s) lasting ``dt`` s.
    Reads six standard normals from ``noise[i:]`` (none for the first sample or dt ≤ 0) and
    returns the next read index.

    The first sample initialises the filters as if the chip had been at that input for long.
    """
    R = _mount(q)
    fx, fy, fz = rotate_t(R, f0, f1, f2)
    wx, wy, wz = rotate_t(R, w0, w1, w2)
    if s[S_STARTED] == 0.0:
        s[0], s[1], s[2], s[3], s[4], s[5] = fx, fx, fy, fy, fz, fz
        s[6], s[7], s[8], s[9], s[10], s[11] = wx, wx, wy, wy, wz, wz
        s[S_STARTED] = 1.0
        return i
    if dt <= 0:
        return i
    if s[S_COEF_DT] != dt:
        s[S_COEF_DT] = dt
        s[S_ACCEL_POLE] = pole(q[Q_ACCEL_BANDWIDTH], dt)
        s[S_GYRO_POLE] = pole(q[Q_GYRO_BANDWIDTH], dt)
        s[S_ACCEL_SIGMA] = q[Q_ACCEL_DENSITY] * math.sqrt(0.5 / dt)
        s[S_GYRO_SIGMA] = q[Q_GYRO_DENSITY] * math.sqrt(0.5 / dt)
    aa, ag, sa, sg = s[S_ACCEL_POLE], s[S_GYRO_POLE], s[S_ACCEL_SIGMA], s[S_GYRO_SIGMA]
    f = (fx, fy, fz)
    w = (wx, wy, wz)
    for k in range(3):
        x = f[k] + sa * noise[i + k]
        j = S_FILTER + 2 * k
        s[j] = aa * s[j] + (1.0 - aa) * x
        s[j + 1] = aa * s[j + 1] + (1.0 - aa) * s[j]
        x = w[k] + sg * noise[i + 3 + k]
        j = S_FILTER + 6 + 2 * k
        s[j] = ag * s[j] + (1.0 - ag) * x
        s[j + 1] = ag * s[j + 1] + (1.0 - ag) * s[j]
    s[S_SINCE_READ] += dt
    return i + 6


@kernel
def register(value, lsb, quantize):
    """A value as the 16-bit register holds it (saturated at −32768…32767 LSB), back in SI;
    rounded half to even, as Python's ``round``."""
    if not quantize:
        top = 32767 * lsb
        return top if value > top else (-32768 * lsb if value < -top else value)
    n = np.rint(value / lsb)
    n = 32767.0 if n > 32767.0 else (-32768.0 if n < -32768.0 else n)
    return n * lsb


@kernel
def read(s, q, noise, i, out):
    """The chip's reading now into ``out`` (6: accel m/s², gyro rad/s, imu_link). Advances the
    bias random walk by the time since the last read with six normals from ``noise[i:]`` (none
    without a walk); returns the next read index."""
    t = s[S_SINCE_READ]
    s[S_SINCE_READ] = 0.0
    gw, aw = q[Q_GYRO_WALK], q[Q_ACCEL_WALK]
    if t > 0 and (gw > 0 or aw > 0):
        r = math.sqrt(t)
        for k in range(3):
            s[S_GYRO_BIAS + k] += gw * r * noise[i + k]
            s[S_ACCEL_BIAS + k] += aw * r * noise[i + 3 + k]
        i += 6
    quantize = q[Q_QUANTIZE] != 0.0
    for k in range(3):
        out[k] = register(s[S_FILTER + 2 * k + 1] + s[S_ACCEL_BIAS + k], q[Q_ACCEL_LSB],
                          quantize)
        out[3 + k] = register(s[S_FILTER + 7 + 2 * k] + s[S_GYRO_BIAS + k], q[Q_GYRO_LSB],
                              quantize)
    return i
