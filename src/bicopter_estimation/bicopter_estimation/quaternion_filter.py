"""Our 6-D quaternion filter: gyro strapdown, slow accelerometer correction, gyro-bias estimation.

The structure follows the idea of VQF (Laidig & Seel, "VQF: Highly accurate IMU orientation
estimation with bias estimation and magnetic disturbance rejection", Information Fusion 2023),
written from scratch and reduced to what a scalar Python loop affords at > 50 000 samples/s:

1. **Strapdown.** The bias-corrected gyro is integrated exactly on the unit quaternion ``q_g``
   (body → an almost-inertial frame I that drifts only with the residual gyro bias).
2. **Accelerometer in I.** Each accelerometer sample is rotated into I with ``q_g`` and low-passed
   there by a second-order Butterworth filter with time constant ``tau_acc``. In I the gravity
   direction is constant, so the filter removes translational acceleration and vibration without
   lagging the rotation (filtering in the body frame would lag every turn).
3. **Inclination correction.** The filtered vector, rotated by the correction ``q_a`` (I → world
   E), should point to +z; ``q_a`` is turned each sample by the shortest rotation that makes it
   so. ``q_a`` only rotates about horizontal axes, so heading stays the gyro's. Output:
   ``q = q_a ⊗ q_g`` (body → ENU, heading-free start). No Euler angle appears inside, so ±90°
   pitch is an ordinary attitude.
4. **Disturbance rejection.** Vibration and translational acceleration are zero-mean in I over a
   few seconds, so the low-pass filter in I is the main defence. Optionally (``acc_reject`` > 0,
   m/s²) the first ``reject_max_t`` seconds of a stretch in which the magnitude differs from the
   running gravity magnitude by more than ``acc_reject`` are kept out of the low-pass filter:
   that cuts spikes (taps, bumps). It is off by default because selecting samples by magnitude
   biases the mean in I (docs/estimation.md has the numbers). Samples the caller marks unusable
   (``acc_ok=False``: not finite, beyond the sensor's range) are always kept out. A sample kept
   out means pure gyro propagation for that sample: no low-pass input, no correction, no bias
   update (never a repeated older sample, which would pull the mean towards it).
5. **Gyro bias.** *At rest* (gyro and accelerometer both within ``rest_th_gyr`` / ``rest_th_acc``
   of their own 0.5 s low-passes, the gyro low-pass below ``bias_clip``, for ``rest_min_t``):
   the bias follows the low-passed gyro with time constant ``tau_rest_bias``. *In motion*: the
   inclination correction rate is the horizontal part of the drift that the bias error causes,
   rotated into the world frame; mapping it back through the (equally low-passed) body→world
   rotation gives a bias error signal that is integrated with time constant
   ``tau_motion_bias``; while the bias is unknown (never set, no rest seen) the time constant
   starts at ``tau_motion_bias_min`` and grows by 0.25 s per second of motion up to it. The
   vertical (heading) component is unobservable without a magnetometer and is only learned at
   rest. The bias stays within ±``bias_clip`` of the value given to
   :meth:`QuaternionFilter.set_bias` (0 by default, or the start-up calibration).

Units: gyro rad/s, accelerometer m/s² (any consistent unit works for the direction, but the
rejection and rest thresholds are in m/s²), dt s. The filter is the kernels :func:`qf_update`,
:func:`qf_start`, … on one float64 state array of ``NQF`` entries (settings, coefficients and
state; offsets below), compiled (:mod:`bicopter_common.jit`) and called by the estimator's
kernel and the whole-loop kernel; :class:`QuaternionFilter` is their Python face.
"""

import math

import numpy as np

from bicopter_common.jit import kernel, state_field
from bicopter_common.physics import PAPER_GRAVITY

from .sample_period import NT, PeriodTracker, period_step
from .quaternion import from_gravity

_KNOWN = math.inf  # value of the motion-learning clock once the bias is known

# -- the state array: settings, coefficients, state ----------------------------------------------
(F_TAU_ACC, F_ACC_REJECT, F_REST_TH_GYR, F_REST_TH_ACC, F_REST_MIN_T, F_TAU_REST_BIAS,
 F_TAU_MOTION_BIAS, F_BIAS_CLIP, F_REJECT_MAX_T, F_TAU_MOTION_BIAS_MIN) = range(10)
F_LEARN_T = 10
F_DT = 11                 # the nominal period the coefficients are for
F_PERIOD = 12             # PeriodTracker state (NT)
F_B0 = F_PERIOD + NT      # b0, b1, b2, a1, a2, k_rest, k_rest_bias, k_motion, k_mag, k_rlp
F_B1, F_B2, F_A1, F_A2 = F_B0 + 1, F_B0 + 2, F_B0 + 3, F_B0 + 4
F_K_REST, F_K_REST_BIAS, F_K_MOTION, F_K_MAG, F_K_RLP = (F_B0 + 5, F_B0 + 6, F_B0 + 7,
                                                         F_B0 + 8, F_B0 + 9)
F_G = F_B0 + 10           # q_g (4)
F_A = F_G + 4             # q_a (4)
F_BIAS = F_A + 4          # b (3)
F_CENTRE = F_BIAS + 3     # c (3): centre of the bias band
F_S = F_CENTRE + 3        # low-pass state (6)
F_S_SET = F_S + 6         # 1.0 once the low-pass state is set
F_START_IN = F_S_SET + 1  # (3)
F_G_NORM = F_START_IN + 3
F_GL = F_G_NORM + 1       # gyro low-pass (3)
F_AL = F_GL + 3           # accelerometer low-pass (3)
F_REST_TIME = F_AL + 3
F_R = F_REST_TIME + 1     # low-passed rows 0, 1 of R (6)
F_INITIALIZED = F_R + 6
F_REJECTED = F_INITIALIZED + 1
F_REST = F_REJECTED + 1
F_DISTURBED_TIME = F_REST + 1
F_ACC_USED = F_DISTURBED_TIME + 1
NQF = F_ACC_USED + 1


@kernel
def butterworth2(tau, dt):
    """Second-order Butterworth low-pass coefficients ``(b0, b1, b2, a1, a2)`` for ``tau`` s.

    The cut-off is ``√2 / (2π τ)`` as in VQF, so that ``tau`` is comparable to a first-order time
    constant; ``tau <= 0`` gives a pass-through.
    """
    if tau <= 0.0:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    fc = math.sqrt(2.0) / (2.0 * math.pi * tau)
    c = math.tan(math.pi * min(fc * dt, 0.49))
    d = c * c + math.sqrt(2.0) * c + 1.0
    b0 = c * c / d
    return b0, 2.0 * b0, b0, 2.0 * (c * c - 1.0) / d, (1.0 - math.sqrt(2.0) * c + c * c) / d


@kernel
def qf_reset(f, keep_bias):
    """Forget the attitude (the next sample starts it again); keep the bias unless told."""
    f[F_G], f[F_G + 1], f[F_G + 2], f[F_G + 3] = 1.0, 0.0, 0.0, 0.0
    f[F_A], f[F_A + 1], f[F_A + 2], f[F_A + 3] = 1.0, 0.0, 0.0, 0.0
    if not keep_bias:
        for j in range(3):
            f[F_BIAS + j] = 0.0
            f[F_CENTRE + j] = 0.0
        f[F_LEARN_T] = 0.0
    f[F_S_SET] = 0.0
    for j in range(3):
        f[F_START_IN + j] = 0.0
        f[F_GL + j] = 0.0
        f[F_AL + j] = 0.0
    f[F_G_NORM] = PAPER_GRAVITY  # the simulator's g, where the learnt norm starts
    f[F_REST_TIME] = 0.0
    f[F_INITIALIZED] = 0.0
    f[F_REJECTED] = 0.0
    f[F_DISTURBED_TIME] = 0.0
    f[F_REST] = 0.0
    f[F_ACC_USED] = 0.0


@kernel
def qf_init(f, tau_acc, acc_reject, rest_th_gyr, rest_th_acc, rest_min_t, tau_rest_bias,
            tau_motion_bias, bias_clip, reject_max_t, tau_motion_bias_min):
    """A new filter in ``f`` (NQF,): the settings (s, rad/s, m/s²), bias 0 and unknown."""
    f[:] = 0.0
    f[F_TAU_ACC], f[F_ACC_REJECT], f[F_REST_TH_GYR] = tau_acc, acc_reject, rest_th_gyr
    f[F_REST_TH_ACC], f[F_REST_MIN_T], f[F_TAU_REST_BIAS] = rest_th_acc, rest_min_t, tau_rest_bias
    f[F_TAU_MOTION_BIAS], f[F_BIAS_CLIP], f[F_REJECT_MAX_T] = (tau_motion_bias, bias_clip,
                                                               reject_max_t)
    f[F_TAU_MOTION_BIAS_MIN] = tau_motion_bias_min
    qf_reset(f, True)


@kernel
def qf_set_bias(f, bx, by, bz):
    """Set the gyro bias (rad/s), e.g. from a start-up calibration.

    It also becomes the centre of the ±``bias_clip`` band the estimators stay in, so a large
    calibrated offset (an MPU6050 may have ±20 °/s) is not clipped away.
    """
    f[F_BIAS], f[F_BIAS + 1], f[F_BIAS + 2] = bx, by, bz
    f[F_CENTRE], f[F_CENTRE + 1], f[F_CENTRE + 2] = bx, by, bz
    f[F_LEARN_T] = _KNOWN  # bias known: learn at the slow rate


@kernel
def qf_quaternion(f):
    """Body→world ``(w, x, y, z)``: the correction ``q_a`` applied to the strapdown ``q_g``."""
    aw, ax, ay, az = f[F_A], f[F_A + 1], f[F_A + 2], f[F_A + 3]
    gw, gx, gy, gz = f[F_G], f[F_G + 1], f[F_G + 2], f[F_G + 3]
    return (aw * gw - ax * gx - ay * gy - az * gz,
            aw * gx + ax * gw + ay * gz - az * gy,
            aw * gy - ax * gz + ay * gw + az * gx,
            aw * gz + ax * gy - ay * gx + az * gw)


@kernel
def qf_coefficients(f, dt):
    """The coefficients for the nominal period ``dt`` (s) from the settings."""
    f[F_DT] = dt
    tau = f[F_TAU_ACC]
    f[F_B0], f[F_B1], f[F_B2], f[F_A1], f[F_A2] = butterworth2(tau, dt)
    f[F_K_REST] = min(1.0, dt / 0.5)
    t = f[F_TAU_REST_BIAS]
    f[F_K_REST_BIAS] = min(1.0, dt / t) if t > 0 else 0.0
    t = f[F_TAU_MOTION_BIAS]
    f[F_K_MOTION] = min(1.0, dt / t) if t > 0 else 0.0
    f[F_K_MAG] = min(1.0, dt / 10.0)
    f[F_K_RLP] = min(1.0, dt / tau) if tau > 0 else 1.0


@kernel
def qf_start(f, ax, ay, az):
    """Initial attitude from a resting accelerometer reading (any unit, not zero).

    ``qf_update`` calls this on its first sample; call it yourself to start from an averaged
    reading (e.g. after a start-up calibration). The low-pass filter starts settled on this
    reading, with the coefficients of the nominal period.
    """
    q = from_gravity(ax, ay, az)
    # q_g stays the gyro's (identity at start); the initial inclination goes into q_a.
    f[F_G], f[F_G + 1], f[F_G + 2], f[F_G + 3] = 1.0, 0.0, 0.0, 0.0
    f[F_A], f[F_A + 1], f[F_A + 2], f[F_A + 3] = q
    f[F_S_SET] = 0.0
    f[F_START_IN], f[F_START_IN + 1], f[F_START_IN + 2] = ax, ay, az
    f[F_AL], f[F_AL + 1], f[F_AL + 2] = ax, ay, az
    f[F_R], f[F_R + 1], f[F_R + 2], f[F_R + 3], f[F_R + 4], f[F_R + 5] = (1.0, 0.0, 0.0, 0.0,
                                                                         1.0, 0.0)
    f[F_INITIALIZED] = 1.0


@kernel
def qf_update(f, wx, wy, wz, fx, fy, fz, dt, acc_ok):
    """Fuse one sample: gyro ``w*`` (rad/s), accelerometer ``f*`` (m/s²), ``dt`` (s) > 0.

    ``acc_ok=False`` marks the accelerometer sample as unusable (not finite, beyond the
    sensor's range): pure gyro propagation, rest detection restarts. ``f[F_ACC_USED]`` tells
    whether this sample's accelerometer reading corrected the attitude. A gyro whose norm
    overflows (not a reading any sensor produces; the node's checks keep it out) is not
    integrated.

    The low-pass filter and the other gains run at the nominal period of the ``dt`` stream
    (:func:`~.period.period_step`); a step over k periods (lost samples) integrates the gyro over
    ``dt`` and feeds this sample to the low-pass filter k times (zero-order hold), so that it
    weighs as long as it lasted.
    """
    steps = 1
    if dt != f[F_DT]:
        tracker = f[F_PERIOD:F_PERIOD + NT]
        steps = period_step(tracker, dt)
        if tracker[0] != f[F_DT]:
            qf_coefficients(f, tracker[0])
    elif f[F_PERIOD + 2] != 0.0:
        f[F_PERIOD + 2] = 0.0  # a step of exactly the period ends a run of off-period steps
    if f[F_INITIALIZED] == 0.0:
        qf_start(f, fx, fy, fz)
    bx, by, bz = f[F_BIAS], f[F_BIAS + 1], f[F_BIAS + 2]

    # -- rest detection (body frame, first-order 0.5 s low-passes) ----------------------
    k = f[F_K_REST]
    glx = f[F_GL] + k * (wx - f[F_GL])
    gly = f[F_GL + 1] + k * (wy - f[F_GL + 1])
    glz = f[F_GL + 2] + k * (wz - f[F_GL + 2])
    alx, aly, alz = f[F_AL], f[F_AL + 1], f[F_AL + 2]
    if acc_ok:
        alx += k * (fx - alx)
        aly += k * (fy - aly)
        alz += k * (fz - alz)
    f[F_GL], f[F_GL + 1], f[F_GL + 2] = glx, gly, glz
    f[F_AL], f[F_AL + 1], f[F_AL + 2] = alx, aly, alz
    dx, dy, dz = wx - glx, wy - gly, wz - glz
    ex, ey, ez = fx - alx, fy - aly, fz - alz
    th_g = f[F_REST_TH_GYR]
    th_a = f[F_REST_TH_ACC]
    clip = f[F_BIAS_CLIP]
    ox, oy, oz = f[F_CENTRE], f[F_CENTRE + 1], f[F_CENTRE + 2]  # centre of the bias band
    ux, uy, uz = glx - ox, gly - oy, glz - oz
    if (acc_ok and dx * dx + dy * dy + dz * dz < th_g * th_g
            and ex * ex + ey * ey + ez * ez < th_a * th_a
            and ux * ux + uy * uy + uz * uz < clip * clip):
        f[F_REST_TIME] += dt
    else:
        f[F_REST_TIME] = 0.0
    rest = f[F_REST_TIME] >= f[F_REST_MIN_T]
    f[F_REST] = 1.0 if rest else 0.0
    if rest and f[F_K_REST_BIAS] > 0.0:
        f[F_LEARN_T] = _KNOWN
        k = f[F_K_REST_BIAS]
        bx += k * (glx - bx)
        by += k * (gly - by)
        bz += k * (glz - bz)

    # -- strapdown on the unit quaternion --------------------------------------------------
    ox, oy, oz = wx - bx, wy - by, wz - bz
    n = math.sqrt(ox * ox + oy * oy + oz * oz)
    gw, gx, gy, gz = f[F_G], f[F_G + 1], f[F_G + 2], f[F_G + 3]
    if 1e-12 < n < math.inf:
        half = 0.5 * n * dt
        s = math.sin(half) / n
        c = math.cos(half)
        ox *= s
        oy *= s
        oz *= s
        gw, gx, gy, gz = (gw * c - gx * ox - gy * oy - gz * oz,
                          gw * ox + gx * c + gy * oz - gz * oy,
                          gw * oy - gx * oz + gy * c + gz * ox,
                          gw * oz + gx * oy - gy * ox + gz * c)
        n = 1.0 / math.sqrt(gw * gw + gx * gx + gy * gy + gz * gz)
        gw *= n
        gx *= n
        gy *= n
        gz *= n
        f[F_G], f[F_G + 1], f[F_G + 2], f[F_G + 3] = gw, gx, gy, gz

    # -- accelerometer into I, with magnitude-based rejection ----------------------------
    mag = math.sqrt(fx * fx + fy * fy + fz * fz)
    rej = f[F_ACC_REJECT]
    if not acc_ok or (rej > 0.0 and abs(mag - f[F_G_NORM]) > rej):
        f[F_DISTURBED_TIME] += dt
    else:
        f[F_DISTURBED_TIME] = 0.0
    if not acc_ok or 0.0 < f[F_DISTURBED_TIME] <= f[F_REJECT_MAX_T]:
        f[F_REJECTED] += 1.0
        f[F_ACC_USED] = 0.0
        f[F_BIAS], f[F_BIAS + 1], f[F_BIAS + 2] = bx, by, bz
        return  # pure gyro propagation
    f[F_ACC_USED] = 1.0
    if rest:
        f[F_G_NORM] += f[F_K_MAG] * (mag - f[F_G_NORM])
    tx = 2.0 * (gy * fz - gz * fy)
    ty = 2.0 * (gz * fx - gx * fz)
    tz = 2.0 * (gx * fy - gy * fx)
    ix = fx + gw * tx + gy * tz - gz * ty
    iy = fy + gw * ty + gz * tx - gx * tz
    iz = fz + gw * tz + gx * ty - gy * tx

    # -- second-order Butterworth in I (direct form II transposed) --------------------------
    b0, b1, b2, a1, a2 = f[F_B0], f[F_B1], f[F_B2], f[F_A1], f[F_A2]
    S = F_S
    if f[F_S_SET] == 0.0:  # first sample: settled on the reading given to start()
        sx, sy, sz = f[F_START_IN], f[F_START_IN + 1], f[F_START_IN + 2]
        f[S] = (b1 - a1 + b2 - a2) * sx
        f[S + 1] = (b1 - a1 + b2 - a2) * sy
        f[S + 2] = (b1 - a1 + b2 - a2) * sz
        f[S + 3] = (b2 - a2) * sx
        f[S + 4] = (b2 - a2) * sy
        f[S + 5] = (b2 - a2) * sz
        f[F_S_SET] = 1.0
    lx = ly = lz = 0.0
    for _ in range(steps):
        lx = b0 * ix + f[S]
        ly = b0 * iy + f[S + 1]
        lz = b0 * iz + f[S + 2]
        f[S] = b1 * ix - a1 * lx + f[S + 3]
        f[S + 1] = b1 * iy - a1 * ly + f[S + 4]
        f[S + 2] = b1 * iz - a1 * lz + f[S + 5]
        f[S + 3] = b2 * ix - a2 * lx
        f[S + 4] = b2 * iy - a2 * ly
        f[S + 5] = b2 * iz - a2 * lz

    # -- into E with q_a, normalise, shortest correction to +z --------------------------
    aw, ax, ay, az = f[F_A], f[F_A + 1], f[F_A + 2], f[F_A + 3]
    tx = 2.0 * (ay * lz - az * ly)
    ty = 2.0 * (az * lx - ax * lz)
    tz = 2.0 * (ax * ly - ay * lx)
    ex = lx + aw * tx + ay * tz - az * ty
    ey = ly + aw * ty + az * tx - ax * tz
    ez = lz + aw * tz + ax * ty - ay * tx
    n = math.sqrt(ex * ex + ey * ey + ez * ez)
    if n > 0.0:
        ex /= n
        ey /= n
        ez /= n
        cw = math.sqrt(0.5 * (1.0 + ez)) if ez > -1.0 else 0.0
        if cw > 1e-6:
            cx = 0.5 * ey / cw
            cy = -0.5 * ex / cw
        else:
            cw, cx, cy = 0.0, 1.0, 0.0
        aw, ax, ay, az = (cw * aw - cx * ax - cy * ay,
                          cw * ax + cx * aw - cy * az,
                          cw * ay + cx * az + cy * aw,
                          cw * az - cx * ay + cy * ax)
        n = 1.0 / math.sqrt(aw * aw + ax * ax + ay * ay + az * az)
        aw *= n
        ax *= n
        ay *= n
        az *= n
        f[F_A], f[F_A + 1], f[F_A + 2], f[F_A + 3] = aw, ax, ay, az

        # -- bias in motion: world correction rate → body through the low-passed rotation --
        km = f[F_K_MOTION]
        if km > 0.0 and not rest:
            lt = f[F_LEARN_T]
            if lt < _KNOWN:
                # bias unknown: start fast, slow down by 0.25 s per second of motion
                tm = f[F_TAU_MOTION_BIAS_MIN] + 0.25 * lt
                if tm < f[F_TAU_MOTION_BIAS]:
                    km = dt / tm
                    f[F_LEARN_T] = lt + dt
                else:
                    f[F_LEARN_T] = _KNOWN
            # rows 0 and 1 of R(q_a ⊗ q_g), low-passed like the accelerometer (first order)
            qw = aw * gw - ax * gx - ay * gy - az * gz
            qx = aw * gx + ax * gw + ay * gz - az * gy
            qy = aw * gy - ax * gz + ay * gw + az * gx
            qz = aw * gz + ax * gy - ay * gx + az * gw
            R = F_R
            kr = f[F_K_RLP]
            f[R] += kr * (1.0 - 2.0 * (qy * qy + qz * qz) - f[R])
            f[R + 1] += kr * (2.0 * (qx * qy - qw * qz) - f[R + 1])
            f[R + 2] += kr * (2.0 * (qx * qz + qw * qy) - f[R + 2])
            f[R + 3] += kr * (2.0 * (qx * qy + qw * qz) - f[R + 3])
            f[R + 4] += kr * (1.0 - 2.0 * (qx * qx + qz * qz) - f[R + 4])
            f[R + 5] += kr * (2.0 * (qy * qz - qw * qx) - f[R + 5])
            # correction rate in E (rad/s): rotation about (cx, cy) by 2·|c| per dt
            k = km * 2.0 / dt
            ux, uy = k * cx, k * cy
            bx -= f[R] * ux + f[R + 3] * uy
            by -= f[R + 1] * ux + f[R + 4] * uy
            bz -= f[R + 2] * ux + f[R + 5] * uy
    ox, oy, oz = f[F_CENTRE], f[F_CENTRE + 1], f[F_CENTRE + 2]
    if bx > ox + clip:
        bx = ox + clip
    elif bx < ox - clip:
        bx = ox - clip
    if by > oy + clip:
        by = oy + clip
    elif by < oy - clip:
        by = oy - clip
    if bz > oz + clip:
        bz = oz + clip
    elif bz < oz - clip:
        bz = oz - clip
    f[F_BIAS], f[F_BIAS + 1], f[F_BIAS + 2] = bx, by, bz


_SETTINGS = ('tau_acc', 'acc_reject', 'rest_th_gyr', 'rest_th_acc', 'rest_min_t', 'tau_rest_bias',
             'tau_motion_bias', 'bias_clip', 'reject_max_t', 'tau_motion_bias_min')


class QuaternionFilter:
    """Bias-estimating 6-D attitude filter; see the module docstring for the method.

    Parameters (all keyword, seconds, rad/s or m/s²): ``tau_acc`` accelerometer time constant;
    ``acc_reject`` magnitude deviation above which a sample is skipped (0 = never);
    ``rest_th_gyr``, ``rest_th_acc``, ``rest_min_t`` rest detection; ``tau_rest_bias`` and
    ``tau_motion_bias`` bias time constants (0 switches that estimator off); ``bias_clip``
    largest bias allowed. ``state``: the kernels' array (NQF,), e.g. a view into the estimator's
    state; the attributes below read and write it. After changing a setting call
    :meth:`retune`.
    """

    __slots__ = ('state', '_period')

    def __init__(self, tau_acc=4.5, acc_reject=0.0, rest_th_gyr=math.radians(2.0),
                 rest_th_acc=0.5, rest_min_t=1.5, tau_rest_bias=1.0, tau_motion_bias=20.0,
                 bias_clip=math.radians(2.0), reject_max_t=0.05, tau_motion_bias_min=2.0,
                 state=None):
        self.state = np.zeros(NQF) if state is None else state
        qf_init(self.state, float(tau_acc), float(acc_reject), float(rest_th_gyr),
                float(rest_th_acc), float(rest_min_t), float(tau_rest_bias),
                float(tau_motion_bias), float(bias_clip), float(reject_max_t),
                float(tau_motion_bias_min))
        self._period = PeriodTracker(self.state[F_PERIOD:F_PERIOD + NT])

    @classmethod
    def over(cls, state):
        """The filter whose state is the array ``state`` as it is (e.g. the estimator's)."""
        self = cls.__new__(cls)
        self.state = state[:NQF]
        self._period = PeriodTracker(self.state[F_PERIOD:F_PERIOD + NT])
        return self

    tau_acc = state_field(F_TAU_ACC)
    acc_reject = state_field(F_ACC_REJECT)
    rest_th_gyr = state_field(F_REST_TH_GYR)
    rest_th_acc = state_field(F_REST_TH_ACC)
    rest_min_t = state_field(F_REST_MIN_T)
    tau_rest_bias = state_field(F_TAU_REST_BIAS)
    tau_motion_bias = state_field(F_TAU_MOTION_BIAS)
    bias_clip = state_field(F_BIAS_CLIP)
    reject_max_t = state_field(F_REJECT_MAX_T)
    tau_motion_bias_min = state_field(F_TAU_MOTION_BIAS_MIN)
    gw, gx, gy, gz = (state_field(F_G + j) for j in range(4))
    aw, ax, ay, az = (state_field(F_A + j) for j in range(4))
    bx, by, bz = (state_field(F_BIAS + j) for j in range(3))
    cx, cy, cz = (state_field(F_CENTRE + j) for j in range(3))
    rest_time = state_field(F_REST_TIME)
    initialized = state_field(F_INITIALIZED, bool)
    rejected = state_field(F_REJECTED, int)
    rest = state_field(F_REST, bool)
    disturbed_time = state_field(F_DISTURBED_TIME)
    acc_used = state_field(F_ACC_USED, bool)

    def reset(self, keep_bias=True):
        """Forget the attitude (the next sample starts it again); keep the bias unless told."""
        qf_reset(self.state, bool(keep_bias))

    def set_bias(self, bx, by, bz):
        """Set the gyro bias (rad/s), e.g. from a start-up calibration; it also becomes the
        centre of the ±``bias_clip`` band."""
        qf_set_bias(self.state, float(bx), float(by), float(bz))

    @property
    def bias(self):
        """Estimated gyro bias ``(bx, by, bz)``, rad/s, body frame."""
        return self.bx, self.by, self.bz

    @property
    def quaternion(self):
        """Body→world ``(w, x, y, z)``: the correction ``q_a`` applied to the strapdown ``q_g``."""
        return qf_quaternion(self.state)

    def retune(self):
        """Recompute the coefficients after a change of the time constants (state kept)."""
        if self.state[F_DT] > 0.0:
            qf_coefficients(self.state, float(self.state[F_DT]))

    def start(self, ax, ay, az, dt=None):
        """Initial attitude from a resting accelerometer reading (any unit; ``dt`` unused).
        Raises ``ValueError`` for a zero or non-finite vector."""
        from_gravity(float(ax), float(ay), float(az))  # the check, with its message
        qf_start(self.state, float(ax), float(ay), float(az))

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        """Fuse one sample (:func:`qf_update`): gyro rad/s, accelerometer m/s², ``dt`` s > 0."""
        qf_update(self.state, float(wx), float(wy), float(wz), float(fx), float(fy), float(fz),
                  float(dt), bool(acc_ok))
