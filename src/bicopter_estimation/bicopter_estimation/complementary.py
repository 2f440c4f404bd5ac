"""The paper's complementary filter (``eq2w17``–``eq2w19``), as the equations intend.

Per axis, roll and pitch: the accelerometer angle goes through the RC low-pass filter of ``eq2w18``
and the integrated gyro angle through the RC high-pass filter of ``eq2w19``; the estimate is their
sum. Both use the same cut-off ``fc`` (RC = 1/(2π fc)) and the measured ΔT of each sample:

- LPF: ``y_i = α x_i + (1 − α) y_{i−1}``, ``α = ΔT / (RC + ΔT)``;
- HPF, derived from the RC equation ``y = RC (dx/dt − dy/dt)``:
  ``y_i = RC / (RC + ΔT) · (y_{i−1} + x_i − x_{i−1})`` (the paper's middle line swaps the
  coefficient and its last line reuses the LPF's α; see docs/paper_decisions/estimation.md).

Since ``x_i − x_{i−1}`` of the integrated gyro is ``ω ΔT``, the sum is the classic
``θ_i = (1 − α)(θ_{i−1} + ω ΔT) + α θ_acc``. Yaw comes from the gyro alone.

Angles are REP-103 ZYX Euler angles of the body (FLU) in the world (ENU): roll from
``atan2(a_y, a_z)``, pitch from ``atan2(−a_x, √(a_y² + a_z²))``. The paper feeds the body rates
straight into the angles (``euler_kinematics=False``); with ``True`` the body rates are converted
to Euler-angle rates first, which is correct away from small angles but singular at ±90° pitch —
the Euler-angle form is the weakness this filter is kept for, as a baseline.
"""

import math

from .quaternion import from_euler_zyx

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def _wrap_near(angle, reference):
    """``angle`` shifted by multiples of 2π to lie within π of ``reference``."""
    d = angle - reference
    if d > _PI or d < -_PI:
        angle -= _TWO_PI * round(d / _TWO_PI)
    return angle


def _wrap(angle):
    return (angle + _PI) % _TWO_PI - _PI


class ComplementaryFilter:
    """Roll/pitch LPF(accelerometer angle) + HPF(integrated gyro), yaw integrated gyro.

    ``cutoff_hz`` is the common cut-off of both filters (Hz); ``euler_kinematics`` chooses body
    rates (paper) or Euler-angle rates for the gyro integration.
    """

    def __init__(self, cutoff_hz=1.0, euler_kinematics=False):
        if not cutoff_hz > 0.0:
            raise ValueError('cutoff_hz must be > 0')
        self.cutoff_hz = float(cutoff_hz)
        self.euler_kinematics = bool(euler_kinematics)
        self.bx = self.by = self.bz = 0.0
        self.reset()

    def reset(self, keep_bias=True):
        """Forget the attitude; the next sample starts it from the accelerometer."""
        if not keep_bias:
            self.bx = self.by = self.bz = 0.0
        self.low = [0.0, 0.0]    # LPF outputs (roll, pitch) of the accelerometer angles
        self.high = [0.0, 0.0]   # HPF outputs (roll, pitch) of the integrated gyro angles
        self.roll = self.pitch = self.yaw = 0.0
        self.initialized = False
        self.acc_used = False

    def set_bias(self, bx, by, bz):
        """Gyro bias (rad/s) subtracted from every sample."""
        self.bx, self.by, self.bz = float(bx), float(by), float(bz)

    @property
    def bias(self):
        return self.bx, self.by, self.bz

    @property
    def quaternion(self):
        """Body→world ``(w, x, y, z)`` of the current roll, pitch and yaw."""
        return from_euler_zyx(self.roll, self.pitch, self.yaw)

    @staticmethod
    def accelerometer_angles(fx, fy, fz):
        """REP-103 ``(roll, pitch)`` (rad) of a resting accelerometer reading."""
        return math.atan2(fy, fz), math.atan2(-fx, math.sqrt(fy * fy + fz * fz))

    def start(self, fx, fy, fz, dt=None):
        """Initial roll and pitch from the accelerometer, yaw 0."""
        r, p = self.accelerometer_angles(fx, fy, fz)
        self.low = [r, p]
        self.high = [0.0, 0.0]
        self.roll, self.pitch, self.yaw = r, p, 0.0
        self.initialized = True

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        """One sample: gyro rad/s, accelerometer m/s², ΔT s.

        ``acc_ok=False``: pure gyro propagation (α = 0 for this sample: the LPF holds and the HPF
        passes the whole gyro increment), so the estimate is not pulled towards an older
        accelerometer angle.
        """
        if not self.initialized:
            self.start(fx, fy, fz)
        rc = 1.0 / (_TWO_PI * self.cutoff_hz)
        alpha = dt / (rc + dt) if acc_ok else 0.0
        self.acc_used = bool(acc_ok)
        p, q, r = wx - self.bx, wy - self.by, wz - self.bz
        if self.euler_kinematics:
            sr, cr = math.sin(self.roll), math.cos(self.roll)
            cp = math.cos(self.pitch)
            cp = cp if abs(cp) > 1e-6 else math.copysign(1e-6, cp)
            tp = math.sin(self.pitch) / cp
            rates = (p + (q * sr + r * cr) * tp, q * cr - r * sr)
            yaw_rate = (q * sr + r * cr) / cp
        else:
            rates = (p, q)
            yaw_rate = r
        if acc_ok:
            acc = self.accelerometer_angles(fx, fy, fz)
        for i in (0, 1):
            # HPF on the integrated gyro angle: x_i − x_{i−1} = rate·ΔT.
            self.high[i] = (1.0 - alpha) * (self.high[i] + rates[i] * dt)
            if acc_ok:
                x = _wrap_near(acc[i], self.low[i])
                self.low[i] = alpha * x + (1.0 - alpha) * self.low[i]
        self.low[0] = _wrap(self.low[0])
        self.roll = _wrap(self.low[0] + self.high[0])
        self.pitch = self.low[1] + self.high[1]
        self.yaw = _wrap(self.yaw + yaw_rate * dt)
