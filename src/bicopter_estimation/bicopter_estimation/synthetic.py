"""Exact IMU readings of a prescribed attitude trajectory, for tests and quick experiments.

``imu_samples(attitude, seconds, dt, gyro_bias, gravity)`` yields ``(t, q, gyro, acc)``: the true
body→ENU quaternion at t, the body rate (rad/s, plus ``gyro_bias``) that carries q(t − dt) to
q(t) exactly, and the specific force of a body that only rotates (gravity reaction, m/s², FLU).
``attitude(t)`` returns ZYX ``(roll, pitch, yaw)`` in rad.
"""

import math

from bicopter_common.physics import PAPER_GRAVITY
from bicopter_common.rotations import quat_conjugate, quat_from_rpy, quat_multiply

from .quaternion import gravity as gravity_dir


def body_rate(q0, q1, dt):
    """Constant body rate (rad/s) turning ``q0`` into ``q1`` in ``dt`` (q1 = q0 ⊗ exp(ω dt/2))."""
    d = quat_multiply(quat_conjugate(q0), q1)
    if d[0] < 0.0:
        d = (-d[0], -d[1], -d[2], -d[3])
    s = math.sqrt(d[1] * d[1] + d[2] * d[2] + d[3] * d[3])
    if s < 1e-15:
        return 0.0, 0.0, 0.0
    angle = 2.0 * math.atan2(s, d[0])
    k = angle / (s * dt)
    return d[1] * k, d[2] * k, d[3] * k


def imu_samples(attitude, seconds, dt, gyro_bias=(0.0, 0.0, 0.0), gravity=PAPER_GRAVITY):
    """Yield ``(t, q, gyro, acc)`` every ``dt`` from ``dt`` to ``seconds`` (module docstring)."""
    q_prev = quat_from_rpy(*attitude(0.0))
    n = int(round(seconds / dt))
    for i in range(1, n + 1):
        t = i * dt
        q = quat_from_rpy(*attitude(t))
        w = body_rate(q_prev, q, dt)
        gyro = (w[0] + gyro_bias[0], w[1] + gyro_bias[1], w[2] + gyro_bias[2])
        gx, gy, gz = gravity_dir(q)
        yield t, q, gyro, (gx * gravity, gy * gravity, gz * gravity)
        q_prev = q
