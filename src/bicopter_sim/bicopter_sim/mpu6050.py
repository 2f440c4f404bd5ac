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

from .rigid_body import rpy_to_matrix, rotate_t

G0 = 9.80665  # m/s² per g, the datasheet's unit
DEG = math.pi / 180.0

GYRO_FULL_SCALE_DPS = (250.0, 500.0, 1000.0, 2000.0)
GYRO_LSB_PER_DPS = (131.0, 65.5, 32.8, 16.4)
ACCEL_FULL_SCALE_G = (2.0, 4.0, 8.0, 16.0)
ACCEL_LSB_PER_G = (16384.0, 8192.0, 4096.0, 2048.0)
DLPF_ACCEL_HZ = (260.0, 184.0, 94.0, 44.0, 21.0, 10.0, 5.0)
DLPF_GYRO_HZ = (256.0, 188.0, 98.0, 42.0, 20.0, 10.0, 5.0)
_POLE_FACTOR = 1.0 / math.sqrt(math.sqrt(2.0) - 1.0)  # two equal poles: −3 dB at f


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


def _pole(bandwidth_hz, dt):
    """Coefficient a of y ← a·y + (1 − a)·x for one of the two DLPF poles at step ``dt``."""
    return math.exp(-2.0 * math.pi * bandwidth_hz * _POLE_FACTOR * dt)


class Mpu6050:
    """One simulated MPU6050. ``config``: :class:`Mpu6050Config`; ``rng``:
    ``numpy.random.Generator`` (noise, turn-on bias, bias walk).

    Feed every physics sample with :meth:`update`; take the chip's reading with :meth:`read`.
    """

    def __init__(self, config=None, rng=None):
        self.config = config or Mpu6050Config()
        reason = self.config.reason_to_reject()
        if reason:
            raise ValueError(reason)
        if rng is None:
            raise ValueError('Mpu6050 needs an rng (numpy.random.Generator)')
        self.rng = rng
        c = self.config
        self._R = rpy_to_matrix(*c.mounting_rpy)
        b = rng.standard_normal(6).tolist()
        self.gyro_bias = [c.gyro_bias_sigma * v for v in b[:3]]
        self.accel_bias = [c.accel_bias_sigma * v for v in b[3:]]
        self._state = None  # 12 filter states: accel (pole 1, pole 2) × 3, gyro × 3
        self._coef_dt = None
        self._buf = []
        self._i = 0
        self._since_read = 0.0

    def _normals(self, n):
        if self._i + n > len(self._buf):
            self._buf = self.rng.standard_normal(6000).tolist()
            self._i = 0
        i = self._i
        self._i = i + n
        return self._buf[i:i + n]

    def to_imu_frame(self, v):
        """A base_link vector in imu_link (v_imu = Rᵀ·v)."""
        return rotate_t(self._R, v[0], v[1], v[2])

    def update(self, specific_force, omega, dt):
        """Feed one true sample (base_link: specific force m/s², rates rad/s) lasting ``dt`` s.

        The first sample initialises the filters as if the chip had been at that input for long.
        """
        c = self.config
        f = rotate_t(self._R, specific_force[0], specific_force[1], specific_force[2])
        w = rotate_t(self._R, omega[0], omega[1], omega[2])
        if self._state is None:
            self._state = [f[0], f[0], f[1], f[1], f[2], f[2],
                           w[0], w[0], w[1], w[1], w[2], w[2]]
            return
        if dt <= 0:
            return
        if self._coef_dt != dt:
            self._coef_dt = dt
            self._aa = _pole(c.accel_bandwidth, dt)
            self._ag = _pole(c.gyro_bandwidth, dt)
            self._sa = c.accel_noise_density * math.sqrt(0.5 / dt)
            self._sg = c.gyro_noise_density * math.sqrt(0.5 / dt)
        n = self._normals(6)
        s = self._state
        aa, ag, sa, sg = self._aa, self._ag, self._sa, self._sg
        for i in range(3):
            x = f[i] + sa * n[i]
            j = 2 * i
            s[j] = aa * s[j] + (1.0 - aa) * x
            s[j + 1] = aa * s[j + 1] + (1.0 - aa) * s[j]
            x = w[i] + sg * n[3 + i]
            j = 6 + 2 * i
            s[j] = ag * s[j] + (1.0 - ag) * x
            s[j + 1] = ag * s[j + 1] + (1.0 - ag) * s[j]
        self._since_read += dt

    def read(self):
        """The chip's reading now: (accel m/s², gyro rad/s) in imu_link, as 3-tuples.

        Advances the bias random walk by the time since the last read.
        """
        if self._state is None:
            raise RuntimeError('Mpu6050.read before any update')
        c = self.config
        t = self._since_read
        self._since_read = 0.0
        if t > 0 and (c.gyro_bias_walk > 0 or c.accel_bias_walk > 0):
            n = self._normals(6)
            r = math.sqrt(t)
            for i in range(3):
                self.gyro_bias[i] += c.gyro_bias_walk * r * n[i]
                self.accel_bias[i] += c.accel_bias_walk * r * n[3 + i]
        s = self._state
        acc = tuple(_register(s[2 * i + 1] + self.accel_bias[i], c.accel_lsb, c.quantize)
                    for i in range(3))
        gyro = tuple(_register(s[7 + 2 * i] + self.gyro_bias[i], c.gyro_lsb, c.quantize)
                     for i in range(3))
        return acc, gyro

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
        return (c.accel_noise_density * white * _cascade_gain(_pole(c.accel_bandwidth, dt)),
                c.gyro_noise_density * white * _cascade_gain(_pole(c.gyro_bandwidth, dt)))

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


def _register(value, lsb, quantize):
    """A value as the 16-bit register holds it (saturated at −32768…32767 LSB), back in SI."""
    if not quantize:
        top = 32767 * lsb
        return top if value > top else (-32768 * lsb if value < -top else value)
    n = round(value / lsb)
    n = 32767 if n > 32767 else (-32768 if n < -32768 else n)
    return n * lsb
