"""Node ``imu``: the MPU6050 as a ROS node (thin shell around :mod:`.mpu6050`).

Subscribes ``sim/imu_ideal`` (true specific force and rates in base_link at the physics rate);
messages travel as CDR bytes both ways (:mod:`bicopter_common.cdr`: no rclpy message objects);
feeds every message to the chip model and publishes one ``imu/data_raw`` sample (REP-145: frame
``imu_link``, ``orientation_covariance[0] = -1``, covariances from the noise model) each time an
input's stamp is a multiple of ``imu_period`` (the plant stamps its substeps on that grid), stamped
with that input's stamp; a lost boundary input costs that one sample (counted as missed).

Repeated stamps are idempotent (docs/lockstep.md): an input stamped like the one that produced the
last sample re-publishes that sample unchanged (no state change, no random numbers); an input with
an older stamp (the rest of a re-sent step, or an out-of-order delivery) is dropped and counted.
``/diagnostics`` says ERROR (task ``input publishers``) while ``sim/imu_ideal`` has more than one
publisher (:mod:`bicopter_common.sole_publisher`: a second plant).
"""

import math

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import Imu

from bicopter_common import cdr, diagnostics as diag, local_bus
from bicopter_common.node_main import load_kernels_later, run_node
from bicopter_common.params import ConfigError, Param, Parameters
from bicopter_common.physics import GRAVITY
from bicopter_common.qos import SENSOR, like, loop_qos
from bicopter_common.sole_publisher import SolePublisherCheck

from .mpu6050 import Mpu6050, Mpu6050Config, load_kernels

TOLERANCE_NS = 1000  # stamps within 1 µs of a period boundary count as on it
SENSOR_DEEP = like(SENSOR, 100)


def _rpy(value):
    if len(value) != 3 or not all(math.isfinite(v) for v in value):
        return f'mounting_rpy must be three finite angles (rad), got {list(value)}'
    return None


#: Why the ranges are what they are (shown in the descriptors and in every refusal).
IMU_PERIOD = ('1 ms, the fastest the MPU6050 samples its accelerometer (1 kHz), to 20 ms (the '
              'plant\'s imu_period range)')
REGISTER = 'the values the MPU6050\'s register field takes (datasheet)'
NOISE = ('0 (ideal) to about 100× the datasheet\'s figure (gyro 0.005 °/s/√Hz, accelerometer '
         '400 µg/√Hz): a noisier part is broken')
WALK = '0 (none) to 100× the default drift: a bias drifting faster is a failing part'


def _noise(name, default, description, unit, datasheet):
    return Param(name, default, description, unit, min=0.0, max=100.0 * datasheet,
                 read_only=True, why=NOISE)


_D = Mpu6050Config()
SPECS = [
    Param('imu_period', 0.0028, 'sample period of imu/data_raw (the paper: 2.8 ms = 357 Hz)', 's',
          min=0.001, max=0.02, read_only=True, why=IMU_PERIOD),
    Param('frame_id', 'imu_link', 'frame of imu/data_raw', read_only=True),
    Param('mounting_rpy', [0.0, 0.0, 0.0], 'orientation (roll, pitch, yaw) of imu_link in '
          'base_link; the estimator reads the same value to undo it', 'rad', check=_rpy,
          read_only=True, why='three finite angles'),
    Param('gyro_fs_sel', _D.gyro_fs_sel, 'GYRO_CONFIG FS_SEL: 0..3 = ±250, 500, 1000, 2000 °/s',
          min=0, max=3, read_only=True, why=REGISTER),
    Param('accel_afs_sel', _D.accel_afs_sel, 'ACCEL_CONFIG AFS_SEL: 0..3 = ±2, 4, 8, 16 g',
          min=0, max=3, read_only=True, why=REGISTER),
    Param('dlpf_cfg', _D.dlpf_cfg, 'CONFIG DLPF_CFG: 0..6 = 260, 184, 94, 44, 21, 10, 5 Hz',
          min=0, max=6, read_only=True, why=REGISTER),
    _noise('gyro_noise_density', _D.gyro_noise_density, 'gyro white-noise density', 'rad/s/√Hz',
           math.radians(0.005)),
    _noise('accel_noise_density', _D.accel_noise_density, 'accelerometer white-noise density',
           'm/s²/√Hz', 400e-6 * GRAVITY),
    Param('gyro_bias_sigma', _D.gyro_bias_sigma, 'gyro turn-on bias, 1σ per axis', 'rad/s',
          min=0.0, max=math.radians(20.0), read_only=True, why='0 to the datasheet\'s largest '
          'zero-rate offset, ±20 °/s'),
    Param('accel_bias_sigma', _D.accel_bias_sigma, 'accelerometer turn-on bias, 1σ per axis',
          'm/s²', min=0.0, max=1.0, read_only=True, why='0 to about the datasheet\'s zero-g '
          'tolerance, ±80 mg (0.78 m/s², z axis)'),
    Param('gyro_bias_walk', _D.gyro_bias_walk, 'gyro bias random walk', 'rad/s/√s',
          min=0.0, max=100.0 * _D.gyro_bias_walk, read_only=True, why=WALK),
    Param('accel_bias_walk', _D.accel_bias_walk, 'accelerometer bias random walk', 'm/s²/√s',
          min=0.0, max=100.0 * _D.accel_bias_walk, read_only=True, why=WALK),
    Param('seed', 1, 'seed of the sensor noise and biases', min=0, read_only=True,
          why='any non-negative integer (numpy\'s seeds are non-negative)'),
    Param('lockstep', False, 'lockstep clock mode: reliable loop topics', read_only=True),
]


class ImuNode(Node):
    """The ``imu`` executable."""

    def __init__(self, **node_kwargs):
        super().__init__('imu', **node_kwargs)
        self.params = Parameters(self, SPECS)
        prm = self.params
        cfg = Mpu6050Config(
            gyro_fs_sel=prm['gyro_fs_sel'], accel_afs_sel=prm['accel_afs_sel'],
            dlpf_cfg=prm['dlpf_cfg'], gyro_noise_density=prm['gyro_noise_density'],
            accel_noise_density=prm['accel_noise_density'],
            gyro_bias_sigma=prm['gyro_bias_sigma'], accel_bias_sigma=prm['accel_bias_sigma'],
            gyro_bias_walk=prm['gyro_bias_walk'], accel_bias_walk=prm['accel_bias_walk'],
            mounting_rpy=tuple(prm['mounting_rpy']))
        reason = cfg.reason_to_reject()
        if reason:
            raise ConfigError(reason)
        self.model = Mpu6050(cfg, np.random.default_rng(prm['seed']))
        load_kernels_later(self, lambda: load_kernels(cfg))
        self.period_ns = round(prm['imu_period'] * 1e9)
        self.frame_id = prm['frame_id']
        self._last_in = None
        self._next_k = None  # index of the next period boundary to sample
        self._cached = None  # (input stamp ns, message)
        self._cov_dt = None
        self.counts = {'inputs': 0, 'samples': 0, 'repeats': 0, 'old_stamps': 0, 'bad_inputs': 0,
                       'missed_samples': 0}
        qos = loop_qos(prm['lockstep'])
        self.pub = local_bus.publisher(self, Imu, 'imu/data_raw', qos)
        # sensor QoS with a deeper queue: the plant sends N substeps per period in one burst
        in_qos = qos if prm['lockstep'] else SENSOR_DEEP
        sub = local_bus.subscription(
            self, Imu, 'sim/imu_ideal', cdr.taking(cdr.decode_imu, self._on_ideal, self.counts,
                                                   'bad_inputs'), in_qos)
        self.diagnostics = diag.Diagnostics(self, 'sim', 1.0)
        self.diagnostics.add('mpu6050', self._diag)
        self.sole = SolePublisherCheck(self, self.diagnostics, (), {'sim/imu_ideal': sub})
        self.get_logger().info(
            f'imu: MPU6050 ±{[250, 500, 1000, 2000][cfg.gyro_fs_sel]} °/s, '
            f'±{[2, 4, 8, 16][cfg.accel_afs_sel]} g, DLPF {cfg.gyro_bandwidth:.0f} Hz, '
            f'sample every {prm["imu_period"] * 1e3:.2f} ms')

    def _on_ideal(self, msg):
        stamp = msg.stamp_ns
        if self._last_in is not None and stamp <= self._last_in:
            if self._cached is not None and stamp == self._cached[0]:
                self.counts['repeats'] += 1
                self.pub.publish(self._cached[1])
            else:
                self.counts['old_stamps'] += 1
            return
        f, g = msg.linear_acceleration, msg.angular_velocity
        if not all(math.isfinite(v) for v in f + g):
            self.counts['bad_inputs'] += 1
            return
        self.counts['inputs'] += 1
        dt = 0.0 if self._last_in is None else (stamp - self._last_in) * 1e-9
        self._last_in = stamp
        self.model.update(f, g, dt)
        if dt > 0 and dt != self._cov_dt:
            self._cov_dt = dt
            self._cov = self.model.covariances(dt)
        # sample on the grid of periods only; a lost boundary input costs that sample
        k, off = divmod(stamp + TOLERANCE_NS, self.period_ns)
        if off > 2 * TOLERANCE_NS:
            return
        if self._next_k is not None and k > self._next_k:
            self.counts['missed_samples'] += k - self._next_k
        self._next_k = k + 1
        acc, gyro = self.model.read()
        if self._cov_dt is None:  # first sample: assume one input per period
            self._cov_dt = self.period_ns * 1e-9
            self._cov = self.model.covariances(self._cov_dt)
        va, vg = self._cov
        out = cdr.encode_imu(stamp, self.frame_id, cdr.IDENTITY_XYZW,
                             cdr.ORIENTATION_NOT_PROVIDED, gyro, cdr.diagonal_covariance(vg),
                             acc, cdr.diagonal_covariance(va))
        self._cached = (stamp, out)
        self.counts['samples'] += 1
        self.pub.publish(out)

    def _diag(self):
        c = dict(self.counts)
        b = self.model
        c['gyro_bias_rad_s'] = ' '.join(f'{v:.5f}' for v in b.gyro_bias)
        if self.counts['inputs'] == 0:
            return diag.STALE, 'no sim/imu_ideal received yet', c
        if self.counts['bad_inputs']:
            return diag.WARN, f'{self.counts["bad_inputs"]} non-finite input(s) dropped', c
        if self.counts['samples'] == 0:
            return diag.WARN, ('inputs arrive but none on the imu_period grid: imu_period must '
                               "be a multiple of the plant's"), c
        return diag.OK, 'ok', c


def main(args=None):
    run_node(ImuNode, args)
