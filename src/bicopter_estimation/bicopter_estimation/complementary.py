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

import numpy as np

from bicopter_common.jit import kernel, state_field
from bicopter_common.rotations import quat_from_rpy

_PI = math.pi
_TWO_PI = 2.0 * math.pi
# the state array: settings, bias, LPF and HPF outputs, angles, flags
(C_CUTOFF, C_EULER, C_BIAS, C_LOW, C_HIGH, C_ROLL, C_PITCH, C_YAW, C_INITIALIZED,
 C_ACC_USED) = (0, 1, 2, 5, 7, 9, 10, 11, 12, 13)
NCF = 14


@kernel
def _wrap_near(angle, reference):
    """``angle`` shifted by multiples of 2π to lie within π of ``reference``."""
    d = angle - reference
    if d > _PI or d < -_PI:
        angle -= _TWO_PI * np.rint(d / _TWO_PI)  # rounded half to even, as Python's round
    return angle


@kernel
def _wrap(angle):
    return (angle + _PI) % _TWO_PI - _PI


@kernel
def accelerometer_angles(fx, fy, fz):
    """REP-103 ``(roll, pitch)`` (rad) of a resting accelerometer reading."""
    return math.atan2(fy, fz), math.atan2(-fx, math.sqrt(fy * fy + fz * fz))


@kernel
def cf_reset(c, keep_bias):
    """Forget the attitude; the next sample starts it from the accelerometer."""
    if not keep_bias:
        c[C_BIAS] = c[C_BIAS + 1] = c[C_BIAS + 2] = 0.0
    c[C_LOW] = c[C_LOW + 1] = c[C_HIGH] = c[C_HIGH + 1] = 0.0
    c[C_ROLL] = c[C_PITCH] = c[C_YAW] = 0.0
    c[C_INITIALIZED] = 0.0
    c[C_ACC_USED] = 0.0


@kernel
def cf_start(c, fx, fy, fz):
    """Initial roll and pitch from the accelerometer, yaw 0."""
    r, p = accelerometer_angles(fx, fy, fz)
    c[C_LOW], c[C_LOW + 1] = r, p
    c[C_HIGH] = c[C_HIGH + 1] = 0.0
    c[C_ROLL], c[C_PITCH], c[C_YAW] = r, p, 0.0
    c[C_INITIALIZED] = 1.0


@kernel
def cf_quaternion(c):
    """Body→world ``(w, x, y, z)`` of the current roll, pitch and yaw."""
    return quat_from_rpy(c[C_ROLL], c[C_PITCH], c[C_YAW])


@kernel
def cf_update(c, wx, wy, wz, fx, fy, fz, dt, acc_ok):
    """One sample: gyro rad/s, accelerometer m/s², ΔT s.

    ``acc_ok=False``: pure gyro propagation (α = 0 for this sample: the LPF holds and the HPF
    passes the whole gyro increment), so the estimate is not pulled towards an older
    accelerometer angle.
    """
    if c[C_INITIALIZED] == 0.0:
        cf_start(c, fx, fy, fz)
    rc = 1.0 / (_TWO_PI * c[C_CUTOFF])
    alpha = dt / (rc + dt) if acc_ok else 0.0
    c[C_ACC_USED] = 1.0 if acc_ok else 0.0
    p, q, r = wx - c[C_BIAS], wy - c[C_BIAS + 1], wz - c[C_BIAS + 2]
    if c[C_EULER] != 0.0:
        sr, cr = math.sin(c[C_ROLL]), math.cos(c[C_ROLL])
        cp = math.cos(c[C_PITCH])
        cp = cp if abs(cp) > 1e-6 else math.copysign(1e-6, cp)
        tp = math.sin(c[C_PITCH]) / cp
        rates = (p + (q * sr + r * cr) * tp, q * cr - r * sr)
        yaw_rate = (q * sr + r * cr) / cp
    else:
        rates = (p, q)
        yaw_rate = r
    acc = (0.0, 0.0)
    if acc_ok:
        acc = accelerometer_angles(fx, fy, fz)
    for i in range(2):
        # HPF on the integrated gyro angle: x_i − x_{i−1} = rate·ΔT.
        c[C_HIGH + i] = (1.0 - alpha) * (c[C_HIGH + i] + rates[i] * dt)
        if acc_ok:
            x = _wrap_near(acc[i], c[C_LOW + i])
            c[C_LOW + i] = alpha * x + (1.0 - alpha) * c[C_LOW + i]
    c[C_LOW] = _wrap(c[C_LOW])
    c[C_ROLL] = _wrap(c[C_LOW] + c[C_HIGH])
    c[C_PITCH] = c[C_LOW + 1] + c[C_HIGH + 1]
    c[C_YAW] = _wrap(c[C_YAW] + yaw_rate * dt)


class ComplementaryFilter:
    """Roll/pitch LPF(accelerometer angle) + HPF(integrated gyro), yaw integrated gyro.

    ``cutoff_hz`` is the common cut-off of both filters (Hz); ``euler_kinematics`` chooses body
    rates (paper) or Euler-angle rates for the gyro integration. The Python face of the kernels
    above on the state array ``state`` (NCF,).
    """

    def __init__(self, cutoff_hz=1.0, euler_kinematics=False, state=None):
        if not cutoff_hz > 0.0:
            raise ValueError('cutoff_hz must be > 0')
        self.state = np.zeros(NCF) if state is None else state
        self.state[:] = 0.0
        self.cutoff_hz = float(cutoff_hz)
        self.euler_kinematics = bool(euler_kinematics)

    @classmethod
    def over(cls, state):
        """The filter whose state is the array ``state`` as it is (e.g. the estimator's)."""
        self = cls.__new__(cls)
        self.state = state[:NCF]
        return self

    cutoff_hz = state_field(C_CUTOFF)
    euler_kinematics = state_field(C_EULER, bool)
    bx, by, bz = (state_field(C_BIAS + j) for j in range(3))
    roll = state_field(C_ROLL)
    pitch = state_field(C_PITCH)
    yaw = state_field(C_YAW)
    initialized = state_field(C_INITIALIZED, bool)
    acc_used = state_field(C_ACC_USED, bool)

    @property
    def low(self):
        """LPF outputs (roll, pitch) of the accelerometer angles (rad)."""
        return self.state[C_LOW:C_LOW + 2].tolist()

    @property
    def high(self):
        """HPF outputs (roll, pitch) of the integrated gyro angles (rad)."""
        return self.state[C_HIGH:C_HIGH + 2].tolist()

    def reset(self, keep_bias=True):
        """Forget the attitude; the next sample starts it from the accelerometer."""
        cf_reset(self.state, bool(keep_bias))

    def set_bias(self, bx, by, bz):
        """Gyro bias (rad/s) subtracted from every sample."""
        self.state[C_BIAS:C_BIAS + 3] = (float(bx), float(by), float(bz))

    @property
    def bias(self):
        return self.bx, self.by, self.bz

    @property
    def quaternion(self):
        """Body→world ``(w, x, y, z)`` of the current roll, pitch and yaw."""
        return cf_quaternion(self.state)

    @staticmethod
    def accelerometer_angles(fx, fy, fz):
        """REP-103 ``(roll, pitch)`` (rad) of a resting accelerometer reading."""
        return accelerometer_angles(float(fx), float(fy), float(fz))

    def start(self, fx, fy, fz, dt=None):
        """Initial roll and pitch from the accelerometer, yaw 0."""
        cf_start(self.state, float(fx), float(fy), float(fz))

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        """One sample (:func:`cf_update`): gyro rad/s, accelerometer m/s², ΔT s."""
        cf_update(self.state, float(wx), float(wy), float(wz), float(fx), float(fy), float(fz),
                  float(dt), bool(acc_ok))
