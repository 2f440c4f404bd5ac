"""The ``attitude_estimator`` node's core: stamps, input checks, start-up calibration, one filter.

ROS-free. :class:`AttitudeEstimator` takes IMU samples in the IMU's frame (``imu_link``, REP-145
raw: rad/s, m/s², +g on z at rest) with their stamps in integer nanoseconds, checks them, undoes
the mounting rotation and runs the chosen filter. Each accepted sample yields an
:class:`Estimate` for ``base_link``: orientation body→ENU with a covariance, bias-corrected body
rates, the specific force, and whether the estimate can be trusted right now (and why not). The
node, the benchmark (``benchmarks/bench_estimation.py``) and :mod:`.offline` all run this class.

Stamps (:mod:`.stamp_clock`): a repeated stamp returns the cached estimate (lockstep resend); a
stamp off the timeline (backwards, or more than ``max_gap`` ahead) is dropped, and after
``RESYNC_SAMPLES`` consistent off-timeline stamps the timeline moves there (unreliable for
``recovery_time``); samples missing from regular stamp steps are counted as ``lost``.

Readings (:mod:`.input_checks`, limits from ``acc_full_scale_g`` / ``gyro_full_scale_dps``): a
saturated axis is used as read and flagged; a reading that is not finite or beyond the sensor's
range is not used — an unusable accelerometer means pure gyro propagation for that sample; an
unusable gyro sample is not integrated (the next usable one is integrated over both steps, as
after a lost sample, up to ``max_gap``) and the estimate is unreliable for ``recovery_time``.

Reliability: the accumulated gyro-only time ``t`` grows by dt on every sample propagated without
an accelerometer correction (the checks above, or the filter's own gate: MultiWii's 0.92–1.07 g)
and decays with the filter's correction time constant on corrected samples. The roll/pitch
stddev is ``orientation_stddev + tilt_drift_rate · t``; the estimate is unreliable once the drift
term exceeds ``orientation_stddev`` (t > ``orientation_stddev / tilt_drift_rate``, 2 s by default).
"""

from dataclasses import dataclass, field, fields, replace
import math

from .complementary import ComplementaryFilter
from .input_checks import IMPLAUSIBLE, NOT_FINITE, OK, SATURATED, classify
from .multiwii import MultiWiiFilter
from .quaternion import from_euler_zyx, rotate
from .quaternion_filter import QuaternionFilter
from .stamp_clock import AHEAD, BACKWARDS, REPEAT, RESYNC, StampClock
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
    max_gap: float = 0.1                    # s; a longer stamp step leaves the timeline
    recovery_time: float = 1.0              # s unreliable after a resync or an unusable gyro
    acc_full_scale_g: float = 8.0           # g, MPU6050 at ±8 g
    gyro_full_scale_dps: float = 2000.0     # °/s, MPU6050 at ±2000 °/s
    # output
    orientation_stddev: float = math.radians(1.0)     # rad, roll/pitch when all is well
    tilt_drift_rate: float = math.radians(0.5)        # rad/s, gyro drift bound (no accelerometer)
    yaw_drift_rate: float = math.radians(0.05)        # rad/s growth of yaw stddev (no mag)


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
        filt.retune()
    elif isinstance(filt, VqfFilter) and filt.filter is not None:
        filt.filter.setTauAcc(cfg.vqf_tau_acc)


@dataclass(slots=True)
class Estimate:
    """One output, in ``base_link``: what ``imu/data`` and ``attitude`` carry."""

    stamp_ns: int
    quaternion: tuple            # body→ENU (w, x, y, z)
    angular_velocity: tuple      # rad/s, bias-corrected
    linear_acceleration: tuple   # m/s², specific force
    orientation_covariance: tuple  # 9 values, rad², about ENU x, y, z
    reliable: bool
    reason: str                  # why not reliable ('' if reliable)


COUNTERS = ('samples', 'published', 'repeated', 'backwards', 'stamp_jumps', 'resyncs', 'lost',
            'gated', 'non_finite', 'gyro_implausible', 'acc_implausible', 'gyro_saturated',
            'acc_saturated', 'gyro_only', 'calibration_restarts')
# what the diagnostics' message itemises, in this order
_FLAGS = (('non_finite', 'not finite'), ('gyro_implausible', 'gyro beyond its range'),
          ('acc_implausible', 'accelerometer beyond its range'),
          ('gyro_saturated', 'gyro saturated'), ('acc_saturated', 'accelerometer saturated'))


def correction_time(cfg, filt):
    """``(tau, k)``: the filter's accelerometer correction time constant (s), or, for MultiWii,
    its fixed weight per sample (2^−GYR_CMPF_FACTOR); the other one is 0."""
    if isinstance(filt, MultiWiiFilter):
        return 0.0, 2.0 ** -filt.core.gyr_cmpf_factor
    if isinstance(filt, ComplementaryFilter):
        return 1.0 / (2.0 * math.pi * cfg.cutoff_hz), 0.0
    if isinstance(filt, VqfFilter):
        return cfg.vqf_tau_acc, 0.0
    return cfg.tau_acc, 0.0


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
        self._mounted = max(abs(v) for v in self._mount[1:]) > 0.0
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.clock = StampClock(self.config.max_gap)
        self.filter = None
        self.calibrated = False
        self.calibration_failed = False
        self.bias = (0.0, 0.0, 0.0)
        self.last = None
        self._calib = _Calibration()
        self._calib_total = 0.0
        self.gyro_only_time = 0.0   # accumulated, leaky (module docstring)
        self._held = 0.0            # s of unusable gyro samples not integrated yet
        self._tau_c, self._k_c = 0.0, 0.0
        self._recovery = 0.0
        self._recovery_reason = ''
        self._since_start = 0.0
        self._reported = dict(self.counts)  # counts at the previous status()
        self._limits()

    def _limits(self):
        cfg = self.config
        self._acc_fs = cfg.acc_full_scale_g * GRAVITY
        self._gyro_fs = math.radians(cfg.gyro_full_scale_dps)
        self.clock.set_max_gap(cfg.max_gap)
        if self.filter is not None:
            self._tau_c, self._k_c = correction_time(cfg, self.filter)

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
        self._limits()

    # -- one sample ----------------------------------------------------------------------

    def process(self, stamp_ns, gyro, acc):
        """Feed one raw sample (imu_link); return ``('ok' | 'repeat' | 'dropped', Estimate)``.

        'repeat' returns the cached estimate of the same stamp, 'dropped' returns None. Never
        raises on finite or non-finite floats.
        """
        cfg = self.config
        c = self.counts
        c['samples'] += 1
        clock = self.clock
        code = clock.step(stamp_ns)
        if code == REPEAT:
            c['repeated'] += 1
            return 'repeat', self.last
        if code == BACKWARDS:
            c['backwards'] += 1
            return 'dropped', None
        if code == AHEAD:
            c['stamp_jumps'] += 1
            return 'dropped', None
        if code == RESYNC:
            c['resyncs'] += 1
            self._mark_recovery(f'stamps resynchronised after a jump of '
                                f'{clock.jump_ns * 1e-9:+.3f} s')
        if clock.lost:
            c['lost'] += clock.lost
        dt = clock.dt

        wx, wy, wz = gyro
        fx, fy, fz = acc
        gyro_state = classify(wx, wy, wz, self._gyro_fs)
        acc_state = classify(fx, fy, fz, self._acc_fs)
        gyro_ok = gyro_state <= SATURATED
        acc_ok = acc_state <= SATURATED
        if gyro_state != OK or acc_state != OK:
            self._count_flags(gyro_state, acc_state)
        if not gyro_ok:
            wx = wy = wz = 0.0
            self._mark_recovery('gyro sample not finite' if gyro_state == NOT_FINITE else
                                f'gyro sample beyond {cfg.gyro_full_scale_dps:g} °/s')
        elif gyro_state == SATURATED:
            self._mark_recovery('gyro saturated')
        if not acc_ok:
            fx = fy = fz = 0.0
        if self._mounted:
            wx, wy, wz = rotate(self._mount, (wx, wy, wz))
            fx, fy, fz = rotate(self._mount, (fx, fy, fz))

        used = False
        if self.filter is None:
            self._start_filter((fx, fy, fz) if acc_ok else (0.0, 0.0, GRAVITY))
        elif not gyro_ok:
            self._held += dt
        elif dt > 0.0:
            step = dt
            if self._held > 0.0:  # bridge samples whose gyro was unusable, as after lost ones
                if self._held + dt <= cfg.max_gap:
                    step += self._held
                self._held = 0.0
            filt = self.filter
            filt.update(wx, wy, wz, fx, fy, fz, step, acc_ok)
            used = filt.core.acc_used if self._k_c else filt.acc_used
        if dt > 0.0:
            self._recovery = max(0.0, self._recovery - dt)
            if used:
                k = self._k_c or min(1.0, dt / self._tau_c)
                self.gyro_only_time -= k * self.gyro_only_time
            else:
                self.gyro_only_time += dt
                c['gyro_only'] += 1
        self._since_start += dt
        calibrating = (not self.calibrated and not self.calibration_failed
                       and cfg.calibration_time > 0.0)
        if calibrating:
            self._calibrate(dt, (wx, wy, wz), (fx, fy, fz),
                            gyro_state == OK and acc_state == OK)
        est = self._estimate(stamp_ns, (wx, wy, wz) if gyro_ok else None, (fx, fy, fz))
        if calibrating and not self.calibrated:
            big = (0.1 ** 2, 0.0, 0.0, 0.0, 0.1 ** 2, 0.0, 0.0, 0.0, math.pi ** 2)
            est.orientation_covariance = big
            est.reliable = False
            est.reason = 'calibrating gyro bias'
        self.last = est
        c['published'] += 1
        return 'ok', est

    def _count_flags(self, gyro_state, acc_state):
        c = self.counts
        c['gated'] += 1
        if gyro_state == NOT_FINITE or acc_state == NOT_FINITE:
            c['non_finite'] += 1
        if gyro_state == IMPLAUSIBLE:
            c['gyro_implausible'] += 1
        elif gyro_state == SATURATED:
            c['gyro_saturated'] += 1
        if acc_state == IMPLAUSIBLE:
            c['acc_implausible'] += 1
        elif acc_state == SATURATED:
            c['acc_saturated'] += 1

    def _mark_recovery(self, reason):
        self._recovery = self.config.recovery_time
        self._recovery_reason = reason

    def _calibrate(self, dt, w, f, clean):
        """Average the gyro over ``calibration_time`` of rest; then restart the filter with it.

        The filter runs meanwhile (bias 0, flagged unreliable), so a vehicle that moves during
        start-up still gets an estimate; a rest period restarts the average (counted); after
        ``calibration_timeout`` the filter simply continues and relies on its own bias estimate.
        Only samples the input checks passed unflagged (``clean``) are averaged.
        """
        cfg = self.config
        c = self._calib
        self._calib_total += dt
        if clean:
            if c.n:
                tol = cfg.calibration_gyro_tolerance
                if (abs(w[0] - c.gyro[0] / c.n) > tol or abs(w[1] - c.gyro[1] / c.n) > tol
                        or abs(w[2] - c.gyro[2] / c.n) > tol):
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
        period = self.clock.period_ns * 1e-9
        self.filter = make_filter(self.config, sample_time=period)
        if self.calibrated:
            self.filter.set_bias(*self.bias)
        dt = period if period > 0.0 else None
        try:
            self.filter.start(acc[0], acc[1], acc[2], dt)
        except ValueError:
            self.filter.start(0.0, 0.0, GRAVITY, dt)
        self._tau_c, self._k_c = correction_time(self.config, self.filter)
        self._since_start = 0.0

    def tilt_stddev(self):
        """Roll/pitch standard deviation (rad) now: ``orientation_stddev`` + the drift bound."""
        cfg = self.config
        return cfg.orientation_stddev + cfg.tilt_drift_rate * self.gyro_only_time

    def _estimate(self, stamp_ns, w, f):
        cfg = self.config
        filt = self.filter
        q = filt.quaternion
        b = filt.bias
        rates = (w[0] - b[0], w[1] - b[1], w[2] - b[2]) if w is not None else (0.0, 0.0, 0.0)
        drift = cfg.tilt_drift_rate * self.gyro_only_time
        tilt = cfg.orientation_stddev + drift
        yaw = min(math.pi, cfg.orientation_stddev + cfg.yaw_drift_rate * self._since_start)
        cov = (tilt * tilt, 0.0, 0.0, 0.0, tilt * tilt, 0.0, 0.0, 0.0, yaw * yaw)
        reason = ''
        if self._recovery > 0.0:
            reason = self._recovery_reason
        elif drift > cfg.orientation_stddev:
            reason = (f'{self.gyro_only_time:.1f} s of gyro-only propagation: drift bound '
                      f'{math.degrees(drift):.1f}° above the stated '
                      f'{math.degrees(cfg.orientation_stddev):.1f}°')
        return Estimate(stamp_ns, q, rates, f, cov, not reason, reason)

    # -- for the shell -------------------------------------------------------------------

    def mounting_quaternion(self):
        """Rotation of ``imu_link`` in ``base_link`` (w, x, y, z)."""
        return self._mount

    def sample_period(self):
        """Nominal sample period (s) from the stamps, 0 before two samples."""
        return self.clock.period_ns * 1e-9

    def status(self):
        """``(level, message)`` for diagnostics: 0 OK, 1 WARN, 2 ERROR (no estimate yet).

        WARN while the estimate is unreliable, without a calibration, or when samples since the
        previous call were gated by the input checks (with their share) or dropped for their
        stamps; meant to be called once per diagnostics period.
        """
        c = self.counts
        d = {k: c[k] - self._reported[k] for k in c}
        self._reported = dict(c)
        if self.last is None:
            return 2, 'no IMU sample received yet'
        parts = []
        if not self.last.reliable:
            parts.append(f'estimate unreliable: {self.last.reason}')
        if self.calibration_failed:
            parts.append('gyro bias not calibrated (not at rest during start-up)')
        if d['gated']:
            what = ', '.join(f'{label} {d[key]}' for key, label in _FLAGS if d[key])
            parts.append(f'{100.0 * d["gated"] / max(1, d["samples"]):.1f} % of the last '
                         f'{d["samples"]} samples gated ({what})')
        off = d['backwards'] + d['stamp_jumps']
        if off:
            parts.append(f'{off} samples dropped for their stamps ({d["backwards"]} backwards, '
                         f'{d["stamp_jumps"]} more than {self.config.max_gap:g} s ahead)')
        if d['lost']:
            parts.append(f'{d["lost"]} samples lost (stamp gaps)')
        if parts:
            return 1, '; '.join(parts)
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
