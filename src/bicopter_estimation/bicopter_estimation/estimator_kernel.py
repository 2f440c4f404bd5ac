"""The estimator core's per-sample work, compiled: stamps, input checks, calibration, the filter,
reliability (:class:`~.estimator.AttitudeEstimator` documents the rules; it is the Python face).

Kernels (:mod:`bicopter_common.jit`) on two state arrays, ``ei`` (NEI int64: the stamp clock and
the counters) and ``ef`` (NEF float64: settings, state, the last estimate and the filter's own
state at ``E_FILTER``). :func:`process` runs one sample for the compiled filters (complementary,
MultiWii, quaternion); a filter that cannot be compiled (VQF) runs between :func:`pre`,
:func:`account` and :func:`estimate` in Python, the same steps in the same order.
"""

import math

from bicopter_common.jit import kernel
from bicopter_common.physics import GRAVITY
from bicopter_common.rotations import quat_rotate

from . import complementary as cf
from . import multiwii as mw
from . import quaternion_filter as qf
from .input_checks import IMPLAUSIBLE, NOT_FINITE, OK, SATURATED, classify
from .stamp_clock import AHEAD, BACKWARDS, C_JUMP, C_LOST, NCF, NCI, REPEAT, RESYNC, clock_step

METHODS = ('complementary', 'multiwii', 'quaternion', 'vqf')
M_COMPLEMENTARY, M_MULTIWII, M_QUATERNION, M_VQF = range(4)
COUNTERS = ('samples', 'published', 'repeated', 'backwards', 'stamp_jumps', 'resyncs', 'lost',
            'gated', 'non_finite', 'gyro_implausible', 'acc_implausible', 'gyro_saturated',
            'acc_saturated', 'gyro_only', 'calibration_restarts')
(N_SAMPLES, N_PUBLISHED, N_REPEATED, N_BACKWARDS, N_STAMP_JUMPS, N_RESYNCS, N_LOST, N_GATED,
 N_NON_FINITE, N_GYRO_IMPLAUSIBLE, N_ACC_IMPLAUSIBLE, N_GYRO_SATURATED, N_ACC_SATURATED,
 N_GYRO_ONLY, N_CALIBRATION_RESTARTS) = range(len(COUNTERS))

# process() results
ST_OK, ST_REPEAT, ST_DROPPED = range(3)
# pre() actions
A_NONE, A_START, A_UPDATE = range(3)
# why the estimate is unreliable (recovery reasons first)
R_NONE, R_GYRO_NOT_FINITE, R_GYRO_BEYOND, R_GYRO_SATURATED, R_RESYNC, R_UNCERTAIN, R_CALIBRATING = \
    range(7)
# the parts of the tilt variance (O_PARTS), in this order
TILT_PARTS = ('floor', 'gyro_only', 'steps', 'disturbance', 'disagreement')
NTP = len(TILT_PARTS)

# -- ei: the clock, the counters, the resync jump behind a recovery ---------------------------
E_CLOCK = 0
E_COUNTS = NCI
E_RECOVERY_JUMP = E_COUNTS + len(COUNTERS)
NEI = E_RECOVERY_JUMP + 1

# -- ef: settings ----------------------------------------------------------------------------
(S_METHOD, S_ACC_FS, S_GYRO_FS, S_CAL_TIME, S_CAL_TOL, S_CAL_TIMEOUT, S_MAX_GAP, S_RECOVERY,
 S_STDDEV, S_TILT_DRIFT, S_YAW_DRIFT, S_MOUNTED, S_MAX_TILT) = range(13)
S_MOUNT = 13                # mounting quaternion (4)
S_FILTER = 17               # the filter's settings: the quaternion filter's ten, then cutoff_hz,
NFS = 12                    # euler_kinematics (complementary)
# -- ef: state ---------------------------------------------------------------------------------
E_CF = S_FILTER + NFS       # the clock's float state (NCF)
E_STARTED = E_CF + NCF      # a filter runs
E_CALIBRATED = E_STARTED + 1
E_CAL_FAILED = E_CALIBRATED + 1
E_BIAS = E_CAL_FAILED + 1   # calibrated gyro bias (3)
E_CAL_TIME = E_BIAS + 3
E_CAL_N = E_CAL_TIME + 1
E_CAL_GYRO = E_CAL_N + 1    # (3)
E_CAL_ACC = E_CAL_GYRO + 3  # (3)
E_CAL_TOTAL = E_CAL_ACC + 3
E_GYRO_ONLY = E_CAL_TOTAL + 1
E_HELD = E_GYRO_ONLY + 1
E_TAU_C = E_HELD + 1
E_K_C = E_TAU_C + 1
E_RECOVERY = E_K_C + 1
E_RECOVERY_REASON = E_RECOVERY + 1
E_SINCE_START = E_RECOVERY_REASON + 1
# the tilt variance's state (tilt_update): the last usable gyro reading (3, base_link), the
# step errors' modes (a; c real, imaginary), the innovation's running variance, the mean specific
# force in ENU (two first-order stages of 3) and its angle from up (2)
E_GYRO_PREV = E_SINCE_START + 1
E_STEP_A = E_GYRO_PREV + 3
E_STEP_CR = E_STEP_A + 1
E_STEP_CI = E_STEP_CR + 1
E_INNOV_VAR = E_STEP_CI + 1
E_INNOV_STAGE = E_INNOV_VAR + 1  # (3)
E_INNOV_MEAN = E_INNOV_STAGE + 3  # (3)
E_INNOV_DIS = E_INNOV_MEAN + 3  # (2)
E_TILT_PEAK = E_INNOV_DIS + 2  # largest roll/pitch stddev since the caller reset it (rad)
# -- ef: the last estimate ------------------------------------------------------------------
O_Q = E_TILT_PEAK + 1       # (4)
O_RATES = O_Q + 4           # (3)
O_ACC = O_RATES + 3         # (3)
O_COV = O_ACC + 3           # (9)
O_REASON = O_COV + 9
O_TILT = O_REASON + 1       # roll/pitch stddev (rad)
O_PARTS = O_TILT + 1        # its variance's parts (NTP, rad², TILT_PARTS)
O_GYRO_ONLY = O_PARTS + NTP  # the gyro-only time (s)
E_FILTER = O_GYRO_ONLY + 1  # the filter's state
NF = max(qf.NQF, cf.NCF, mw.NMF)
NEF = E_FILTER + NF


@kernel
def _recovery(ef, reason, recovery_time):
    ef[E_RECOVERY] = recovery_time
    ef[E_RECOVERY_REASON] = reason


@kernel
def _count_flags(ei, gyro_state, acc_state):
    c = E_COUNTS
    ei[c + N_GATED] += 1
    if gyro_state == NOT_FINITE or acc_state == NOT_FINITE:
        ei[c + N_NON_FINITE] += 1
    if gyro_state == IMPLAUSIBLE:
        ei[c + N_GYRO_IMPLAUSIBLE] += 1
    elif gyro_state == SATURATED:
        ei[c + N_GYRO_SATURATED] += 1
    if acc_state == IMPLAUSIBLE:
        ei[c + N_ACC_IMPLAUSIBLE] += 1
    elif acc_state == SATURATED:
        ei[c + N_ACC_SATURATED] += 1


@kernel
def pre(ei, ef, stamp_ns, wx, wy, wz, fx, fy, fz):
    """The stamp and the input checks of one raw sample (imu_link). Returns (status, action,
    dt, filter step, gyro and accelerometer in base_link (zero where unusable), acc_ok, gyro_ok,
    clean): ``action`` A_START (start the filter on the accelerometer given), A_UPDATE (update
    it over ``step``) or A_NONE; ``clean``: both readings passed unflagged."""
    c = E_COUNTS
    ei[c + N_SAMPLES] += 1
    code = clock_step(ei[E_CLOCK:E_CLOCK + NCI], ef[E_CF:E_CF + NCF], stamp_ns)
    z = 0.0
    if code == REPEAT:
        ei[c + N_REPEATED] += 1
        return ST_REPEAT, A_NONE, z, z, z, z, z, z, z, z, False, False, False
    if code == BACKWARDS or code == AHEAD:
        ei[c + (N_BACKWARDS if code == BACKWARDS else N_STAMP_JUMPS)] += 1
        return ST_DROPPED, A_NONE, z, z, z, z, z, z, z, z, False, False, False
    if code == RESYNC:
        ei[c + N_RESYNCS] += 1
        ei[E_RECOVERY_JUMP] = ei[E_CLOCK + C_JUMP]
        _recovery(ef, R_RESYNC, ef[S_RECOVERY])
    lost = ei[E_CLOCK + C_LOST]
    if lost:
        ei[c + N_LOST] += lost
    dt = ef[E_CF + NCF - 1]

    gyro_state = classify(wx, wy, wz, ef[S_GYRO_FS])
    acc_state = classify(fx, fy, fz, ef[S_ACC_FS])
    gyro_ok = gyro_state <= SATURATED
    acc_ok = acc_state <= SATURATED
    if gyro_state != OK or acc_state != OK:
        _count_flags(ei, gyro_state, acc_state)
    if not gyro_ok:
        wx = wy = wz = 0.0
        _recovery(ef, R_GYRO_NOT_FINITE if gyro_state == NOT_FINITE else R_GYRO_BEYOND,
                  ef[S_RECOVERY])
    elif gyro_state == SATURATED:
        _recovery(ef, R_GYRO_SATURATED, ef[S_RECOVERY])
    if not acc_ok:
        fx = fy = fz = 0.0
    if ef[S_MOUNTED] != 0.0:
        q = (ef[S_MOUNT], ef[S_MOUNT + 1], ef[S_MOUNT + 2], ef[S_MOUNT + 3])
        wx, wy, wz = quat_rotate(q, (wx, wy, wz))
        fx, fy, fz = quat_rotate(q, (fx, fy, fz))
    clean = gyro_state == OK and acc_state == OK

    action = A_NONE
    step = dt
    if ef[E_STARTED] == 0.0:
        action = A_START
    elif not gyro_ok:
        ef[E_HELD] += dt
    elif dt > 0.0:
        held = ef[E_HELD]
        if held > 0.0:  # bridge samples whose gyro was unusable, as after lost ones
            if held + dt <= ef[S_MAX_GAP]:
                step += held
            ef[E_HELD] = 0.0
        action = A_UPDATE
    return (ST_OK, action, dt, step, wx, wy, wz, fx, fy, fz, acc_ok, gyro_ok, clean)


@kernel
def correction_time(ef):
    """``(tau, k)`` of the filter of ``ef``: its accelerometer correction time constant (s), or,
    for MultiWii, its fixed weight per sample (2^−GYR_CMPF_FACTOR); the other one is 0."""
    m = ef[S_METHOD]
    if m == M_MULTIWII:
        return 0.0, 2.0 ** -ef[E_FILTER + mw.M_CMPF_FACTOR]
    if m == M_COMPLEMENTARY:
        return 1.0 / (2.0 * math.pi * ef[S_FILTER + 10]), 0.0
    return ef[S_FILTER], 0.0  # tau_acc (quaternion); vqf_tau_acc for VQF, set by the caller


@kernel
def filter_new(ef):
    """A new filter of ``ef``'s method in its state area, with the calibrated bias if any."""
    f = ef[E_FILTER:E_FILTER + NF]
    m = ef[S_METHOD]
    s = S_FILTER
    calibrated = ef[E_CALIBRATED] != 0.0
    bx, by, bz = ef[E_BIAS], ef[E_BIAS + 1], ef[E_BIAS + 2]
    if m == M_QUATERNION:
        qf.qf_init(f, ef[s], ef[s + 1], ef[s + 2], ef[s + 3], ef[s + 4], ef[s + 5], ef[s + 6],
                   ef[s + 7], ef[s + 8], ef[s + 9])
        if calibrated:
            qf.qf_set_bias(f, bx, by, bz)
    elif m == M_COMPLEMENTARY:
        f[:cf.NCF] = 0.0
        f[cf.C_CUTOFF] = ef[s + 10]
        f[cf.C_EULER] = ef[s + 11]
        if calibrated:
            f[cf.C_BIAS], f[cf.C_BIAS + 1], f[cf.C_BIAS + 2] = bx, by, bz
    elif m == M_MULTIWII:
        mw.mwf_init(f, False, mw.STANDARD_GRAVITY)
        if calibrated:
            f[mw.W_BIAS], f[mw.W_BIAS + 1], f[mw.W_BIAS + 2] = bx, by, bz


@kernel
def filter_start(ef, ax, ay, az):
    """Start the (new) compiled filter on the accelerometer reading (base_link)."""
    f = ef[E_FILTER:E_FILTER + NF]
    m = ef[S_METHOD]
    if m == M_QUATERNION:
        n = math.sqrt(ax * ax + ay * ay + az * az)
        if not n > 0.0 or not math.isfinite(n):  # from_gravity's refusal
            ax, ay, az = 0.0, 0.0, GRAVITY
        qf.qf_start(f, ax, ay, az)
    elif m == M_COMPLEMENTARY:
        cf.cf_start(f, ax, ay, az)
    elif m == M_MULTIWII:
        mw.mwf_start(f, ax, ay, az)


@kernel
def started(ef):
    """Bookkeeping after a filter (re)start: its correction time, the time since start."""
    ef[E_STARTED] = 1.0
    tau, k = correction_time(ef)
    ef[E_TAU_C], ef[E_K_C] = tau, k
    ef[E_SINCE_START] = 0.0
    for j in range(E_STEP_A, E_INNOV_DIS + 2):
        ef[j] = 0.0
    ef[E_INNOV_STAGE + 2] = ef[E_INNOV_MEAN + 2] = GRAVITY  # settled on a level estimate


@kernel
def filter_update(ef, wx, wy, wz, fx, fy, fz, dt, acc_ok):
    """One update of the compiled filter; whether its accelerometer correction was used."""
    f = ef[E_FILTER:E_FILTER + NF]
    m = ef[S_METHOD]
    if m == M_QUATERNION:
        qf.qf_update(f, wx, wy, wz, fx, fy, fz, dt, acc_ok)
        return f[qf.F_ACC_USED] != 0.0
    if m == M_COMPLEMENTARY:
        cf.cf_update(f, wx, wy, wz, fx, fy, fz, dt, acc_ok)
        return f[cf.C_ACC_USED] != 0.0
    mw.mwf_update(f, wx, wy, wz, fx, fy, fz, dt, acc_ok)
    return f[mw.M_ACC_USED] != 0.0


@kernel
def filter_output(ef):
    """(quaternion body→ENU, gyro bias) of the compiled filter."""
    f = ef[E_FILTER:E_FILTER + NF]
    m = ef[S_METHOD]
    if m == M_QUATERNION:
        return qf.qf_quaternion(f), (f[qf.F_BIAS], f[qf.F_BIAS + 1], f[qf.F_BIAS + 2])
    if m == M_COMPLEMENTARY:
        return cf.cf_quaternion(f), (f[cf.C_BIAS], f[cf.C_BIAS + 1], f[cf.C_BIAS + 2])
    return mw.mwf_quaternion(f), (f[mw.W_BIAS], f[mw.W_BIAS + 1], f[mw.W_BIAS + 2])


@kernel
def account(ei, ef, dt, used, wx, wy, wz, fx, fy, fz, clean):
    """Reliability and calibration after the filter step. Returns (calibrating, restart):
    ``restart`` asks for a new filter started on the mean accelerometer of the calibration
    (``ef[E_CAL_ACC:+3] / n``), the calibrated bias set."""
    if dt > 0.0:
        ef[E_RECOVERY] = max(0.0, ef[E_RECOVERY] - dt)
        g = ef[E_GYRO_ONLY]
        if used:
            k = ef[E_K_C]
            if k == 0.0:
                k = min(1.0, dt / ef[E_TAU_C])
            ef[E_GYRO_ONLY] = g - k * g
        else:
            ef[E_GYRO_ONLY] = g + dt
            ei[E_COUNTS + N_GYRO_ONLY] += 1
    ef[E_SINCE_START] += dt
    calibrating = (ef[E_CALIBRATED] == 0.0 and ef[E_CAL_FAILED] == 0.0
                   and ef[S_CAL_TIME] > 0.0)
    restart = False
    if calibrating:
        restart = _calibrate(ei, ef, dt, wx, wy, wz, fx, fy, fz, clean)
    return calibrating, restart


@kernel
def _calibrate(ei, ef, dt, wx, wy, wz, fx, fy, fz, clean):
    """Average the gyro over ``calibration_time`` of rest (AttitudeEstimator's rules); True when
    the average is done and the filter must restart with it."""
    ef[E_CAL_TOTAL] += dt
    if clean:
        n = ef[E_CAL_N]
        if n:
            tol = ef[S_CAL_TOL]
            g = E_CAL_GYRO
            if (abs(wx - ef[g] / n) > tol or abs(wy - ef[g + 1] / n) > tol
                    or abs(wz - ef[g + 2] / n) > tol):
                ei[E_COUNTS + N_CALIBRATION_RESTARTS] += 1
                ef[E_CAL_TIME] = ef[E_CAL_N] = 0.0
                for j in range(3):
                    ef[E_CAL_GYRO + j] = ef[E_CAL_ACC + j] = 0.0
        ef[E_CAL_N] += 1.0
        ef[E_CAL_TIME] += dt
        ef[E_CAL_GYRO] += wx
        ef[E_CAL_ACC] += fx
        ef[E_CAL_GYRO + 1] += wy
        ef[E_CAL_ACC + 1] += fy
        ef[E_CAL_GYRO + 2] += wz
        ef[E_CAL_ACC + 2] += fz
    n = ef[E_CAL_N]
    if n and ef[E_CAL_TIME] >= ef[S_CAL_TIME]:
        for j in range(3):
            ef[E_BIAS + j] = ef[E_CAL_GYRO + j] / n
        ef[E_CALIBRATED] = 1.0
        return True
    if ef[E_CAL_TOTAL] >= ef[S_CAL_TIMEOUT]:
        ef[E_CAL_FAILED] = 1.0
    return False


@kernel
def tilt_update(ef, q, step, used, gyro_ok, wx, wy, wz, fx, fy, fz):
    """Propagate the tilt error's variance parts over this sample (module docstring of
    :mod:`.estimator`: steps, disturbance, disagreement); ``q`` body→ENU after the update,
    ``step`` the integration step (s, 0 if the gyro was not integrated), ``used`` whether the
    accelerometer corrected the attitude, gyro (rad/s) and specific force (m/s²) in base_link."""
    d = 0.0
    period = ef[E_CF] * 1e-9
    if gyro_ok:
        if step > period:
            # the rate is held over the step beyond one period, while the truth moved from the
            # previous reading to this one: for any monotone course a rotation error between 0
            # and |ω − ω_prev| (step − period), RMS 1/√3 of it; about the vertical it leaves the
            # tilt alone
            ux, uy, uz = quat_rotate(q, (wx - ef[E_GYRO_PREV], wy - ef[E_GYRO_PREV + 1],
                                         wz - ef[E_GYRO_PREV + 2]))
            d = math.sqrt((ux * ux + uy * uy) / 3.0) * (step - period)
        ef[E_GYRO_PREV], ef[E_GYRO_PREV + 1], ef[E_GYRO_PREV + 2] = wx, wy, wz
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    corrected = used and step > 0.0 and 0.0 < n < math.inf
    k = ef[E_K_C]
    if corrected:
        # the innovation: the specific force in ENU under the estimate; its horizontal part
        # (relative to g: rad) is the disagreement of this sample
        ex, ey, ez = quat_rotate(q, (fx, fy, fz))
        h2 = (ex * ex + ey * ey) / (GRAVITY * GRAVITY)
        if k == 0.0:
            tau = ef[E_TAU_C]
            k = min(1.0, step / tau)
            # a step over lost samples weighs this reading as often as periods passed
            d += max(0.0, k - min(1.0, period / tau)) * math.sqrt(h2)
    d2 = d * d
    ef[E_STEP_A] += d2
    ef[E_STEP_CR] += d2
    if corrected:
        decay = math.exp(-2.0 * k)
        ef[E_STEP_A] *= decay
        m = ef[S_METHOD]
        if m == M_QUATERNION or m == M_VQF:
            c, s = decay * math.cos(2.0 * k), decay * math.sin(2.0 * k)
            cr, ci = ef[E_STEP_CR], ef[E_STEP_CI]
            ef[E_STEP_CR], ef[E_STEP_CI] = c * cr - s * ci, s * cr + c * ci
        ef[E_INNOV_VAR] += k * (0.5 * h2 - ef[E_INNOV_VAR])
        # the mean specific force over tau/2, averaged as a vector like the filter does (the
        # translation's share cancels), in two first-order stages of tau/4 (an oscillation's
        # share falls with the square of its frequency, as behind the filter's own low-pass)
        g = min(1.0, 4.0 * k)
        for j, v in ((0, ex), (1, ey), (2, ez)):
            ef[E_INNOV_STAGE + j] += g * (v - ef[E_INNOV_STAGE + j])
            ef[E_INNOV_MEAN + j] += g * (ef[E_INNOV_STAGE + j] - ef[E_INNOV_MEAN + j])
        # its angle from up, towards where it leans (an estimate upside down disagrees by π)
        mx, my, mz = ef[E_INNOV_MEAN], ef[E_INNOV_MEAN + 1], ef[E_INNOV_MEAN + 2]
        hm = math.sqrt(mx * mx + my * my)
        dx = dy = 0.0
        if hm > 0.0:
            angle = math.atan2(hm, mz)
            dx, dy = angle * mx / hm, angle * my / hm
        ef[E_INNOV_DIS], ef[E_INNOV_DIS + 1] = dx, dy


@kernel
def tilt_variance(ef):
    """Roll/pitch variance (rad²) now, its parts into ``ef[O_PARTS:]`` (TILT_PARTS)."""
    p = O_PARTS
    k_nominal = ef[E_K_C]
    if k_nominal == 0.0:
        k_nominal = min(1.0, ef[E_CF] * 1e-9 / ef[E_TAU_C])
    steps = ef[E_STEP_A]
    m = ef[S_METHOD]
    if m == M_QUATERNION or m == M_VQF:
        steps += ef[E_STEP_CI]
    dx, dy = ef[E_INNOV_DIS], ef[E_INNOV_DIS + 1]
    drift = ef[S_TILT_DRIFT] * ef[E_GYRO_ONLY]
    ef[p] = ef[S_STDDEV] * ef[S_STDDEV]
    ef[p + 1] = drift * drift
    ef[p + 2] = max(0.0, steps)
    ef[p + 3] = 0.5 * k_nominal * ef[E_INNOV_VAR]
    # a white disturbance of variance R leaves R k in the mean (per axis): beyond twice that,
    # the mean's disagreement is error
    ef[p + 4] = max(0.0, 0.5 * (dx * dx + dy * dy) - 2.0 * k_nominal * ef[E_INNOV_VAR])
    return ef[p] + ef[p + 1] + ef[p + 2] + ef[p + 3] + ef[p + 4]


@kernel
def estimate(ei, ef, q, bias, gyro_ok, wx, wy, wz, fx, fy, fz, calibrating, step, used):
    """The estimate of this sample into ``ef[O_*]``: quaternion ``q`` and bias of the filter,
    bias-corrected rates, specific force, covariance, reason (R_*; R_NONE = reliable).
    ``step``: the filter's integration step (s, 0 if it was not updated); ``used``: the
    accelerometer corrected it."""
    ef[O_Q], ef[O_Q + 1], ef[O_Q + 2], ef[O_Q + 3] = q
    if gyro_ok:
        ef[O_RATES], ef[O_RATES + 1], ef[O_RATES + 2] = wx - bias[0], wy - bias[1], wz - bias[2]
    else:
        ef[O_RATES] = ef[O_RATES + 1] = ef[O_RATES + 2] = 0.0
    ef[O_ACC], ef[O_ACC + 1], ef[O_ACC + 2] = fx, fy, fz
    tilt_update(ef, q, step, used, gyro_ok, wx, wy, wz, fx, fy, fz)
    tilt = math.sqrt(tilt_variance(ef))
    sd = ef[S_STDDEV]
    yaw = min(math.pi, sd + ef[S_YAW_DRIFT] * ef[E_SINCE_START])
    for j in range(9):
        ef[O_COV + j] = 0.0
    ef[O_COV] = ef[O_COV + 4] = tilt * tilt
    ef[O_COV + 8] = yaw * yaw
    ef[O_TILT] = tilt
    ef[E_TILT_PEAK] = max(ef[E_TILT_PEAK], tilt)
    ef[O_GYRO_ONLY] = ef[E_GYRO_ONLY]
    reason = R_NONE
    if ef[E_RECOVERY] > 0.0:
        reason = ef[E_RECOVERY_REASON]
    elif tilt > ef[S_MAX_TILT]:
        reason = R_UNCERTAIN
    if calibrating and ef[E_CALIBRATED] == 0.0:
        ef[O_COV] = ef[O_COV + 4] = 0.1 ** 2
        ef[O_COV + 8] = math.pi ** 2
        ef[O_TILT] = 0.1
        reason = R_CALIBRATING
    ef[O_REASON] = reason
    ei[E_COUNTS + N_PUBLISHED] += 1


@kernel
def process(ei, ef, stamp_ns, wx, wy, wz, fx, fy, fz):
    """One raw sample (imu_link; rad/s, m/s²) stamped ``stamp_ns`` through a compiled filter:
    ST_OK (the estimate is in ``ef[O_*]``), ST_REPEAT (the last one stands) or ST_DROPPED."""
    (status, action, dt, step, wx, wy, wz, fx, fy, fz, acc_ok, gyro_ok,
     clean) = pre(ei, ef, stamp_ns, wx, wy, wz, fx, fy, fz)
    if status != ST_OK:
        return status
    used = False
    if action == A_START:
        filter_new(ef)
        if acc_ok:
            filter_start(ef, fx, fy, fz)
        else:
            filter_start(ef, 0.0, 0.0, GRAVITY)
        started(ef)
    elif action == A_UPDATE:
        used = filter_update(ef, wx, wy, wz, fx, fy, fz, step, acc_ok)
    calibrating, restart = account(ei, ef, dt, used, wx, wy, wz, fx, fy, fz, clean)
    if restart:
        n = ef[E_CAL_N]
        filter_new(ef)
        filter_start(ef, ef[E_CAL_ACC] / n, ef[E_CAL_ACC + 1] / n, ef[E_CAL_ACC + 2] / n)
        started(ef)
    q, bias = filter_output(ef)
    estimate(ei, ef, q, bias, gyro_ok, wx, wy, wz, fx, fy, fz, calibrating,
             step if action == A_UPDATE else 0.0, used)
    return ST_OK
