"""Rigid-body kinematics on scalars: quaternions [w, x, y, z] body→world, rotations, products.

Kernels (:mod:`.jit`): plain-Python functions on floats and tuples, compiled with numba and called
from the compiled plant (:mod:`.plant_kernel`) and from Python alike. On 3-vectors a numpy call
costs more than the arithmetic it does, so these take and return scalars and tuples.
"""

import math

from bicopter_common.rotations import quat_from_rpy, quat_to_rpy

from .jit import kernel

#: ZYX Euler angles of a unit quaternion (``bicopter_common.rotations``), compiled.
quat_to_rpy_k = kernel(quat_to_rpy)
#: Unit quaternion of ZYX Euler angles (``bicopter_common.rotations``), compiled.
quat_from_rpy_k = kernel(quat_from_rpy)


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


@kernel
def cross(ax, ay, az, bx, by, bz):
    """a × b."""
    return (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)


@kernel
def quat_derivative(qw, qx, qy, qz, wx, wy, wz):
    """q̇ = ½·q ⊗ (0, ω) for body rates ω (rad/s)."""
    return (0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx))


@kernel
def quat_normalize(qw, qx, qy, qz):
    """q/|q| with the sign chosen so that w ≥ 0."""
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if qw < 0:
        n = -n
    return (qw / n, qx / n, qy / n, qz / n)


def rpy_to_matrix(roll, pitch, yaw):
    """Row-major 9-tuple of Rz(yaw)·Ry(pitch)·Rx(roll)."""
    return quat_to_matrix(*quat_from_rpy(roll, pitch, yaw))


__all__ = ['cross', 'quat_derivative', 'quat_from_rpy', 'quat_normalize', 'quat_to_matrix',
           'quat_to_rpy', 'rotate', 'rotate_t', 'rpy_to_matrix', 'quat_to_rpy_k',
           'quat_from_rpy_k']
