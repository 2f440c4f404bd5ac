"""Node ``attitude_estimator``: ``imu/data_raw`` → ``imu/data`` + ``attitude`` (base_link).

Thin shell around :class:`~bicopter_estimation.estimator.AttitudeEstimator`:

- subscribes ``imu/data_raw`` (sensor_msgs/Imu, REP-145 raw, frame ``imu_frame_id``: samples
  in another frame are used, counted as ``wrong_frame`` and reported with the frame seen);
- publishes ``imu/data`` (orientation body→ENU of ``base_link`` with covariance, bias-corrected
  rates, specific force, all rotated from ``imu_link`` by ``mounting_rpy``) and ``attitude``
  (geometry_msgs/Vector3Stamped: x roll, y pitch, z yaw in rad, ZYX Euler of ``imu/data``), both
  stamped with the IMU sample's stamp;
- QoS ``loop_qos(lockstep)``; a sample whose stamp repeats the last one re-publishes the cached
  output unchanged (docs/lockstep.md); messages travel as CDR bytes (:mod:`bicopter_common.cdr`);
- ``/diagnostics``: method, bias, sample rate, every counter of the core, the accumulated
  gyro-only time, the tilt stddev (the covariance's) and its peak since the last report; WARN while
  the estimate is unreliable (calibrating, the tilt stddev above ``max_tilt_stddev``, after a
  resync or an unusable gyro sample), when the tilt stddev exceeded ``max_tilt_stddev`` since the
  last report, and when samples since the last report were gated (with their share), dropped for
  their stamps, lost, or in a wrong frame; ERROR (task ``input publishers``) while
  ``imu/data_raw`` has more than one publisher (:mod:`bicopter_common.sole_publisher`: a second
  vehicle or a stray node mixes into the stream).

Samples published before this node's subscription matched are lost without a trace (there is no
stamp gap before the first one), and while the node starts up its 5-deep real-time queue
overwrites early ones: a publisher that must not lose its first samples waits for the
subscription (``publisher.get_subscription_count() > 0``) and, when it starts with the node, for
the node's first ``/diagnostics`` (:mod:`.node_feed` does both).
"""

import math

from geometry_msgs.msg import Vector3Stamped
from rclpy.node import Node
from sensor_msgs.msg import Imu

from bicopter_common import cdr, local_bus
from bicopter_common.diagnostics import ERROR, OK, WARN, Diagnostics
from bicopter_common.node_main import load_kernels_later, run_node
from bicopter_common.params import ConfigError, Param, Parameters
from bicopter_common.qos import loop_qos
from bicopter_common.rotations import quat_to_rpy
from bicopter_common.sole_publisher import SolePublisherCheck

from .estimator import (METHODS, AttitudeEstimator, EstimatorConfig, load_kernels,
                        rotate_covariance)

_D = EstimatorConfig()
_DEG = math.pi / 180.0


def _check_rpy(value):
    if len(value) != 3 or not all(math.isfinite(v) for v in value):
        return f'mounting_rpy must be three finite angles [roll, pitch, yaw] in rad, got {value}'
    return None


#: Why the ranges are what they are (shown in the descriptors and in every refusal).
TAU = ('a filter time constant: from 0.05 s (about 18 loop periods of 2.8 ms) to 100 s (the '
       'sensor it weighs barely corrects the estimate)')
BIAS_TAU = '0 = off; up to hours (a bias that slow is constant)'
MOTION = ('turning faster than 10 °/s is motion, not gyro noise (0.005 °/s/√Hz, about 0.08 °/s '
          'rms at 256 Hz): a bias learnt from motion tilts the estimate')
WAIT = 'a wait of at most a minute; 0 = none'


def structural_specs():
    """Parameters fixed at start-up."""
    return [
        Param('method', _D.method, 'attitude filter: complementary (paper eq2w17-19), multiwii '
              '(the board\'s IMU.cpp), quaternion (ours, bias-estimating), vqf (vqf package)',
              choices=METHODS, read_only=True),
        Param('lockstep', False, 'lockstep clock mode: reliable loop QoS, repeated stamps '
              're-publish the cached output', read_only=True),
        Param('mounting_rpy', [0.0, 0.0, 0.0], 'ZYX roll, pitch, yaw of imu_link relative to '
              'base_link (same value as the imu node, from the profile YAML)', 'rad',
              check=_check_rpy, read_only=True, why='three finite angles'),
        Param('frame_id', 'base_link', 'frame of imu/data and attitude', read_only=True),
        Param('imu_frame_id', 'imu_link', 'frame expected on imu/data_raw; samples in another '
              'frame are used, counted (wrong_frame) and reported', read_only=True),
        Param('calibration_time', _D.calibration_time, 'start-up gyro-bias calibration at rest, '
              '0 = off', 's', min=0.0, max=60.0, read_only=True, why=WAIT),
    ]


def tunable_specs():
    """Parameters that may change while running (take effect on the next sample)."""
    d = _D
    return [
        Param('calibration_gyro_tolerance', d.calibration_gyro_tolerance, 'gyro deviation from '
              'its mean that restarts the calibration (not at rest)', 'rad/s', min=1e-4,
              max=math.radians(10.0), why=MOTION + '; below the noise the calibration times '
              'out and the node goes on uncalibrated, with a WARN'),
        Param('calibration_timeout', d.calibration_timeout, 'start uncalibrated after this long '
              'without a full rest period', 's', min=0.1, max=600.0,
              why='from 0.1 s to 10 minutes of waiting for rest'),
        Param('cutoff_hz', d.cutoff_hz, 'complementary: LPF/HPF cut-off frequency', 'Hz',
              min=1e-3, max=50.0, why='well below the 178 Hz Nyquist frequency of the 357 Hz '
              'loop; 0.001 Hz is gyro only in all but name'),
        Param('euler_kinematics', d.euler_kinematics, 'complementary: integrate Euler-angle '
              'rates instead of the body rates (paper: body rates)'),
        Param('tau_acc', d.tau_acc, 'quaternion: accelerometer time constant', 's',
              min=0.05, max=100.0, why=TAU),
        Param('tau_rest_bias', d.tau_rest_bias, 'quaternion: bias time constant at rest, 0 = off',
              's', min=0.0, max=1000.0, why=BIAS_TAU),
        Param('tau_motion_bias', d.tau_motion_bias, 'quaternion: bias time constant in motion, '
              '0 = off', 's', min=0.0, max=10000.0, why=BIAS_TAU),
        Param('tau_motion_bias_min', d.tau_motion_bias_min, 'quaternion: starting motion-bias '
              'time constant while the bias is unknown (not calibrated, no rest seen)', 's',
              min=0.5, max=10000.0, why='at least 0.5 s: a faster one learns motion as bias'),
        Param('rest_th_gyr', d.rest_th_gyr, 'quaternion: rest detection gyro threshold',
              'rad/s', min=0.0, max=math.radians(10.0), why=MOTION),
        Param('rest_th_acc', d.rest_th_acc, 'quaternion: rest detection accelerometer threshold',
              'm/s²', min=0.0, max=2.0, why='at most 2 m/s² (0.2 g) from gravity: beyond it an '
              'accelerating vehicle counts as at rest'),
        Param('rest_min_t', d.rest_min_t, 'quaternion: time below both thresholds before rest',
              's', min=0.0, max=60.0, why=WAIT),
        Param('bias_clip', d.bias_clip, 'quaternion: largest gyro bias estimated', 'rad/s',
              min=0.0, max=math.radians(20.0), why='at most the MPU6050\'s largest zero-rate '
              'offset before calibration, ±20 °/s (datasheet)'),
        Param('acc_reject', d.acc_reject, 'quaternion: skip accelerometer spikes deviating from '
              'g by more than this, 0 = off', 'm/s²', min=0.0, max=100.0,
              why='0 = off; a deviation beyond 10 g rejects nothing a flying vehicle feels'),
        Param('reject_max_t', d.reject_max_t, 'quaternion: longest stretch of spike rejection',
              's', min=0.0, max=10.0, why='a stretch of gyro-only estimation: 10 s at most'),
        Param('vqf_tau_acc', d.vqf_tau_acc, 'vqf: accelerometer time constant', 's',
              min=0.05, max=100.0, why=TAU),
        Param('max_gap', d.max_gap, 'largest stamp step that continues the timeline; a stamp '
              'further ahead (or backwards) is dropped, 3 consistent ones resynchronise',
              's', min=1e-4, max=1.0, why='at most 1 s: one gyro sample integrated over a longer '
              'step (357 periods at 2.8 ms) is not an estimate'),
        Param('recovery_time', d.recovery_time, 'unreliable this long after a resync or an '
              'unusable or saturated gyro sample', 's', min=0.0, max=60.0, why=WAIT),
        Param('acc_full_scale_g', d.acc_full_scale_g, 'accelerometer full scale: an axis within '
              '0.1 % of it is saturated (used as read, flagged), beyond 1.05 times it is not a '
              'reading (not used)', 'g', min=2.0, max=32.0, why='the MPU6050 offers ±2, 4, 8 '
              'and 16 g; up to 32 g for wider IMUs (±30 g: ICM-20649)'),
        Param('gyro_full_scale_dps', d.gyro_full_scale_dps, 'gyro full scale: an axis within '
              '0.1 % of it is saturated (integrated as read, flagged), beyond 1.05 times it is '
              'not a reading (not integrated)', 'deg/s', min=250.0, max=4000.0,
              why='the MPU6050 offers ±250, 500, 1000 and 2000 °/s; up to 4000 °/s for wider '
              'IMUs (ICM-20649)'),
        Param('orientation_stddev', d.orientation_stddev, 'roll/pitch standard deviation when '
              'all is well', 'rad', min=math.radians(0.1), max=math.radians(15.0),
              why='at least 0.1°: the best filters here err by 0.5° RMS on real data (BROAD), a '
              'smaller one claims what no estimate achieves; at most 15°, the largest '
              'max_attitude_stddev the mixer arms with'),
        Param('tilt_drift_rate', d.tilt_drift_rate, 'gyro drift: growth of the roll/pitch stddev '
              'part per second of gyro-only propagation', 'rad/s', min=1e-4, max=1.0,
              why='above 0, which would never call a gyro-only estimate unreliable; at most '
              '1 rad/s'),
        Param('max_tilt_stddev', d.max_tilt_stddev, 'the estimate is unreliable (WARN on '
              '/diagnostics) while the roll/pitch stddev (the covariance\'s) exceeds this', 'rad',
              min=1e-5, max=math.pi / 2,
              why='below the smallest floor orientation_stddev (1e-5 rad) every estimate would be '
              'unreliable; a tilt stddev of pi/2 (90°) says nothing about the tilt'),
        Param('yaw_drift_rate', d.yaw_drift_rate, 'growth of the yaw stddev (no magnetometer)',
              'rad/s', min=0.0, max=1.0, why='a growth rate of at most 1 rad/s'),
    ]


class AttitudeEstimatorNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__('attitude_estimator', **node_kwargs)
        self.structural = Parameters(self, structural_specs())
        self.params = Parameters(self, tunable_specs(), self._on_change)
        values = dict(self.structural.values)
        values.update(self.params.values)
        values.pop('lockstep')
        self.frame_id = values.pop('frame_id')
        self.imu_frame_id = values.pop('imu_frame_id')
        values['mounting_rpy'] = tuple(values['mounting_rpy'])
        try:
            self.core = AttitudeEstimator(EstimatorConfig(**values))
        except (ImportError, ValueError) as exc:
            raise ConfigError(f'attitude_estimator: {exc}') from None
        load_kernels_later(self, self._warm_kernels)
        self.cached = None
        self._cov_memo = {}
        self.shell_counts = {'undecodable': 0, 'wrong_frame': 0}
        self._wrong_frame_seen = ''
        self._wrong_frame_reported = 0
        qos = loop_qos(self.structural['lockstep'])
        self.pub_imu = local_bus.publisher(self, Imu, 'imu/data', qos)
        self.pub_att = local_bus.publisher(self, Vector3Stamped, 'attitude', qos)
        sub = local_bus.subscription(self, Imu, 'imu/data_raw', cdr.taking(
            cdr.decode_imu, self._on_imu, self.shell_counts), qos)
        self.diagnostics = Diagnostics(self, 'imu')
        self.diagnostics.add('attitude', self._status)
        self.sole = SolePublisherCheck(self, self.diagnostics, (), {'imu/data_raw': sub})

    def _warm_kernels(self):
        load_kernels(self.core.config)
        quat_to_rpy(1.0, 0.0, 0.0, 0.0)  # the shell's own kernel

    def _on_change(self, changed):
        self.core.reconfigure(**changed)

    def _on_imu(self, msg):
        if msg.frame_id != self.imu_frame_id:
            self.shell_counts['wrong_frame'] += 1
            self._wrong_frame_seen = msg.frame_id
        status, est = self.core.process(msg.stamp_ns, msg.angular_velocity,
                                        msg.linear_acceleration)
        if status == 'repeat':
            if self.cached is not None:
                self.pub_imu.publish(self.cached[0])
                self.pub_att.publish(self.cached[1])
            return
        if status != 'ok':
            return
        w, x, y, z = est.quaternion
        out = cdr.encode_imu(msg.stamp_ns, self.frame_id, (x, y, z, w),
                             est.orientation_covariance, est.angular_velocity,
                             self._rotated(msg.angular_velocity_covariance),
                             est.linear_acceleration,
                             self._rotated(msg.linear_acceleration_covariance))
        att = cdr.encode_vector3_stamped(msg.stamp_ns, self.frame_id, *quat_to_rpy(*est.quaternion))
        self.pub_imu.publish(out)
        self.pub_att.publish(att)
        self.cached = (out, att)

    def _rotated(self, cov):
        """``cov`` (imu_link) in base_link; the noise model rarely changes, so remembered."""
        out = self._cov_memo.get(cov)
        if out is None:
            if len(self._cov_memo) > 16:
                self._cov_memo.clear()
            out = self._cov_memo[cov] = rotate_covariance(self.core.mounting_quaternion(), cov)
        return out

    def _status(self):
        peak = self.core.tilt_stddev_peak()  # since the last report; status() starts anew
        code, message = self.core.status()
        wrong = self.shell_counts['wrong_frame']
        if wrong > self._wrong_frame_reported:
            note = (f'{wrong - self._wrong_frame_reported} samples on imu/data_raw in frame '
                    f'{self._wrong_frame_seen!r}, expected {self.imu_frame_id!r}')
            message = note if code == 0 else f'{message}; {note}'
            code = max(code, 1)
            self._wrong_frame_reported = wrong
        level = (OK, WARN, ERROR)[code]
        c = self.core
        bias = c.filter.bias if c.filter is not None else c.bias
        dt = c.sample_period()
        values = {'method': c.config.method,
                  'calibrated': c.calibrated,
                  'bias_dps': ' '.join(f'{v / _DEG:.3f}' for v in bias),
                  'sample_rate_hz': f'{1.0 / dt:.1f}' if dt > 0 else '0',
                  'gyro_only_s': f'{c.gyro_only_time:.3f}',
                  'tilt_stddev_deg': f'{c.tilt_stddev() / _DEG:.2f}',
                  'tilt_stddev_peak_deg': f'{peak / _DEG:.2f}'}
        values.update(c.counts)
        values.update(self.shell_counts)
        if self._wrong_frame_seen:
            values['wrong_frame_id'] = self._wrong_frame_seen
        return level, message, values


def main(args=None):
    run_node(AttitudeEstimatorNode, args)
