"""Attitude from gravity: the correct forms of ``eq2w20``–``eq2w22`` and the DMP library's angles.

Quaternions are tuples ``(w, x, y, z)``, Hamilton convention, rotating body-frame vectors into the
world frame (REP-103: body ``base_link`` FLU, world ENU). The general rotation maths — products,
conjugates, vector rotation, ZYX Euler angles (``eq2w22`` corrected: REP-103 ``(roll, pitch,
yaw)``, what the ``attitude`` topic carries) — is :mod:`bicopter_common.rotations`'. These are
kernels (:mod:`bicopter_common.jit`), callable from Python and from the filters' kernels.

- :func:`yaw_pitch_roll` is the MPU6050 DMP library's ``dmpGetYawPitchRoll`` (yaw sign made
  consistent): aircraft signs (yaw right positive, pitch nose up positive, roll right side down
  positive), pitch from the gravity vector so it stays defined through ±90°.
"""

import math

from bicopter_common.jit import kernel


@kernel
def normalize(q):
    """``q / |q|``; the identity for a zero or non-finite quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not n > 0.0 or not math.isfinite(n):
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@kernel
def gravity(q):
    """World up (+z) expressed in the body frame, unit length: what a resting accelerometer reads.

    The DMP library's ``dmpGetGravity``, i.e. ``eq2w20`` corrected (``+q_y q_z`` in g_y and the
    missing ``−q_y²`` in g_z).
    """
    w, x, y, z = q
    return (2.0 * (x * z - w * y),
            2.0 * (w * x + y * z),
            w * w - x * x - y * y + z * z)


@kernel
def yaw_pitch_roll(q):
    """``(yaw, pitch, roll)`` in rad with aircraft signs: the DMP library's ``dmpGetYawPitchRoll``.

    ``eq2w21`` corrected: pitch is ``atan2(g_x, √(g_y² + g_z²))`` (there is no ``g_w``), roll
    ``atan2(g_y, g_z)``, and when the body is upside down (g_z < 0) pitch is continued past ±90°
    as the library does. Yaw: the library's ``atan2(2q_xq_y − 2q_wq_z, 2q_w² + 2q_x² − 1)`` is the
    yaw of the *conjugate* quaternion, inconsistent with its own gravity formula (it agrees only
    when q_x q_y = 0); with one convention throughout the numerator is ``−2(q_xq_y + q_wq_z)``.
    For an upright body this gives exactly ``(−yaw, −pitch, roll)`` of
    :func:`bicopter_common.rotations.quat_to_rpy`.
    """
    w, x, y, z = q
    gx, gy, gz = gravity(q)
    yaw = math.atan2(-2.0 * (x * y + w * z), 2.0 * (w * w + x * x) - 1.0)
    pitch = math.atan2(gx, math.sqrt(gy * gy + gz * gz))
    roll = math.atan2(gy, gz)
    if gz < 0.0:
        pitch = (math.pi - pitch) if pitch > 0.0 else (-math.pi - pitch)
    return yaw, pitch, roll


@kernel
def from_gravity(ax, ay, az):
    """The heading-free body→world quaternion whose :func:`gravity` is the direction of ``a``.

    ``a`` is an accelerometer reading (any unit) at rest: it points to world up in the body frame.
    The result has zero yaw in the sense of the shortest rotation taking body ``a`` to world +z.
    Raises ``ValueError`` for a zero or non-finite vector.
    """
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError('accelerometer vector is zero or not finite')
    ax, ay, az = ax / n, ay / n, az / n
    # Shortest rotation taking body vector a onto world +z: axis a × ez, angle acos(az).
    w = math.sqrt(max(0.0, 0.5 * (1.0 + az)))
    if w > 1e-6:
        return normalize((w, 0.5 * ay / w, -0.5 * ax / w, 0.0))
    return (0.0, 1.0, 0.0, 0.0)


@kernel
def inclination_angle(q_a, q_b):
    """Angle (rad) between the body-frame gravity directions of two body→world quaternions.

    Heading-free: it is the inclination error BROAD's authors use.
    """
    ax, ay, az = gravity(q_a)
    bx, by, bz = gravity(q_b)
    c = (ax * bx + ay * by + az * bz) / math.sqrt(
        (ax * ax + ay * ay + az * az) * (bx * bx + by * by + bz * bz))
    return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))
