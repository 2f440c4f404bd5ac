"""The paper's test-bed rig: translation locked, rotation about a pivot within limits, friction.

The body turns about a fixed pivot at ``rig_pivot`` (body frame, m, relative to the CoG; e.g.
(0, 0, 0.03) is a pivot 3 cm above the CoG, which makes the vehicle hang below it like a
pendulum). Equations of rotation about a fixed point: I_p·ω̇ = τ_p − ω × (I_p·ω + h_rotors), with
I_p the inertia about the pivot (parallel-axis theorem) and τ_p the moments of all forces
(including gravity at the CoG) about the pivot.
"""

import math

from bicopter_common.jit import kernel
from bicopter_common.rotations import quat_to_rpy

from .layout import (P_RIG_COULOMB, P_RIG_LIMITS, P_RIG_NEAR_COS, P_RIG_STOP_C, P_RIG_STOP_K,
                     P_RIG_VISCOUS)


def near_stop_cosine(rig_limits):
    """cos(tilt) below which an end stop may touch: cos(min(roll limit, pitch limit, π))."""
    return math.cos(min(rig_limits[0], rig_limits[1], math.pi))


def inertia_matrix(params, pivot=(0.0, 0.0, 0.0)):
    """Row-major 3×3 inertia (kg·m²) about ``pivot`` (body, m): I_cg + m(|d|²E − d dᵀ)."""
    ixx, iyy, izz = params.inertia
    m = params.mass
    dx, dy, dz = pivot
    d2 = dx * dx + dy * dy + dz * dz
    return (ixx + m * (d2 - dx * dx), -m * dx * dy, -m * dx * dz,
            -m * dy * dx, iyy + m * (d2 - dy * dy), -m * dy * dz,
            -m * dz * dx, -m * dz * dy, izz + m * (d2 - dz * dz))


def invert3(M):
    """Inverse of a row-major 3×3 matrix."""
    a, b, c, d, e, f, g, h, i = M
    A, B, C = e * i - f * h, -(d * i - f * g), d * h - e * g
    det = a * A + b * B + c * C
    if det == 0:
        raise ValueError('singular inertia')
    return (A / det, -(b * i - c * h) / det, (b * f - c * e) / det,
            B / det, (a * i - c * g) / det, -(a * f - c * d) / det,
            C / det, -(a * h - b * g) / det, (a * e - b * d) / det)


COULOMB_SMOOTHING = 0.05  # rad/s: Coulomb friction is τ_c·tanh(ω/this), smooth for RK4


@kernel
def rig_torque(p, qw, qx, qy, qz, wx, wy, wz):
    """Friction and end-stop torques (body, N·m) of the rig at attitude q, rates ω (rad/s);
    ``p`` the plant's parameter array (:mod:`.layout`).

    End stops act on the ZYX Euler angles (roll, pitch, yaw) beyond ``rig_limits`` as a spring-
    damper about the matching body axis (a small-angle mapping, good within the rig's ±30°).
    """
    cv, cc, lim = P_RIG_VISCOUS, P_RIG_COULOMB, P_RIG_LIMITS
    t0 = -p[cv] * wx - p[cc] * math.tanh(wx / COULOMB_SMOOTHING)
    t1 = -p[cv + 1] * wy - p[cc + 1] * math.tanh(wy / COULOMB_SMOOTHING)
    t2 = -p[cv + 2] * wz - p[cc + 2] * math.tanh(wz / COULOMB_SMOOTHING)
    # cos(tilt) = cos(roll)·cos(pitch): below the smaller roll/pitch limit no stop can touch
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
    near = cos_tilt < p[P_RIG_NEAR_COS]  # math.cos(min(p[lim], p[lim + 1], math.pi))
    if near or math.isfinite(p[lim + 2]):
        k, c = p[P_RIG_STOP_K], p[P_RIG_STOP_C]
        a0, a1, a2 = quat_to_rpy(qw, qx, qy, qz)
        t0 -= _stop(a0, p[lim], wx, k, c)
        t1 -= _stop(a1, p[lim + 1], wy, k, c)
        t2 -= _stop(a2, p[lim + 2], wz, k, c)
    return t0, t1, t2


@kernel
def _stop(a, limit, w, k, c):
    """End-stop torque magnitude of angle ``a`` beyond ±``limit`` (0 within)."""
    if a > limit:
        return k * (a - limit) + c * w
    if a < -limit:
        return k * (a + limit) + c * w
    return 0.0
