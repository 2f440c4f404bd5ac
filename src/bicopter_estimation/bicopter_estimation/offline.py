"""The estimator node's core over recorded samples, and BROAD's inclination error.

The node (:mod:`.estimator_node`) runs :class:`~.estimator.AttitudeEstimator` sample by sample on
``imu/data_raw``; :func:`run` runs the same class over arrays. The benchmark
(``benchmarks/bench_estimation.py``) and the node's accuracy test compare the node with it.

The inclination error is the one BROAD's authors define (Laidig et al., Data 2021): the angle
between the true and the estimated gravity direction in the sensor frame — heading-free, so no
heading alignment is needed.
"""

import numpy as np

from .estimator import AttitudeEstimator


def regular_stamps(n, period_ns, first_ns=0):
    """``n`` stamps (int ns) ``first_ns + period_ns``, ``first_ns + 2 period_ns``, …"""
    return [first_ns + (k + 1) * period_ns for k in range(n)]


def run(stamps_ns, gyro, acc, config=None):
    """``(quaternions, estimator)`` of the core fed every sample once, in order.

    ``stamps_ns``: n ints; ``gyro`` (rad/s), ``acc`` (m/s²): (n, 3) in ``imu_link``; ``config``:
    an :class:`~.estimator.EstimatorConfig`. Quaternions: (n, 4) ``w, x, y, z`` body→ENU of
    ``base_link``, NaN for samples the core dropped (stamps off the timeline).
    """
    est = AttitudeEstimator(config)
    out = np.full((len(stamps_ns), 4), np.nan)
    process = est.process
    g = np.asarray(gyro, dtype=float).tolist()
    a = np.asarray(acc, dtype=float).tolist()
    for k, stamp in enumerate(stamps_ns):
        status, e = process(int(stamp), g[k], a[k])
        if e is not None:
            out[k] = e.quaternion
    return out, est


def run_filter(filt, gyro, acc, dt):
    """(n, 4) quaternions of a bare filter (no checks, no calibration) fed every sample at ``dt``.

    This is how the benchmark measured our filters before the node's core was measured instead:
    the reference for "never worse than no check".
    """
    out = np.empty((len(gyro), 4))
    update = filt.update
    for k, (w, a) in enumerate(zip(np.asarray(gyro, dtype=float).tolist(),
                                   np.asarray(acc, dtype=float).tolist())):
        update(w[0], w[1], w[2], a[0], a[1], a[2], dt)
        out[k] = filt.quaternion
    return out


def gravity_directions(q):
    """(n, 3) world up in the sensor frame of (n, 4) ``w, x, y, z`` sensor→world quaternions."""
    w, x, y, z = np.asarray(q, dtype=float).T
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z], 1)


def inclination_errors(truth, estimate):
    """(n,) inclination error (deg) of (n, 4) estimates against (n, 4) true quaternions.

    NaN where either quaternion is unknown (NaN).
    """
    gt, ge = gravity_directions(truth), gravity_directions(estimate)
    with np.errstate(invalid='ignore'):
        c = (gt * ge).sum(1) / (np.linalg.norm(gt, axis=1) * np.linalg.norm(ge, axis=1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def inclination_rmse(truth, estimate, mask):
    """RMSE (deg) of :func:`inclination_errors` over ``mask`` where both are known."""
    e = inclination_errors(truth, estimate)
    e = e[np.asarray(mask, dtype=bool) & np.isfinite(e)]
    return float(np.sqrt(np.mean(e * e))) if e.size else float('nan')
