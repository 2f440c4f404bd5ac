"""MPU6050 sensor model: what the chip reports for a true specific force and body rate.

Signal chain per input sample (the plant's physics rate), all in the ``imu_link`` frame:
    true value (base_link) → mounting rotation → + white noise (noise density) → digital low-pass
    filter (register DLPF_CFG) → at each read: + bias (turn-on + random walk) → quantisation to
    the LSB of the configured full scale → saturation at the 16-bit register limits.
Output in SI (m/s², rad/s), +g on z at rest (REP-145 raw).

Register settings, as on the chip: ``gyro_fs_sel`` (GYRO_CONFIG FS_SEL 0–3 = ±250, 500, 1000,
2000 °/s), ``accel_afs_sel`` (ACCEL_CONFIG AFS_SEL 0–3 = ±2, 4, 8, 16 g), ``dlpf_cfg`` (CONFIG
DLPF_CFG 0–6 = accel 260, 184, 94, 44, 21, 10, 5 Hz; gyro 256, 188, 98, 42, 20, 10, 5 Hz).
Defaults follow MultiWii 2.4's driver (±2000 °/s, ±8 g, DLPF_CFG 0).

The DLPF is modelled as two equal real poles placed so that the −3 dB point is the register's
bandwidth (poles at f/√(√2 − 1)); its group delay (0.205/f, e.g. 4.9 ms at 42 Hz) matches the
datasheet's 4.8 ms in the middle settings. Noise is added before the filter with the datasheet's
density (gyro 0.005 °/s/√Hz, accel 400 µg/√Hz) as a one-sided PSD, so the output noise is the
density shaped by the filter; :meth:`Mpu6050.noise_std` gives the resulting standard deviation.

``mounting_rpy`` = (roll, pitch, yaw) in rad of ``imu_link`` relative to ``base_link`` (ZYX, as a
URDF joint or a static transform base_link → imu_link): v_imu = Rᵀ·v_base. The attitude estimator
reads the same parameter to undo it.
"""

from dataclasses import dataclass, fields
import math

import numpy as np

from bicopter_common.physics import GRAVITY
from bicopter_common.rotations import rotate_t, rpy_to_matrix

from . import mpu6050_kernel as K
from .layout import (NQ, NS, Q_ACCEL_BANDWIDTH, Q_ACCEL_DENSITY, Q_ACCEL_LSB, Q_ACCEL_WALK,
                     Q_GYRO_BANDWIDTH, Q_GYRO_DENSITY, Q_GYRO_LSB, Q_GYRO_WALK, Q_MOUNT,
                     Q_QUANTIZE, S_ACCEL_BIAS, S_COEF_DT, S_GYRO_BIAS, S_STARTED)
from .noise import NormalStream

G0 = GRAVITY  # m/s² per g, the datasheet's unit
DEG = math.pi / 180.0

GYRO_FULL_SCALE_DPS = (250.0, 500.0, 1000.0, 2000.0)
GYRO_LSB_PER_DPS = (131.0, 65.5, 32.8, 16.4)
ACCEL_FULL_SCALE_G = (2.0, 4.0, 8.0, 16.0)
ACCEL_LSB_PER_G = (16384.0, 8192.0, 4096.0, 2048.0)
DLPF_ACCEL_HZ = (260.0, 184.0, 94.0, 44.0, 21.0, 10.0, 5.0)
DLPF_GYRO_HZ = (256.0, 188.0, 98.0, 42.0, 20.0, 10.0, 5.0)
NOISE_BLOCK = 6000  # standard normals drawn per numpy call


@dataclass(frozen=True)
class Mpu6050Config:
    """Register settings and noise figures. Units: rad/s and m/s² (densities per √Hz, random
    walks per √s); defaults are the datasheet's typical values and MultiWii's registers.

    ``quantize`` False skips the LSB rounding (for tests of the noise model alone).
    """

    gyro_fs_sel: int = 3
    accel_afs_sel: int = 2
    dlpf_cfg: int = 0
    gyro_noise_density: float = 0.005 * DEG  # rad/s/√Hz
    accel_noise_density: float = 400e-6 * G0  # m/s²/√Hz
    gyro_bias_sigma: float = 0.5 * DEG  # rad/s, turn-on bias per axis (1σ)
    accel_bias_sigma: float = 0.01 * G0  # m/s², turn-on bias per axis (1σ)
    gyro_bias_walk: float = 1e-4  # rad/s/√s
    accel_bias_walk: float = 1e-3  # m/s²/√s
    mounting_rpy: tuple = (0.0, 0.0, 0.0)
    quantize: bool = True

    def reason_to_reject(self):
        """Why this configuration is not a valid chip setting, or None."""
        if self.gyro_fs_sel not in range(4):
            return f'gyro_fs_sel must be 0..3 (±250..2000 °/s), got {self.gyro_fs_sel}'
        if self.accel_afs_sel not in range(4):
            return f'accel_afs_sel must be 0..3 (±2..16 g), got {self.accel_afs_sel}'
        if self.dlpf_cfg not in range(7):
            return f'dlpf_cfg must be 0..6 (260..5 Hz), got {self.dlpf_cfg}'
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.endswith(('density', 'sigma', 'walk')) and not (math.isfinite(v) and v >= 0):
                return f'{f.name} must be a finite number ≥ 0, got {v}'
        if len(self.mounting_rpy) != 3 or not all(math.isfinite(v) for v in self.mounting_rpy):
            return f'mounting_rpy must be three finite angles, got {self.mounting_rpy!r}'
        return None

    @property
    def gyro_lsb(self):
        """One gyro LSB in rad/s."""
        return DEG / GYRO_LSB_PER_DPS[self.gyro_fs_sel]

    @property
    def accel_lsb(self):
        """One accelerometer LSB in m/s²."""
        return G0 / ACCEL_LSB_PER_G[self.accel_afs_sel]

    @property
    def accel_bandwidth(self):
        return DLPF_ACCEL_HZ[self.dlpf_cfg]

    @property
    def gyro_bandwidth(self):
        return DLPF_GYRO_HZ[self.dlpf_cfg]


def sensor_params(config):
    """The parameter array (NQ,) of :mod:`.layout` for a :class:`Mpu6050Config`."""
    c = config
    q = np.zeros(NQ)
    q[Q_MOUNT:Q_MOUNT + 9] = rpy_to_matrix(*(float(v) for v in c.mounting_rpy))
    q[Q_ACCEL_BANDWIDTH] = c.accel_bandwidth
    q[Q_GYRO_BANDWIDTH] = c.gyro_bandwidth
    q[Q_ACCEL_DENSITY] = c.accel_noise_density
    q[Q_GYRO_DENSITY] = c.gyro_noise_density
    q[Q_GYRO_WALK] = c.gyro_bias_walk
    q[Q_ACCEL_WALK] = c.accel_bias_walk
    q[Q_ACCEL_LSB] = c.accel_lsb
    q[Q_GYRO_LSB] = c.gyro_lsb
    q[Q_QUANTIZE] = 1.0 if c.quantize else 0.0
    return q


def initial_sensor_state(config, rng):
    """The state array (NS,) of a chip just powered on: turn-on biases drawn from ``rng`` (six
    standard normals), filters not yet started."""
    s = np.zeros(NS)
    b = rng.standard_normal(6)
    s[S_GYRO_BIAS:S_GYRO_BIAS + 3] = config.gyro_bias_sigma * b[:3]
    s[S_ACCEL_BIAS:S_ACCEL_BIAS + 3] = config.accel_bias_sigma * b[3:]
    s[S_COEF_DT] = np.nan
    return s


class Mpu6050:
    """One simulated MPU6050. ``config``: :class:`Mpu6050Config`; ``rng``:
    ``numpy.random.Generator`` (noise, turn-on bias, bias walk).

    Feed every physics sample with :meth:`update`; take the chip's reading with :meth:`read`.
    The Python face of :mod:`.mpu6050_kernel`: ``s`` is the sensor's state array and ``q`` its
    parameter array (:mod:`.layout`), ``noise`` the stream of standard normals.
    """

    def __init__(self, config=None, rng=None):
        self.config = config or Mpu6050Config()
        reason = self.config.reason_to_reject()
        if reason:
            raise ValueError(reason)
        if rng is None:
            raise ValueError('Mpu6050 needs an rng (numpy.random.Generator)')
        self.rng = rng
        self.q = sensor_params(self.config)
        self.s = initial_sensor_state(self.config, rng)
        self.noise = NormalStream(rng, NOISE_BLOCK)
        self._out = np.empty(6)

    @property
    def gyro_bias(self):
        """Current gyro bias (imu_link, rad/s), a view of the state."""
        return self.s[S_GYRO_BIAS:S_GYRO_BIAS + 3]

    @property
    def accel_bias(self):
        """Current accelerometer bias (imu_link, m/s²), a view of the state."""
        return self.s[S_ACCEL_BIAS:S_ACCEL_BIAS + 3]

    def to_imu_frame(self, v):
        """A base_link vector in imu_link (v_imu = Rᵀ·v)."""
        return rotate_t(tuple(self.q[Q_MOUNT:Q_MOUNT + 9].tolist()), float(v[0]), float(v[1]),
                        float(v[2]))

    def update(self, specific_force, omega, dt):
        """Feed one true sample (base_link: specific force m/s², rates rad/s) lasting ``dt`` s.

        The first sample initialises the filters as if the chip had been at that input for long.
        """
        buf, i = self.noise.reserve(6)
        f, w = specific_force, omega
        i = K.update(self.s, self.q, float(f[0]), float(f[1]), float(f[2]), float(w[0]),
                     float(w[1]), float(w[2]), float(dt), buf, i)
        self.noise.advance(i)

    def read(self):
        """The chip's reading now: (accel m/s², gyro rad/s) in imu_link, as 3-tuples.

        Advances the bias random walk by the time since the last read.
        """
        if self.s[S_STARTED] == 0.0:
            raise RuntimeError('Mpu6050.read before any update')
        buf, i = self.noise.reserve(6)
        self.noise.advance(K.read(self.s, self.q, buf, i, self._out))
        v = self._out.tolist()
        return tuple(v[:3]), tuple(v[3:])

    def to_counts(self, acc, gyro):
        """A reading (SI, as from :meth:`read`) as the chip's signed 16-bit register counts:
        (ax, ay, az, gx, gy, gz) ints at the configured full scales."""
        c = self.config
        out = []
        for values, lsb in ((acc, c.accel_lsb), (gyro, c.gyro_lsb)):
            for v in values:
                n = round(v / lsb)
                out.append(32767 if n > 32767 else (-32768 if n < -32768 else n))
        return tuple(out)

    def noise_std(self, dt):
        """Standard deviation (accel m/s², gyro rad/s) of the filtered white noise, one axis, for
        input samples ``dt`` apart (exact for the discrete filter, stationary)."""
        c = self.config
        white = math.sqrt(0.5 / dt)
        return (c.accel_noise_density * white * _cascade_gain(K.pole(c.accel_bandwidth, dt)),
                c.gyro_noise_density * white * _cascade_gain(K.pole(c.gyro_bandwidth, dt)))

    def covariances(self, dt):
        """Diagonal variances (accel (m/s²)², gyro (rad/s)²) of the reading's noise: filtered
        white noise plus quantisation (LSB²/12)."""
        sa, sg = self.noise_std(dt)
        c = self.config
        qa = c.accel_lsb ** 2 / 12 if c.quantize else 0.0
        qg = c.gyro_lsb ** 2 / 12 if c.quantize else 0.0
        return sa * sa + qa, sg * sg + qg


def _cascade_gain(a):
    """√(Σ h²) of two cascaded y ← a·y + (1 − a)·x filters (white-noise gain)."""
    # H(z) = (1−a)²/(1 − a z⁻¹)²: Σ h_k² = (1−a)⁴·(1 + a²)/(1 − a²)³
    return math.sqrt((1 - a) ** 4 * (1 + a * a) / (1 - a * a) ** 3)


def load_kernels(config=None):
    """A throwaway chip fed and read once: its compiled kernels load now (from the JIT cache, or
    compile on a first run), not on a first sample; its own generator leaves a run's random
    numbers untouched."""
    chip = Mpu6050(config, np.random.default_rng(0))
    for _ in range(2):
        chip.update((0.0, 0.0, G0), (0.0, 0.0, 0.0), 0.0007)
    chip.read()
    chip.covariances(0.0028)
