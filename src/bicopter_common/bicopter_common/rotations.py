"""Rotation maths, the one implementation every package uses: quaternions, matrices, ZYX Euler.

Quaternions are ``(w, x, y, z)``, Hamilton, body→world (REP-103: body FLU, world ENU); angles are
REP-103 ``(roll, pitch, yaw)`` in rad with R = Rz(yaw)·Ry(pitch)·Rx(roll): positive roll lowers
the right side, positive pitch lowers the nose, positive yaw turns the nose left. Matrices are
row-major 9-tuples with v_world = R·v_body.

Every function is a kernel (:mod:`bicopter_common.jit`): plain Python on floats and tuples,
compiled with numba on its first call, callable from Python and from other kernels alike (the
plant, the estimator, the whole-loop kernel). Scalars and tuples, not arrays: on 3-vectors a numpy
call costs more than the arithmetic.
"""

import math

from .jit import kernel


@kernel
def quat_to_rpy(qw, qx, qy, qz):
    """``(roll, pitch, yaw)`` of a unit quaternion; pitch clamped into [−π/2, π/2] (at ±90° roll
    and yaw are not separable and the split follows the formula)."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qx * qz)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@kernel
def quat_from_rpy(roll, pitch, yaw):
    """Unit quaternion ``(w, x, y, z)`` of REP-103 ZYX angles (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)


@kernel
def quat_multiply(a, b):
    """Hamilton product ``a ⊗ b`` of two ``(w, x, y, z)`` tuples."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@kernel
def quat_conjugate(q):
    """Inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


@kernel
def quat_rotate(q, v):
    """The 3-vector ``v`` rotated by the unit quaternion ``q`` (``q v q*``)."""
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty,
            vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


@kernel
def quat_normalize(qw, qx, qy, qz):
    """q/|q| with the sign chosen so that w ≥ 0."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if qw < 0:
        n = -n
    return (qw / n, qx / n, qy / n, qz / n)


@kernel
def quat_tilt(qw, qx, qy, qz):
    """Angle (rad, 0…π) between body +z and world +z of a unit quaternion."""
    c = 1.0 - 2.0 * (qx * qx + qy * qy)
    return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))


@kernel
def quat_to_matrix(qw, qx, qy, qz):
    """Rotation matrix (row-major 9-tuple) of a unit quaternion body→world: v_world = R·v_body."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy))


@kernel
def rpy_to_matrix(roll, pitch, yaw):
    """Row-major 9-tuple of Rz(yaw)·Ry(pitch)·Rx(roll)."""
    qw, qx, qy, qz = quat_from_rpy(roll, pitch, yaw)
    return quat_to_matrix(qw, qx, qy, qz)


@kernel
def rotate(R, x, y, z):
    """R·v for a row-major 9-tuple R."""
    return (R[0] * x + R[1] * y + R[2] * z,
            R[3] * x + R[4] * y + R[5] * z,
            R[6] * x + R[7] * y + R[8] * z)


@kernel
def rotate_t(R, x, y, z):
    """Rᵀ·v (world → body for a body→world R)."""
    return (R[0] * x + R[3] * y + R[6] * z,
            R[1] * x + R[4] * y + R[7] * z,
            R[2] * x + R[5] * y + R[8] * z)
