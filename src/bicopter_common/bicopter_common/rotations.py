"""ZYX Euler angles ↔ unit quaternion, the one implementation the simulator and estimator share.

Quaternions are ``(w, x, y, z)``, Hamilton, body→world (REP-103: body FLU, world ENU); angles are
REP-103 ``(roll, pitch, yaw)`` in rad with R = Rz(yaw)·Ry(pitch)·Rx(roll). Plain ``math``: these
run per sample, where numpy's per-call overhead on 3-vectors costs more than the arithmetic.
"""

import math


def quat_to_rpy(qw, qx, qy, qz):
    """``(roll, pitch, yaw)`` of a unit quaternion; pitch clamped into [−π/2, π/2] (at ±90° roll
    and yaw are not separable and the split follows the formula)."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qx * qz)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quat_from_rpy(roll, pitch, yaw):
    """Unit quaternion ``(w, x, y, z)`` of REP-103 ZYX angles (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy)
