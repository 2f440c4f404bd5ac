"""Rigid-body kinematics on scalars: vector products and the quaternion derivative.

Kernels (:mod:`bicopter_common.jit`): plain-Python functions on floats and tuples, compiled with
numba and called from the compiled plant (:mod:`.plant_kernel`) and from Python alike. Rotations
(quaternions, matrices, Euler angles) are :mod:`bicopter_common.rotations`'.
"""

from bicopter_common.jit import kernel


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
