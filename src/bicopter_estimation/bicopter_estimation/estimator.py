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

The per-sample work is compiled (:mod:`.estimator_kernel`, on the state arrays ``ei`` and
``ef``); this class is its Python face, and the whole-loop kernel calls the same kernels.

Covariance: the roll/pitch variance (rad², the same about ENU x and y) is the sum of five parts
(:data:`~.estimator_kernel.TILT_PARTS`), the error sources of a gyro strapdown corrected towards
the accelerometer with the filter's gain k per sample (``dt / tau``: ``tau_acc``,
``vqf_tau_acc``, the complementary filter's RC; MultiWii's 2^−10):

- ``floor``: ``orientation_stddev²``, the static error nothing here observes (accelerometer
  bias and misalignment);
- ``gyro_only``: ``(tilt_drift_rate · t)²``, the drift of a gyro bias of ``tilt_drift_rate``
  over the accumulated gyro-only time ``t``, which grows by dt on every sample propagated without
  an accelerometer correction (the checks above, or the filter's own gate: MultiWii's 0.92–1.07
  g) and decays by k on corrected samples;
- ``steps``: the integration error of a step longer than the nominal period (lost or unusable
  samples). The gyro reading is held over the step while the truth moved from the previous
  reading to this one: for any monotone course a rotation error between 0 and ``|ω − ω_prev| ·
  (step − period)``, RMS 1/√3 of that, of which the part about the vertical leaves the tilt
  alone; and the reading is fed to the accelerometer low-pass once per period, ``(step / tau −
  k) · |ν|`` more than one sample's weight (ν below). The square of their sum (the step's whole
  tilt error, on each axis) is added and then removed as the correction removes an attitude
  error: as the square of the step response's complement, ``e^{−x}`` (first-order filters) or
  ``e^{−x}(cos x + sin x)`` (the second-order Butterworth of the quaternion filter and VQF), x =
  corrected time / tau. A regular step adds nothing: its error is part of what the floor states;
- ``disturbance``: ``k/2 · R``, the steady-state variance that a white accelerometer disturbance
  of per-axis variance R leaves behind a correction of gain k (also behind the second-order
  Butterworth: its noise bandwidth equals the first-order low-pass's). The innovation ν is the
  horizontal part of the specific force in ENU under the estimate, over g (rad): the
  accelerometer's disagreement with the estimate in this sample; R is the running mean (time
  constant tau) of ``|ν|² / 2``;
- ``disagreement``: an error the model did not predict. The specific force in ENU is averaged
  over tau/2 as a vector, as the filter averages it (translation cancels in a vector mean, not in
  a mean of directions), in two first-order stages (an oscillation's share falls with the square
  of its frequency); the angle of that mean from up (π for an estimate upside down) is the
  attitude error plus what the disturbance left in the mean, which for a white disturbance is
  ``R k`` per axis. Its square beyond twice that is counted: a persistent disagreement (a
  rotation the gyro missed, a sustained acceleration the estimate follows) raises the stddev
  within about tau/2.

The stddev is the root of the sum; it is 0.1 rad while calibrating. The estimate is unreliable
when it exceeds ``max_tilt_stddev``.
"""

from dataclasses import dataclass, fields, replace
import math

import numpy as np

from bicopter_common.physics import GRAVITY
from bicopter_common.rotations import quat_from_rpy

from . import estimator_kernel as K
from .complementary import ComplementaryFilter
from .estimator_kernel import COUNTERS, E_COUNTS, E_FILTER, NEF, NEI, METHODS
from .multiwii import MultiWiiFilter
from .quaternion_filter import QuaternionFilter
from .stamp_clock import NCF, NCI, StampClock
from .vqf_backend import VqfFilter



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
    orientation_stddev: float = math.radians(1.0)     # rad, roll/pitch floor (static errors)
    tilt_drift_rate: float = math.radians(0.5)        # rad/s, gyro drift (no accelerometer)
    yaw_drift_rate: float = math.radians(0.05)        # rad/s growth of yaw stddev (no mag)
    max_tilt_stddev: float = math.radians(3.0)        # rad; unreliable (WARN) above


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


# what the diagnostics' message itemises, in this order
_FLAGS = (('non_finite', 'not finite'), ('gyro_implausible', 'gyro beyond its range'),
          ('acc_implausible', 'accelerometer beyond its range'),
          ('gyro_saturated', 'gyro saturated'), ('acc_saturated', 'accelerometer saturated'))


_FILTERS = {'complementary': ComplementaryFilter, 'multiwii': MultiWiiFilter,
            'quaternion': QuaternionFilter}
_QF_SETTINGS = ('tau_acc', 'acc_reject', 'rest_th_gyr', 'rest_th_acc', 'rest_min_t',
                'tau_rest_bias', 'tau_motion_bias', 'bias_clip', 'reject_max_t',
                'tau_motion_bias_min')


class AttitudeEstimator:
    """Checks, calibrates and filters IMU samples; see the module docstring.

    ``ei``, ``ef``: the kernels' state arrays (:mod:`.estimator_kernel`); ``filter`` the running
    filter's Python face (over ``ef``; a ``VqfFilter`` for 'vqf'), None before the first sample.
    """

    def __init__(self, config=None):
        self.config = config or EstimatorConfig()
        if self.config.method not in METHODS:
            raise ValueError(f'unknown method {self.config.method!r}; one of {", ".join(METHODS)}')
        self.ei = np.zeros(NEI, dtype=np.int64)
        self.ef = np.zeros(NEF)
        self._method = METHODS.index(self.config.method)
        self._mount = quat_from_rpy(*(float(v) for v in self.config.mounting_rpy))
        self.ef[K.S_METHOD] = self._method
        self.ef[K.S_MOUNT:K.S_MOUNT + 4] = self._mount
        self.ef[K.S_MOUNTED] = max(abs(v) for v in self._mount[1:]) > 0.0
        self.clock = StampClock(self.config.max_gap, self.ei[K.E_CLOCK:K.E_CLOCK + NCI],
                                self.ef[K.E_CF:K.E_CF + NCF])
        self.filter = None
        self.last = None
        self._limits()
        self._reported = self.counts  # counts at the previous status()

    def _limits(self):
        cfg = self.config
        ef = self.ef
        ef[K.S_ACC_FS] = cfg.acc_full_scale_g * GRAVITY
        ef[K.S_GYRO_FS] = math.radians(cfg.gyro_full_scale_dps)
        ef[K.S_CAL_TIME] = cfg.calibration_time
        ef[K.S_CAL_TOL] = cfg.calibration_gyro_tolerance
        ef[K.S_CAL_TIMEOUT] = cfg.calibration_timeout
        ef[K.S_MAX_GAP] = cfg.max_gap
        ef[K.S_RECOVERY] = cfg.recovery_time
        ef[K.S_STDDEV] = cfg.orientation_stddev
        ef[K.S_TILT_DRIFT] = cfg.tilt_drift_rate
        ef[K.S_YAW_DRIFT] = cfg.yaw_drift_rate
        ef[K.S_MAX_TILT] = cfg.max_tilt_stddev
        s = K.S_FILTER
        ef[s:s + 10] = [float(getattr(cfg, name)) for name in _QF_SETTINGS]
        ef[s + 10] = cfg.cutoff_hz
        ef[s + 11] = float(cfg.euler_kinematics)
        self.clock.set_max_gap(cfg.max_gap)
        if self.filter is not None:
            self._correction_time()

    def _correction_time(self):
        if self._method == K.M_VQF:
            self.ef[K.E_TAU_C], self.ef[K.E_K_C] = self.config.vqf_tau_acc, 0.0
        else:
            self.ef[K.E_TAU_C], self.ef[K.E_K_C] = K.correction_time(self.ef)

    # -- state, as attributes ------------------------------------------------------------

    @property
    def counts(self):
        """The counters (:data:`~.estimator_kernel.COUNTERS`) as a dict (a copy)."""
        return dict(zip(COUNTERS, self.ei[E_COUNTS:E_COUNTS + len(COUNTERS)].tolist()))

    @property
    def calibrated(self):
        return bool(self.ef[K.E_CALIBRATED])

    @property
    def calibration_failed(self):
        return bool(self.ef[K.E_CAL_FAILED])

    @property
    def bias(self):
        """The calibrated gyro bias (rad/s), zeros before the calibration."""
        return tuple(self.ef[K.E_BIAS:K.E_BIAS + 3].tolist())

    @property
    def gyro_only_time(self):
        """Accumulated, leaky gyro-only time (s) (module docstring)."""
        return float(self.ef[K.E_GYRO_ONLY])

    @gyro_only_time.setter
    def gyro_only_time(self, value):
        self.ef[K.E_GYRO_ONLY] = value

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
        args = (self.ei, self.ef, int(stamp_ns), float(gyro[0]), float(gyro[1]),
                float(gyro[2]), float(acc[0]), float(acc[1]), float(acc[2]))
        if self._method == K.M_VQF:
            status = self._process_vqf(*args)
        else:
            status = K.process(*args)
            if self.filter is None and status == K.ST_OK:
                self.filter = _FILTERS[self.config.method].over(self.ef[E_FILTER:])
        if status == K.ST_REPEAT:
            return 'repeat', self.last
        if status == K.ST_DROPPED:
            return 'dropped', None
        self.last = self._estimate(int(stamp_ns))
        return 'ok', self.last

    def _process_vqf(self, ei, ef, stamp_ns, *sample):
        """:func:`~.estimator_kernel.process` with the VQF filter in Python between the steps."""
        (status, action, dt, step, wx, wy, wz, fx, fy, fz, acc_ok, gyro_ok,
         clean) = K.pre(ei, ef, stamp_ns, *sample)
        if status != K.ST_OK:
            return status
        used = False
        if action == K.A_START:
            self._start_vqf((fx, fy, fz) if acc_ok else (0.0, 0.0, GRAVITY))
        elif action == K.A_UPDATE:
            self.filter.update(wx, wy, wz, fx, fy, fz, step, acc_ok)
            used = self.filter.acc_used
        calibrating, restart = K.account(ei, ef, dt, used, wx, wy, wz, fx, fy, fz, clean)
        if restart:
            n = ef[K.E_CAL_N]
            self._start_vqf(tuple(float(v) / n for v in ef[K.E_CAL_ACC:K.E_CAL_ACC + 3]))
        K.estimate(ei, ef, tuple(float(v) for v in self.filter.quaternion),
                   tuple(float(v) for v in self.filter.bias), gyro_ok, wx, wy, wz, fx, fy, fz,
                   calibrating, step if action == K.A_UPDATE else 0.0, used)
        return status

    def _start_vqf(self, acc):
        period = self.clock.period_ns * 1e-9
        self.filter = VqfFilter(sample_time=period, tau_acc=self.config.vqf_tau_acc)
        if self.calibrated:
            self.filter.set_bias(*self.bias)
        dt = period if period > 0.0 else None
        try:
            self.filter.start(acc[0], acc[1], acc[2], dt)
        except ValueError:
            self.filter.start(0.0, 0.0, GRAVITY, dt)
        K.started(self.ef)
        self._correction_time()

    def _reason(self, code):
        cfg = self.config
        ef = self.ef
        if code == K.R_NONE:
            return ''
        if code == K.R_CALIBRATING:
            return 'calibrating gyro bias'
        if code == K.R_UNCERTAIN:
            return (f'tilt stddev {math.degrees(ef[K.O_TILT]):.1f}° above max_tilt_stddev '
                    f'{math.degrees(cfg.max_tilt_stddev):.1f}°, mostly {self._tilt_cause()}')
        if code == K.R_RESYNC:
            return (f'stamps resynchronised after a jump of '
                    f'{int(self.ei[K.E_RECOVERY_JUMP]) * 1e-9:+.3f} s')
        if code == K.R_GYRO_NOT_FINITE:
            return 'gyro sample not finite'
        if code == K.R_GYRO_BEYOND:
            return f'gyro sample beyond {cfg.gyro_full_scale_dps:g} °/s'
        return 'gyro saturated'

    def _estimate(self, stamp_ns):
        out = self.ef[K.O_Q:K.O_REASON + 1].tolist()
        reason = self._reason(int(out[-1]))
        return Estimate(stamp_ns, tuple(out[0:4]), tuple(out[4:7]), tuple(out[7:10]),
                        tuple(out[10:19]), not reason, reason)

    def _tilt_cause(self):
        """The largest part of the last tilt variance, in words."""
        parts = self.tilt_parts()
        name = max(parts, key=parts.get)
        if name == 'floor':
            return 'the floor orientation_stddev'
        if name == 'gyro_only':
            return (f'{self.ef[K.O_GYRO_ONLY]:.1f} s of gyro-only propagation '
                    f'(drift {math.degrees(self.config.tilt_drift_rate):.2g}°/s)')
        if name == 'steps':
            return 'the gyro integrated over long steps (samples lost or unusable)'
        if name == 'disturbance':
            return 'accelerometer disturbance (translation, vibration)'
        mean = math.degrees(math.hypot(self.ef[K.E_INNOV_DIS], self.ef[K.E_INNOV_DIS + 1]))
        return f'the accelerometer disagreeing with the estimate by {mean:.1f}°'

    def tilt_stddev(self):
        """Roll/pitch standard deviation (rad) of the last estimate (its covariance's)."""
        return float(self.ef[K.O_TILT])

    def tilt_stddev_peak(self):
        """The largest roll/pitch stddev (rad) of the estimator's model since the last
        :meth:`status` (the start-up calibration's fixed 0.1 rad not included)."""
        return float(self.ef[K.E_TILT_PEAK])

    def tilt_parts(self):
        """The last estimate's tilt variance by source (rad², :data:`~.estimator_kernel.
        TILT_PARTS`; module docstring): their sum is the published roll/pitch variance, except
        while calibrating (0.1 rad is published then)."""
        return dict(zip(K.TILT_PARTS, self.ef[K.O_PARTS:K.O_PARTS + K.NTP].tolist()))

    # -- for the shell -------------------------------------------------------------------

    def mounting_quaternion(self):
        """Rotation of ``imu_link`` in ``base_link`` (w, x, y, z)."""
        return self._mount

    def sample_period(self):
        """Nominal sample period (s) from the stamps, 0 before two samples."""
        return self.clock.period_ns * 1e-9

    def status(self):
        """``(level, message)`` for diagnostics: 0 OK, 1 WARN, 2 ERROR (no estimate yet).

        WARN while the estimate is unreliable, when the tilt stddev exceeded
        ``max_tilt_stddev`` since the previous call, without a calibration, or when samples since
        the previous call were gated by the input checks (with their share) or dropped for their
        stamps; meant to be called once per diagnostics period.
        """
        c = self.counts
        d = {k: c[k] - self._reported[k] for k in c}
        self._reported = c
        peak = self.tilt_stddev_peak()
        self.ef[K.E_TILT_PEAK] = 0.0
        if self.last is None:
            return 2, 'no IMU sample received yet'
        parts = []
        if not self.last.reliable:
            parts.append(f'estimate unreliable: {self.last.reason}')
        elif peak > self.config.max_tilt_stddev:
            parts.append(f'tilt stddev reached {math.degrees(peak):.1f}° since the last report '
                         f'(max_tilt_stddev {math.degrees(self.config.max_tilt_stddev):.1f}°), '
                         f'now {math.degrees(self.tilt_stddev()):.1f}°')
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


def load_kernels(config=None):
    """One sample through a throwaway estimator: its compiled kernels load now (from the JIT
    cache, or compile on a first run), not on a first sample."""
    AttitudeEstimator(config).process(1, (0.0, 0.0, 0.0), (0.0, 0.0, GRAVITY))
