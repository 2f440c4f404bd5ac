"""The ``attitude_estimator`` node's core: input checks, start-up calibration, one filter, health.

ROS-free. :class:`AttitudeEstimator` takes IMU samples in the IMU's frame (``imu_link``, REP-145
raw: rad/s, m/s², +g on z at rest) with their stamps in integer nanoseconds, undoes the mounting
rotation, checks them, and runs the chosen filter. Each accepted sample yields an
:class:`Estimate` for ``base_link``: orientation body→ENU with a covariance, bias-corrected body
rates, the specific force, and whether the estimate can be trusted right now (and why not).

Bad input (counted in :attr:`AttitudeEstimator.counts`):

- ``non_finite``: NaN/inf in the gyro → the attitude is held (no integration); in the
  accelerometer only → gyro-only update;
- ``repeated`` stamp (equal to the last one): the caller re-publishes its cached output (lockstep
  resend, docs/lockstep.md); ``backwards`` stamp: dropped;
- ``gaps``: a stamp jump above ``max_gap`` → integrated over the nominal period instead, the
  estimate is marked unreliable for ``recovery_time``;
- ``acc_magnitude``: |a| outside [``acc_min_g``, ``acc_max_g``]·g (free fall, impacts) and
  ``acc_saturated``: an axis at ``acc_range`` → gyro-only update;
- ``gyro_saturated``: an axis at ``gyro_range`` → integrated as read, marked unreliable.
"""

from dataclasses import dataclass, field, fields, replace
import math

from .complementary import ComplementaryFilter
from .multiwii import MultiWiiFilter
from .quaternion import from_euler_zyx, rotate
from .quaternion_filter import QuaternionFilter
from .vqf_backend import VqfFilter

METHODS = ('complementary', 'multiwii', 'quaternion', 'vqf')
GRAVITY = 9.80665


@dataclass(frozen=True)
class EstimatorConfig:
    """Every setting of the estimator (the node's parameters carry the same names)."""

    method: str = 'quaternion'
    mounting_rpy: tuple = (0.0, 0.0, 0.0)   # rad, ZYX Euler of imu_link in base_link
    # start-up
    calibration_time: float = 2.0           # s of rest to average the gyro bias (0 = off)
    calibration_gyro_tolerance: float = math.radians(3.0)  # rad/s deviation allowed at rest
    calibration_timeout: float = 10.0       # s; then go on uncalibrated
    # complementary filter (paper)
    cutoff_hz: float = 1.0
    euler_kinematics: bool = False
    # quaternion filter
    tau_acc: float = 4.5
    tau_rest_bias: float = 1.0
    tau_motion_bias: float = 20.0
    tau_motion_bias_min: float = 2.0
    rest_th_gyr: float = math.radians(2.0)
    rest_th_acc: float = 0.5
    rest_min_t: float = 1.5
    bias_clip: float = math.radians(2.0)
    acc_reject: float = 0.0
    reject_max_t: float = 0.05
    # vqf
    vqf_tau_acc: float = 3.0
    # input checks
    max_gap: float = 0.1                    # s
    recovery_time: float = 1.0              # s unreliable after a gap or saturation
    acc_min_g: float = 0.3
    acc_max_g: float = 3.0
    acc_range: float = 8.0 * GRAVITY * 0.999  # m/s², MPU6050 at ±8 g
    gyro_range: float = math.radians(2000.0) * 0.999  # rad/s, ±2000 °/s
    # output
    orientation_stddev: float = math.radians(1.0)     # rad, roll/pitch when all is well
    tilt_drift_rate: float = math.radians(0.5)        # rad/s growth without accelerometer
    yaw_drift_rate: float = math.radians(0.05)        # rad/s growth of yaw stddev (no mag)
    unreliable_after: float = 1.0           # s without a usable accelerometer sample


def make_filter(cfg, sample_time=0.0):
    """The filter object of ``cfg.method`` (all share ``start``/``update``/``quaternion``)."""
    if cfg.method == 'complementary':
        return ComplementaryFilter(cutoff_hz=cfg.cutoff_hz, euler_kinematics=cfg.euler_kinematics)
    if cfg.method == 'multiwii':
        return MultiWiiFilter()
    if cfg.method == 'quaternion':
        return QuaternionFilter(
            tau_acc=cfg.tau_acc, acc_reject=cfg.acc_reject, rest_th_gyr=cfg.rest_th_gyr,
            rest_th_acc=cfg.rest_th_acc, rest_min_t=cfg.rest_min_t,
            tau_rest_bias=cfg.tau_rest_bias, tau_motion_bias=cfg.tau_motion_bias,
            bias_clip=cfg.bias_clip, reject_max_t=cfg.reject_max_t,
            tau_motion_bias_min=cfg.tau_motion_bias_min)
    if cfg.method == 'vqf':
        return VqfFilter(sample_time=sample_time, tau_acc=cfg.vqf_tau_acc)
    raise ValueError(f'unknown method {cfg.method!r}; one of {", ".join(METHODS)}')


def apply_settings(filt, cfg):
    """Push tunable settings of ``cfg`` into a running filter (bumpless: state is kept)."""
    if isinstance(filt, ComplementaryFilter):
        filt.cutoff_hz = cfg.cutoff_hz
        filt.euler_kinematics = cfg.euler_kinematics
    elif isinstance(filt, QuaternionFilter):
        for name in ('tau_acc', 'acc_reject', 'rest_th_gyr', 'rest_th_acc', 'rest_min_t',
                     'tau_rest_bias', 'tau_motion_bias', 'bias_clip', 'reject_max_t',
                     'tau_motion_bias_min'):
            setattr(filt, name, float(getattr(cfg, name)))
        filt._dt = 0.0  # recompute coefficients on the next sample; filter states are kept
    elif isinstance(filt, VqfFilter) and filt.filter is not None:
        filt.filter.setTauAcc(cfg.vqf_tau_acc)


@dataclass
class Estimate:
    """One output, in ``base_link``: what ``imu/data`` and ``attitude`` carry."""

    stamp_ns: int
    quaternion: tuple            # body→ENU (w, x, y, z)
    angular_velocity: tuple      # rad/s, bias-corrected
    linear_acceleration: tuple   # m/s², specific force
    orientation_covariance: tuple  # 9 values, rad², about ENU x, y, z
    reliable: bool
    reason: str                  # why not reliable ('' if reliable)


COUNTERS = ('samples', 'published', 'repeated', 'backwards', 'non_finite', 'gaps',
            'acc_magnitude', 'acc_saturated', 'gyro_saturated', 'calibration_restarts')


@dataclass
class _Calibration:
    time: float = 0.0
    n: int = 0
    gyro: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    acc: list = field(default_factory=lambda: [0.0, 0.0, 0.0])


class AttitudeEstimator:
    """Checks, calibrates and filters IMU samples; see the module docstring."""

    def __init__(self, config=None):
        self.config = config or EstimatorConfig()
        if self.config.method not in METHODS:
            raise ValueError(f'unknown method {self.config.method!r}; one of {", ".join(METHODS)}')
        self._mount = from_euler_zyx(*self.config.mounting_rpy)
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.filter = None
        self.calibrated = False
        self.calibration_failed = False
        self.bias = (0.0, 0.0, 0.0)
        self.last = None
        self._last_ns = None
        self._dt = 0.0
        self._calib = _Calibration()
        self._calib_total = 0.0
        self._no_acc_time = 0.0
        self._recovery = 0.0
        self._recovery_reason = ''
        self._since_start = 0.0

    # -- settings ------------------------------------------------------------------------

    def reconfigure(self, **changes):
        """Change tunable settings at run time; ``method`` and ``mounting_rpy`` are structural."""
        for name in changes:
            if name in ('method', 'mounting_rpy'):
                raise ValueError(f'{name} cannot change while running')
            if name not in {f.name for f in fields(EstimatorConfig)}:
                raise ValueError(f'unknown setting {name}')
        self.config = replace(self.config, **changes)
        if self.filter is not None:
            apply_settings(self.filter, self.config)

    # -- one sample ----------------------------------------------------------------------

    def process(self, stamp_ns, gyro, acc, follow_back=False):
        """Feed one raw sample (imu_link); return ``('ok' | 'repeat' | 'dropped', Estimate)``.

        'repeat' returns the cached estimate of the same stamp, 'dropped' returns None.
        ``follow_back`` (lockstep): a stamp older than the last is still counted in
        ``backwards`` but taken as the next sample, one nominal period on: there the plant is
        the only clock and delivers in order, so the newer stamp came from elsewhere
        (docs/lockstep.md).
        """
        cfg = self.config
        self.counts['samples'] += 1
        if self._last_ns is not None:
            if stamp_ns == self._last_ns:
                self.counts['repeated'] += 1
                return 'repeat', self.last
            if stamp_ns < self._last_ns:
                self.counts['backwards'] += 1
                if not follow_back:
                    return 'dropped', None
                self._last_ns = stamp_ns - round(self._dt * 1e9)
        gyro_ok = all(math.isfinite(v) for v in gyro)
        acc_ok = all(math.isfinite(v) for v in acc)
        if not (gyro_ok and acc_ok):
            self.counts['non_finite'] += 1
        if self._last_ns is None:
            dt = 0.0
        else:
            dt = (stamp_ns - self._last_ns) * 1e-9
            if dt > cfg.max_gap:
                self.counts['gaps'] += 1
                self._mark_recovery(f'stamp jumped by {dt:.3f} s')
                dt = self._dt if self._dt > 0.0 else min(dt, cfg.max_gap)
            else:
                self._dt = dt
        self._last_ns = stamp_ns

        wx, wy, wz = rotate(self._mount, gyro) if gyro_ok else (0.0, 0.0, 0.0)
        fx, fy, fz = rotate(self._mount, acc) if acc_ok else (0.0, 0.0, 0.0)
        if gyro_ok and max(abs(wx), abs(wy), abs(wz)) >= cfg.gyro_range:
            self.counts['gyro_saturated'] += 1
            self._mark_recovery('gyro saturated')
        if acc_ok:
            if max(abs(v) for v in acc) >= cfg.acc_range:
                self.counts['acc_saturated'] += 1
                acc_ok = False
            else:
                n = math.sqrt(fx * fx + fy * fy + fz * fz) / GRAVITY
                if not cfg.acc_min_g <= n <= cfg.acc_max_g:
                    self.counts['acc_magnitude'] += 1
                    acc_ok = False
        if not gyro_ok:
            self._mark_recovery('gyro sample not finite')

        self._recovery = max(0.0, self._recovery - dt)
        self._no_acc_time = 0.0 if acc_ok else self._no_acc_time + dt

        if self.filter is None:
            self._start_filter((fx, fy, fz) if acc_ok else (0.0, 0.0, GRAVITY))
        elif gyro_ok and dt > 0.0:
            self.filter.update(wx, wy, wz, fx, fy, fz, dt, acc_ok)
        self._since_start += dt
        calibrating = (not self.calibrated and not self.calibration_failed
                       and cfg.calibration_time > 0.0)
        if calibrating:
            self._calibrate(dt, (wx, wy, wz), (fx, fy, fz), gyro_ok, acc_ok)
        est = self._estimate(stamp_ns, (wx, wy, wz) if gyro_ok else None, (fx, fy, fz))
        if calibrating and not self.calibrated:
            big = (0.1 ** 2, 0.0, 0.0, 0.0, 0.1 ** 2, 0.0, 0.0, 0.0, math.pi ** 2)
            est = replace(est, orientation_covariance=big, reliable=False,
                          reason='calibrating gyro bias')
        self.last = est
        self.counts['published'] += 1
        return 'ok', est

    def _mark_recovery(self, reason):
        self._recovery = self.config.recovery_time
        self._recovery_reason = reason

    def _calibrate(self, dt, w, f, gyro_ok, acc_ok):
        """Average the gyro over ``calibration_time`` of rest; then restart the filter with it.

        The filter runs meanwhile (bias 0, flagged unreliable), so a vehicle that moves during
        start-up still gets an estimate; a rest period restarts the average (counted); after
        ``calibration_timeout`` the filter simply continues and relies on its own bias estimate.
        """
        cfg = self.config
        c = self._calib
        self._calib_total += dt
        if gyro_ok and acc_ok:
            if c.n:
                tol = cfg.calibration_gyro_tolerance
                if any(abs(w[i] - c.gyro[i] / c.n) > tol for i in range(3)):
                    self.counts['calibration_restarts'] += 1
                    self._calib = c = _Calibration()
            c.n += 1
            c.time += dt
            for i in range(3):
                c.gyro[i] += w[i]
                c.acc[i] += f[i]
        if c.n and c.time >= cfg.calibration_time:
            self.bias = tuple(v / c.n for v in c.gyro)
            self.calibrated = True
            self._start_filter(tuple(v / c.n for v in c.acc))
        elif self._calib_total >= cfg.calibration_timeout:
            self.calibration_failed = True

    def _start_filter(self, acc):
        """A new filter with the current bias, its attitude from ``acc`` (base_link)."""
        self.filter = make_filter(self.config, sample_time=self._dt)
        if self.calibrated:
            self.filter.set_bias(*self.bias)
        dt = self._dt if self._dt > 0.0 else None
        try:
            self.filter.start(acc[0], acc[1], acc[2], dt)
        except ValueError:
            self.filter.start(0.0, 0.0, GRAVITY, dt)
        self._since_start = 0.0

    def _estimate(self, stamp_ns, w, f):
        cfg = self.config
        q = self.filter.quaternion
        b = self.filter.bias
        rates = (w[0] - b[0], w[1] - b[1], w[2] - b[2]) if w is not None else (0.0, 0.0, 0.0)
        tilt = cfg.orientation_stddev + cfg.tilt_drift_rate * self._no_acc_time
        yaw = min(math.pi, cfg.orientation_stddev + cfg.yaw_drift_rate * self._since_start)
        cov = (tilt * tilt, 0.0, 0.0, 0.0, tilt * tilt, 0.0, 0.0, 0.0, yaw * yaw)
        reason = ''
        if self._recovery > 0.0:
            reason = self._recovery_reason
        elif self._no_acc_time > cfg.unreliable_after:
            reason = f'no usable accelerometer sample for {self._no_acc_time:.1f} s'
        return Estimate(stamp_ns, q, rates, f, cov, not reason, reason)

    # -- for the shell -------------------------------------------------------------------

    def mounting_quaternion(self):
        """Rotation of ``imu_link`` in ``base_link`` (w, x, y, z)."""
        return self._mount

    def sample_period(self):
        """Last measured sample period (s), 0 before two samples."""
        return self._dt

    def status(self):
        """``(level, message)`` for diagnostics: 0 OK, 1 WARN, 2 ERROR (no estimate yet)."""
        if self.last is None:
            return 2, 'no IMU sample received yet'
        if not self.last.reliable:
            return 1, f'estimate unreliable: {self.last.reason}'
        if self.calibration_failed:
            return 1, 'gyro bias not calibrated (not at rest during start-up)'
        return 0, 'estimating'


def rotate_covariance(q, cov):
    """``R C Rᵀ`` of a row-major 3×3 covariance (9 values) under the rotation ``q``.

    A covariance whose first entry is −1 (REP-145: "not provided") is returned unchanged.
    """
    if cov[0] == -1.0:
        return tuple(cov)
    w, x, y, z = q
    r = ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
         (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
         (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
    c = (cov[0:3], cov[3:6], cov[6:9])
    rc = [[sum(r[i][k] * c[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return tuple(sum(rc[i][k] * r[j][k] for k in range(3)) for i in range(3) for j in range(3))
