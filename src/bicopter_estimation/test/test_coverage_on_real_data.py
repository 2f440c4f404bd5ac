"""The stated roll/pitch stddev covers the real error: the BROAD segments of test/data (README
there) through the node's core, as recorded and with bursts of lost samples as a busy machine
drops them from the node's queue (``offline.burst_losses``; the held rate and reading over each
gap tilt the estimate by several degrees for seconds).

The bar: the inclination error within 2σ on ≥ 90 % of the movement samples; where the error is
beyond what the floor alone covers (2 × ``orientation_stddev``), σ has risen to cover it on
≥ 80 % of those samples, and σ ranks with the error (Spearman ≥ 0.4). Undisturbed, σ stays near
its floor (no cover bought with a σ that says nothing).
"""

import numpy as np
import pytest

from bicopter_estimation.estimator import EstimatorConfig
from bicopter_estimation.offline import (burst_losses, coverage, inclination_errors,
                                         run_with_stddev, stddev_rank_correlation)

CONFIG = EstimatorConfig()
FLOOR_DEG = np.degrees(CONFIG.orientation_stddev)


def _run(s, keep):
    stamps = np.asarray(s['stamps'])[keep]
    q, sd, est = run_with_stddev(stamps.tolist(), s['gyro'][keep], s['acc'][keep], CONFIG)
    return inclination_errors(s['quat'][keep], q), sd, s['movement'][keep], est


@pytest.mark.parametrize('trial', ['02', '15'])
def test_the_stddev_covers_the_error_as_recorded(broad_segment, trial):
    s = broad_segment(trial)
    errors, sd, moving, est = _run(s, np.ones(len(s['gyro']), dtype=bool))
    assert est.counts['lost'] == 0
    share = coverage(errors, sd, moving)
    assert share >= 0.9, f'{share:.3f}'
    assert np.degrees(np.median(sd[moving])) <= 1.5 * FLOOR_DEG


@pytest.mark.parametrize('seed', [0, 2])
@pytest.mark.parametrize('trial', ['02', '15'])
def test_the_stddev_rises_with_the_error_of_lost_samples(broad_segment, trial, seed):
    s = broad_segment(trial)
    keep = burst_losses(len(s['gyro']), s['period_ns'] * 1e-9, seed)
    errors, sd, moving, est = _run(s, keep)
    assert est.counts['lost'] > 200, est.counts
    large = moving & (errors > 2.0 * FLOOR_DEG)
    assert large.sum() > 0.1 * moving.sum(), 'the losses must matter for this test to'
    share = coverage(errors, sd, moving)
    rising = coverage(errors, sd, large)
    rho = stddev_rank_correlation(errors, sd, moving)
    assert share >= 0.9 and rising >= 0.8 and rho >= 0.4, (
        f'within 2σ: {share:.3f} of all, {rising:.3f} of the {large.sum()} beyond '
        f'{2 * FLOOR_DEG:.0f}°; rank correlation {rho:.2f}')
