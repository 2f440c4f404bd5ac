"""The ``vqf`` package (Laidig & Seel's VQF, 6-D) behind the common filter interface.

VQF works at a fixed sample time: it is taken from ``sample_time`` or, when that is 0, from the
``dt`` of the first update (the estimator node passes the nominal period of its stamps). A later
step over k ≥ 2 such periods (lost samples) is fed as k − 1 gyro-only updates and one full update
with this sample, so the rotation over the gap is integrated; shorter steps count as one period.
"""

import numpy as np

from .quaternion import from_gravity


class VqfFilter:
    """``vqf.VQF`` with ``update(wx, wy, wz, fx, fy, fz, dt, acc_ok=True)`` and ``quaternion``.

    ``tau_acc`` (s) is VQF's accelerometer time constant; ``motion_bias`` and ``rest_bias``
    switch its two bias estimators. ``acc_ok=False`` runs only the gyro update.
    """

    def __init__(self, sample_time=0.0, tau_acc=3.0, motion_bias=True, rest_bias=True):
        import vqf  # imported here so the other methods work without the package
        self._vqf_module = vqf
        self.sample_time = float(sample_time)
        self.tau_acc = float(tau_acc)
        self.motion_bias = bool(motion_bias)
        self.rest_bias = bool(rest_bias)
        self._gyr = np.zeros(3)
        self._acc = np.zeros(3)
        self._offset = (0.0, 0.0, 0.0)
        self.filter = None
        self._ts = 0.0
        self.initialized = False
        self.acc_used = False
        self._start_q = (1.0, 0.0, 0.0, 0.0)

    def _make(self, dt):
        ts = self.sample_time if self.sample_time > 0.0 else dt
        self._ts = ts
        self.filter = self._vqf_module.VQF(ts, tauAcc=self.tau_acc,
                                           motionBiasEstEnabled=self.motion_bias,
                                           restBiasEstEnabled=self.rest_bias)
        self.initialized = True

    def reset(self, keep_bias=True):
        """Forget the attitude; keep the calibrated offset unless told not to."""
        if not keep_bias:
            self._offset = (0.0, 0.0, 0.0)
        self.filter = None
        self.initialized = False
        self._start_q = (1.0, 0.0, 0.0, 0.0)

    def set_bias(self, bx, by, bz):
        """A known gyro offset (rad/s, e.g. start-up calibration), subtracted before VQF.

        VQF clips its own estimate to ±2 °/s; subtracting the calibrated offset first keeps a
        larger MPU6050 zero-rate offset from being clipped away.
        """
        self._offset = (float(bx), float(by), float(bz))

    @property
    def bias(self):
        """Calibrated offset plus VQF's own bias estimate (rad/s)."""
        o = self._offset
        if self.filter is None:
            return o
        b, _ = self.filter.getBiasEstimate()
        return o[0] + float(b[0]), o[1] + float(b[1]), o[2] + float(b[2])

    def start(self, fx, fy, fz, dt=None):
        """Create the filter (period ``dt`` unless ``sample_time`` is set) aligned to ``f``."""
        self.reset()
        self._start_q = from_gravity(fx, fy, fz)
        if dt or self.sample_time > 0.0:
            self._make(dt or self.sample_time)
            a = self._acc
            a[0], a[1], a[2] = fx, fy, fz
            self.filter.updateAcc(a)

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        if self.filter is None:
            self._make(dt)
        g = self._gyr
        o = self._offset
        g[0], g[1], g[2] = wx - o[0], wy - o[1], wz - o[2]
        self.acc_used = bool(acc_ok)
        if dt > 1.5 * self._ts:
            for _ in range(int(dt / self._ts + 0.5) - 1):
                self.filter.updateGyr(g)
        if acc_ok:
            a = self._acc
            a[0], a[1], a[2] = fx, fy, fz
            self.filter.update(g, a)
        else:
            self.filter.updateGyr(g)

    @property
    def quaternion(self):
        if self.filter is None:
            return self._start_q  # until the first update creates the filter
        q = self.filter.getQuat6D()
        return float(q[0]), float(q[1]), float(q[2]), float(q[3])
