"""The ``vqf`` package (Laidig & Seel's VQF, 6-D) behind the common filter interface.

VQF works at a fixed sample time: it is taken from ``sample_time`` or, when that is 0, from the
``dt`` of the first sample; later samples are fed as if they had that period (the estimator node
passes the period it measured during start-up calibration).
"""

import numpy as np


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
        self._bias = (0.0, 0.0, 0.0)
        self.filter = None
        self.initialized = False

    def _make(self, dt):
        ts = self.sample_time if self.sample_time > 0.0 else dt
        self.filter = self._vqf_module.VQF(ts, tauAcc=self.tau_acc,
                                           motionBiasEstEnabled=self.motion_bias,
                                           restBiasEstEnabled=self.rest_bias)
        self.filter.setBiasEstimate(np.array(self._bias, dtype=float), -1.0)
        self.initialized = True

    def reset(self, keep_bias=True):
        if not keep_bias:
            self._bias = (0.0, 0.0, 0.0)
        elif self.filter is not None:
            self._bias = self.bias
        self.filter = None
        self.initialized = False

    def set_bias(self, bx, by, bz):
        self._bias = (float(bx), float(by), float(bz))
        if self.filter is not None:
            self.filter.setBiasEstimate(np.array(self._bias, dtype=float), -1.0)

    @property
    def bias(self):
        if self.filter is None:
            return self._bias
        b, _ = self.filter.getBiasEstimate()
        return float(b[0]), float(b[1]), float(b[2])

    def start(self, fx, fy, fz, dt):
        """Create the filter with period ``dt`` (s) and let its first update align gravity."""
        self._make(dt)

    def update(self, wx, wy, wz, fx, fy, fz, dt, acc_ok=True):
        if self.filter is None:
            self._make(dt)
        g = self._gyr
        g[0], g[1], g[2] = wx, wy, wz
        if acc_ok:
            a = self._acc
            a[0], a[1], a[2] = fx, fy, fz
            self.filter.update(g, a)
        else:
            self.filter.updateGyr(g)

    @property
    def quaternion(self):
        if self.filter is None:
            return (1.0, 0.0, 0.0, 0.0)
        q = self.filter.getQuat6D()
        return float(q[0]), float(q[1]), float(q[2]), float(q[3])
