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
    q, _, est = run_with_stddev(stamps_ns, gyro, acc, config)
    return q, est


def run_with_stddev(stamps_ns, gyro, acc, config=None):
    """``(quaternions, tilt stddevs, estimator)``: :func:`run` and the published roll/pitch
    standard deviation of every estimate ((n,) rad, ``√`` of the covariance's x entry; NaN for
    dropped samples)."""
    est = AttitudeEstimator(config)
    out = np.full((len(stamps_ns), 4), np.nan)
    sd = np.full(len(stamps_ns), np.nan)
    process = est.process
    g = np.asarray(gyro, dtype=float).tolist()
    a = np.asarray(acc, dtype=float).tolist()
    for k, stamp in enumerate(stamps_ns):
        status, e = process(int(stamp), g[k], a[k])
        if e is not None:
            out[k] = e.quaternion
            sd[k] = e.orientation_covariance[0]
    return out, np.sqrt(sd), est


def burst_losses(n, period, seed, first=3.0, mean_interval=1.4, longest=27):
    """(n,) bool: the samples that arrive when bursts of samples are lost, as a busy machine
    loses them from the node's real-time queue (docs/estimation.md: 2–3 % in bursts of up to
    25 samples): from ``first`` s on, bursts of 3 … ``longest`` samples at exponentially
    distributed intervals of mean ``mean_interval`` s, at least one sample apart. ``period``:
    the sample period (s); ``seed``: of numpy's default generator."""
    rng = np.random.default_rng(seed)
    keep = np.ones(n, dtype=bool)
    k = int(first / period)
    while k < n:
        k += 1 + int(rng.exponential(mean_interval / period))
        length = int(rng.integers(3, longest + 1))
        keep[k:k + length] = False
        k += length
    return keep


def coverage(errors_deg, stddev_rad, mask):
    """Share of the samples in ``mask`` (finite error and stddev) whose inclination error is
    within twice the stated roll/pitch stddev: ``|e| ≤ 2σ``."""
    e, s = _finite(errors_deg, np.degrees(stddev_rad), mask)
    return float(np.mean(e <= 2.0 * s)) if e.size else float('nan')


def stddev_rank_correlation(errors_deg, stddev_rad, mask):
    """Spearman's rank correlation of the stated stddev with the error over ``mask``: whether
    σ rises when the error does (1: in the same order, 0: unrelated, NaN: σ constant)."""
    from scipy.stats import spearmanr
    e, s = _finite(errors_deg, stddev_rad, mask)
    if e.size < 3 or np.ptp(s) == 0.0:
        return float('nan')
    return float(spearmanr(s, e).statistic)


def _finite(errors, stddev, mask):
    ok = np.asarray(mask, dtype=bool) & np.isfinite(errors) & np.isfinite(stddev)
    return np.asarray(errors)[ok], np.asarray(stddev)[ok]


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
