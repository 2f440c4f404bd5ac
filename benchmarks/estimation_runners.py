"""Per-sample runners of every method in bench_estimation.py, timed the same way.

Each runner feeds a recording one sample at a time through the method's Python API (as a node
would) and returns the (n, 4) body→world quaternions and the update rate. The rate is this
process's CPU time (``time.process_time``) per sample, measured per chunk of samples, fastest
chunk reported, so that other processes sharing the machine disturb the figure as little as
possible; it includes reading the quaternion each sample.
"""

import math
import time

import numpy as np

CHUNK = 4000


def _timed(n, step):
    """Call ``step(i)`` for i in range(n) in chunks; return the best chunk's samples/s."""
    best = math.inf
    i = 0
    while i < n:
        j = min(n, i + CHUNK)
        t0 = time.process_time()
        for k in range(i, j):
            step(k)
        el = time.process_time() - t0
        if j - i == CHUNK:
            best = min(best, el / CHUNK)
        elif best == math.inf:
            best = el / (j - i)
        i = j
    return 1.0 / best


def run_ours(make):
    """Runner for our filters (``update(wx, wy, wz, fx, fy, fz, dt)`` + ``quaternion``)."""
    def runner(rec):
        f = make()
        g, a, dt = rec.gyro.tolist(), rec.acc.tolist(), rec.dt
        out = [None] * len(g)
        up = f.update

        def step(k):
            w, s = g[k], a[k]
            up(w[0], w[1], w[2], s[0], s[1], s[2], dt)
            out[k] = f.quaternion
        rate = _timed(len(g), step)
        return np.asarray(out, dtype=float), rate
    return runner


def run_node_core(method, **settings):
    """Runner through the node's core (start-up calibration, input checks), stamps from dt."""
    def runner(rec):
        from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig
        est = AttitudeEstimator(EstimatorConfig(method=method, **settings))
        g, a = rec.gyro.tolist(), rec.acc.tolist()
        period = round(rec.dt * 1e9)
        out = [None] * len(g)
        proc = est.process

        def step(k):
            out[k] = proc((k + 1) * period, g[k], a[k])[1].quaternion
        rate = _timed(len(g), step)
        return np.asarray(out, dtype=float), rate
    return runner


def run_vqf(rec):
    import vqf
    f = vqf.VQF(rec.dt)
    g, a = rec.gyro, rec.acc
    out = np.empty((len(g), 4))

    def step(k):
        f.update(g[k], a[k])
        out[k] = f.getQuat6D()
    rate = _timed(len(g), step)
    return out, rate


def run_vqf_batch(rec):
    import vqf
    t0 = time.process_time()
    out = vqf.VQF(rec.dt).updateBatch(rec.gyro, rec.acc)['quat6D']
    return out, len(out) / max(time.process_time() - t0, 1e-9)


def run_imufusion(rec):
    import imufusion
    f = imufusion.Ahrs()
    s = imufusion.AhrsSettings()
    s.sample_rate = round(1.0 / rec.dt)
    f.set_settings(s)
    g = np.degrees(rec.gyro)
    a = rec.acc / 9.81
    out = np.empty((len(g), 4))

    def step(k):
        f.update_no_magnetometer(g[k], a[k])
        out[k] = f.get_quaternion()
    rate = _timed(len(g), step)
    return out, rate


def _ahrs(make):
    def runner(rec):
        from bicopter_estimation.quaternion import from_gravity
        f = make(1.0 / rec.dt)
        g, a = rec.gyro, rec.acc
        out = np.empty((len(g), 4))
        q = np.array(from_gravity(*a[0]))
        box = [q]

        def step(k):
            box[0] = f.updateIMU(box[0], g[k], a[k])
            out[k] = box[0]
        rate = _timed(len(g), step)
        return out, rate
    return runner


def madgwick(freq):
    from ahrs.filters import Madgwick
    return Madgwick(gain=0.033, frequency=freq)


def mahony(freq):
    from ahrs.filters import Mahony
    return Mahony(k_P=1.0, k_I=0.3, frequency=freq)


run_madgwick = _ahrs(madgwick)
run_mahony = _ahrs(mahony)
