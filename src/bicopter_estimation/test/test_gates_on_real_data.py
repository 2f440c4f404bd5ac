"""The input checks never make the estimate worse than no check, on real data that clips.

The BROAD segments of test/data (README there), clipped as a smaller sensor would clip them:
trial 15 (fast translation, 3.6 g in this segment) read by a ±2 g accelerometer, trial 02 (slow
rotation, 240 °/s in this segment) by a ±100 °/s gyro. Through the node's core with that full
scale, saturated samples are flagged and used as read, so the core must be as good as the bare
filter fed the same clipped data with no check at all (leaving clipped samples out made it much
worse, docs/estimation.md).
"""

import math

import numpy as np
import pytest

from bicopter_estimation.estimator import GRAVITY, EstimatorConfig
from bicopter_estimation.offline import inclination_rmse, run, run_filter
from bicopter_estimation.quaternion_filter import QuaternionFilter


@pytest.mark.parametrize('trial,acc_g,gyro_dps', [('15', 2.0, 2000.0), ('02', 16.0, 100.0)])
def test_clipped_readings_are_used_as_read(broad_segment, trial, acc_g, gyro_dps):
    s = broad_segment(trial)
    a_lim, g_lim = acc_g * GRAVITY, math.radians(gyro_dps)
    s['acc'] = np.clip(s['acc'], -a_lim, a_lim)
    s['gyro'] = np.clip(s['gyro'], -g_lim, g_lim)
    q, est = run(s['stamps'], s['gyro'], s['acc'],
                 EstimatorConfig(acc_full_scale_g=acc_g, gyro_full_scale_dps=gyro_dps))
    core = inclination_rmse(s['quat'], q, s['movement'])
    bare = inclination_rmse(s['quat'], run_filter(QuaternionFilter(), s['gyro'], s['acc'],
                                                  s['period_ns'] * 1e-9), s['movement'])
    clipped = est.counts['acc_saturated'] + est.counts['gyro_saturated']
    assert clipped > 100, est.counts
    assert est.counts['gyro_only'] == 0
    assert core <= bare + 0.02, f'core {core:.3f}°, bare filter {bare:.3f}°, {est.counts}'
