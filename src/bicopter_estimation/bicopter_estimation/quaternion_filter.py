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
rejection and rest thresholds are in m/s²), dt s. ``update`` takes six floats, not arrays; the
state is the scalar attributes listed in ``__slots__`` (plus the six-float lists ``_s``, ``_r``).
"""

import math

from .period import PeriodTracker
from .quaternion import from_gravity

_KNOWN = math.inf  # value of the motion-learning clock once the bias is known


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


class QuaternionFilter:
    """Bias-estimating 6-D attitude filter; see the module docstring for the method.

    Parameters (all keyword, seconds, rad/s or m/s²): ``tau_acc`` accelerometer time constant;
    ``acc_reject`` magnitude deviation above which a sample is skipped (0 = never);
    ``rest_th_gyr``, ``rest_th_acc``, ``rest_min_t`` rest detection; ``tau_rest_bias`` and
    ``tau_motion_bias`` bias time constants (0 switches that estimator off); ``bias_clip``
    largest bias allowed.
    """

    __slots__ = (
        'tau_acc', 'acc_reject', 'rest_th_gyr', 'rest_th_acc', 'rest_min_t', 'tau_rest_bias',
        'tau_motion_bias', 'bias_clip', 'tau_motion_bias_min', '_learn_t',
        '_dt', '_period', '_b0', '_b1', '_b2', '_a1', '_a2', '_k_rest', '_k_rest_bias', '_k_motion',
        '_k_mag', '_k_rlp',
        'gw', 'gx', 'gy', 'gz', 'aw', 'ax', 'ay', 'az',
        'bx', 'by', 'bz', 'cx', 'cy', 'cz',
        '_s', '_start_in', '_g_norm', 'acc_used',
        '_glx', '_gly', '_glz', '_alx', '_aly', '_alz', 'rest_time',
        '_r', 'initialized', 'rejected', 'rest', 'reject_max_t', 'disturbed_time',
    )

    def __init__(self, tau_acc=4.5, acc_reject=0.0, rest_th_gyr=math.radians(2.0),
                 rest_th_acc=0.5, rest_min_t=1.5, tau_rest_bias=1.0, tau_motion_bias=20.0,
                 bias_clip=math.radians(2.0), reject_max_t=0.05, tau_motion_bias_min=2.0):
        self.tau_acc = float(tau_acc)
        self.acc_reject = float(acc_reject)
        self.rest_th_gyr = float(rest_th_gyr)
        self.rest_th_acc = float(rest_th_acc)
        self.rest_min_t = float(rest_min_t)
        self.tau_rest_bias = float(tau_rest_bias)
        self.tau_motion_bias = float(tau_motion_bias)
        self.tau_motion_bias_min = float(tau_motion_bias_min)
        self._learn_t = 0.0  # bias unknown: motion bias estimation starts fast
        self.bias_clip = float(bias_clip)
        self.reject_max_t = float(reject_max_t)
        self._dt = 0.0  # the nominal period the coefficients are for
        self._period = PeriodTracker()
        self.bx = self.by = self.bz = 0.0
        self.cx = self.cy = self.cz = 0.0
        self.reset()

    # -- state -----------------------------------------------------------------------------

    def reset(self, keep_bias=True):
        """Forget the attitude (the next sample starts it again); keep the bias unless told."""
        self.gw, self.gx, self.gy, self.gz = 1.0, 0.0, 0.0, 0.0
        self.aw, self.ax, self.ay, self.az = 1.0, 0.0, 0.0, 0.0
        if not keep_bias:
            self.bx = self.by = self.bz = 0.0
            self.cx = self.cy = self.cz = 0.0
            self._learn_t = 0.0
        self._s = None
        self._start_in = (0.0, 0.0, 0.0)
        self._g_norm = 9.81
        self._glx = self._gly = self._glz = 0.0
        self._alx = self._aly = self._alz = 0.0
        self.rest_time = 0.0
        self._r = None
        self.initialized = False
        self.rejected = 0
        self.disturbed_time = 0.0
        self.rest = False
        self.acc_used = False

    def set_bias(self, bx, by, bz):
        """Set the gyro bias (rad/s), e.g. from a start-up calibration.

        It also becomes the centre of the ±``bias_clip`` band the estimators stay in, so a large
        calibrated offset (an MPU6050 may have ±20 °/s) is not clipped away.
        """
        self.bx, self.by, self.bz = float(bx), float(by), float(bz)
        self.cx, self.cy, self.cz = self.bx, self.by, self.bz
        self._learn_t = _KNOWN  # bias known: learn at the slow rate

    @property
    def bias(self):
        """Estimated gyro bias ``(bx, by, bz)``, rad/s, body frame."""
        return self.bx, self.by, self.bz

    @property
    def quaternion(self):
        """Body→world ``(w, x, y, z)``: the correction ``q_a`` applied to the strapdown ``q_g``."""
        aw, ax, ay, az = self.aw, self.ax, self.ay, self.az
        gw, gx, gy, gz = self.gw, self.gx, self.gy, self.gz
        return (aw * gw - ax * gx - ay * gy - az * gz,
                aw * gx + ax * gw + ay * gz - az * gy,
                aw * gy - ax * gz + ay * gw + az * gx,
                aw * gz + ax * gy - ay * gx + az * gw)

    def retune(self):
        """Recompute the coefficients after a change of the time constants (state kept)."""
        if self._dt > 0.0:
            self._coefficients(self._dt)

    def _coefficients(self, dt):
        self._dt = dt
        self._b0, self._b1, self._b2, self._a1, self._a2 = butterworth2(self.tau_acc, dt)
        self._k_rest = min(1.0, dt / 0.5)
        self._k_rest_bias = min(1.0, dt / self.tau_rest_bias) if self.tau_rest_bias > 0 else 0.0
        self._k_motion = (min(1.0, dt / self.tau_motion_bias)
                          if self.tau_motion_bias > 0 else 0.0)
        self._k_mag = min(1.0, dt / 10.0)
        self._k_rlp = min(1.0, dt / self.tau_acc) if self.tau_acc > 0 else 1.0

    def start(self, ax, ay, az, dt=None):
        """Initial attitude from a resting accelerometer reading (any unit).

        ``update`` calls this on its first sample; call it yourself to start from an averaged
        reading (e.g. after a start-up calibration). The low-pass filter starts settled on this
        reading, with the coefficients of the nominal period (``dt`` here is unused).
        """
        q = from_gravity(ax, ay, az)
        # q_g stays the gyro's (identity at start); the initial inclination goes into q_a.
        self.gw, self.gx, self.gy, self.gz = 1.0, 0.0, 0.0, 0.0
        self.aw, self.ax, self.ay, self.az = q
        self._s = None
        self._start_in = (ax, ay, az)
        self._alx, self._aly, self._alz = ax, ay, az
        self._r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        self.initialized = True

    # -- one sample ------------------------------------------------------------------------

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        """Fuse one sample: gyro ``w*`` (rad/s), accelerometer ``f*`` (m/s²), ``dt`` (s) > 0.

        ``acc_ok=False`` marks the accelerometer sample as unusable (not finite, beyond the
        sensor's range): pure gyro propagation, rest detection restarts. :attr:`acc_used` tells
        whether this sample's accelerometer reading corrected the attitude. A gyro whose norm
        overflows (not a reading any sensor produces; the node's checks keep it out) is not
        integrated.

        The low-pass filter and the other gains run at the nominal period of the ``dt`` stream
        (:class:`~.period.PeriodTracker`); a step over k periods (lost samples) integrates the
        gyro over ``dt`` and feeds this sample to the low-pass filter k times (zero-order hold),
        so that it weighs as long as it lasted.
        """
        steps = 1
        if dt != self._dt:
            tracker = self._period
            steps = tracker.step(dt)
            if tracker.period != self._dt:
                self._coefficients(tracker.period)
        elif self._period.off:
            self._period.off = 0  # a step of exactly the period ends a run of off-period steps
        if not self.initialized:
            self.start(fx, fy, fz)
        bx, by, bz = self.bx, self.by, self.bz

        # -- rest detection (body frame, first-order 0.5 s low-passes) ----------------------
        k = self._k_rest
        glx = self._glx + k * (wx - self._glx)
        gly = self._gly + k * (wy - self._gly)
        glz = self._glz + k * (wz - self._glz)
        alx, aly, alz = self._alx, self._aly, self._alz
        if acc_ok:
            alx += k * (fx - alx)
            aly += k * (fy - aly)
            alz += k * (fz - alz)
        self._glx, self._gly, self._glz = glx, gly, glz
        self._alx, self._aly, self._alz = alx, aly, alz
        dx, dy, dz = wx - glx, wy - gly, wz - glz
        ex, ey, ez = fx - alx, fy - aly, fz - alz
        th_g = self.rest_th_gyr
        th_a = self.rest_th_acc
        clip = self.bias_clip
        ox, oy, oz = self.cx, self.cy, self.cz  # centre of the bias band
        ux, uy, uz = glx - ox, gly - oy, glz - oz
        if (acc_ok and dx * dx + dy * dy + dz * dz < th_g * th_g
                and ex * ex + ey * ey + ez * ez < th_a * th_a
                and ux * ux + uy * uy + uz * uz < clip * clip):
            self.rest_time += dt
        else:
            self.rest_time = 0.0
        rest = self.rest_time >= self.rest_min_t
        self.rest = rest
        if rest and self._k_rest_bias > 0.0:
            self._learn_t = _KNOWN
            k = self._k_rest_bias
            bx += k * (glx - bx)
            by += k * (gly - by)
            bz += k * (glz - bz)

        # -- strapdown on the unit quaternion --------------------------------------------------
        ox, oy, oz = wx - bx, wy - by, wz - bz
        n = math.sqrt(ox * ox + oy * oy + oz * oz)
        gw, gx, gy, gz = self.gw, self.gx, self.gy, self.gz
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
            self.gw, self.gx, self.gy, self.gz = gw, gx, gy, gz

        # -- accelerometer into I, with magnitude-based rejection ----------------------------
        mag = math.sqrt(fx * fx + fy * fy + fz * fz)
        rej = self.acc_reject
        if not acc_ok or (rej > 0.0 and abs(mag - self._g_norm) > rej):
            self.disturbed_time += dt
        else:
            self.disturbed_time = 0.0
        if not acc_ok or 0.0 < self.disturbed_time <= self.reject_max_t:
            self.rejected += 1
            self.acc_used = False
            self.bx, self.by, self.bz = bx, by, bz
            return  # pure gyro propagation
        self.acc_used = True
        if rest:
            self._g_norm += self._k_mag * (mag - self._g_norm)
        tx = 2.0 * (gy * fz - gz * fy)
        ty = 2.0 * (gz * fx - gx * fz)
        tz = 2.0 * (gx * fy - gy * fx)
        ix = fx + gw * tx + gy * tz - gz * ty
        iy = fy + gw * ty + gz * tx - gx * tz
        iz = fz + gw * tz + gx * ty - gy * tx

        # -- second-order Butterworth in I (direct form II transposed) --------------------------
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        st = self._s
        if st is None:  # first sample: settled on the reading given to start()
            sx, sy, sz = self._start_in
            st = self._s = [(b1 - a1 + b2 - a2) * sx, (b1 - a1 + b2 - a2) * sy,
                            (b1 - a1 + b2 - a2) * sz, (b2 - a2) * sx, (b2 - a2) * sy,
                            (b2 - a2) * sz]
        for _ in range(steps):
            lx = b0 * ix + st[0]
            ly = b0 * iy + st[1]
            lz = b0 * iz + st[2]
            st[0] = b1 * ix - a1 * lx + st[3]
            st[1] = b1 * iy - a1 * ly + st[4]
            st[2] = b1 * iz - a1 * lz + st[5]
            st[3] = b2 * ix - a2 * lx
            st[4] = b2 * iy - a2 * ly
            st[5] = b2 * iz - a2 * lz

        # -- into E with q_a, normalise, shortest correction to +z --------------------------
        aw, ax, ay, az = self.aw, self.ax, self.ay, self.az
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
            self.aw, self.ax, self.ay, self.az = aw, ax, ay, az

            # -- bias in motion: world correction rate → body through the low-passed rotation --
            km = self._k_motion
            if km > 0.0 and not rest:
                lt = self._learn_t
                if lt < _KNOWN:
                    # bias unknown: start fast, slow down by 0.25 s per second of motion
                    tm = self.tau_motion_bias_min + 0.25 * lt
                    if tm < self.tau_motion_bias:
                        km = dt / tm
                        self._learn_t = lt + dt
                    else:
                        self._learn_t = _KNOWN
                # rows 0 and 1 of R(q_a ⊗ q_g), low-passed like the accelerometer (first order)
                qw = aw * gw - ax * gx - ay * gy - az * gz
                qx = aw * gx + ax * gw + ay * gz - az * gy
                qy = aw * gy - ax * gz + ay * gw + az * gx
                qz = aw * gz + ax * gy - ay * gx + az * gw
                r = self._r
                kr = self._k_rlp
                r[0] += kr * (1.0 - 2.0 * (qy * qy + qz * qz) - r[0])
                r[1] += kr * (2.0 * (qx * qy - qw * qz) - r[1])
                r[2] += kr * (2.0 * (qx * qz + qw * qy) - r[2])
                r[3] += kr * (2.0 * (qx * qy + qw * qz) - r[3])
                r[4] += kr * (1.0 - 2.0 * (qx * qx + qz * qz) - r[4])
                r[5] += kr * (2.0 * (qy * qz - qw * qx) - r[5])
                # correction rate in E (rad/s): rotation about (cx, cy) by 2·|c| per dt
                k = km * 2.0 / dt
                ux, uy = k * cx, k * cy
                bx -= r[0] * ux + r[3] * uy
                by -= r[1] * ux + r[4] * uy
                bz -= r[2] * ux + r[5] * uy
        ox, oy, oz = self.cx, self.cy, self.cz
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
        self.bx, self.by, self.bz = bx, by, bz
