"""From a :class:`~.recording.Recording` to what the fit needs: the gyro bias and noise at rest,
the replay's segments and the fit window."""

from dataclasses import dataclass
import math

import numpy as np

from bicopter_common.rotations import rotate

from .fit import Segmented
from .replay import Replay, quaternions_from_rpy

MIN_REST_SAMPLES = 100
SMOOTHING_SAMPLES = 7  # the rate a segment starts from: a quadratic fit over this many samples


@dataclass
class Rest:
    """The chip at rest: gyro bias (imu_link, rad/s) and its standard error, gyro noise σ per axis
    (rad/s), the accelerometer's mean (m/s²), how many samples and over what time (s)."""

    gyro_bias: np.ndarray
    gyro_bias_se: np.ndarray
    gyro_sigma: np.ndarray
    accel_mean: np.ndarray
    accel_sigma: np.ndarray
    samples: int
    seconds: float


def rest_of(recording):
    """The :class:`Rest` of the samples before the motors first run; ValueError (one line) when
    there are too few of them."""
    idx = recording.rest()
    if len(idx) < MIN_REST_SAMPLES:
        raise ValueError(f'{recording.path}: {len(idx)} samples at rest before the motors start '
                         f'(need {MIN_REST_SAMPLES}: record from before arming, the vehicle '
                         'still)')
    g = recording.gyro[idx]
    a = recording.accel[idx]
    sigma = g.std(axis=0, ddof=1)
    # the bias's standard error from the autocorrelation of the rest samples (the DLPF and a
    # slow bias walk make them not independent): blocks of 32 samples
    blocks = g[:len(g) // 32 * 32].reshape(-1, 32, 3).mean(axis=1)
    se = blocks.std(axis=0, ddof=1) / math.sqrt(len(blocks)) if len(blocks) > 2 else sigma
    return Rest(g.mean(axis=0), se, sigma, a.mean(axis=0), a.std(axis=0, ddof=1), len(idx),
                float(recording.t[idx[-1]] - recording.t[idx[0]]))


def segment(recording, imu_config, rest, segment_s=1.0, start_s=None, end_s=None):
    """The :class:`~.fit.Segmented` of a recording: segments of ``segment_s`` from ``start_s``
    (default: 1 s after the motors start) to ``end_s`` (default: the end); the gyro less the
    rest bias, weighted by the rest noise."""
    from scipy.signal import savgol_filter
    from bicopter_common.rotations import rpy_to_matrix
    r = recording
    if r.attitude is None:
        raise ValueError(f'{r.path}: no attitude in the recording (the segments start from it)')
    armed = r.armed()
    if armed is None:
        raise ValueError(f'{r.path}: the motors never run: nothing to fit')
    t_start = r.t[armed] + 1.0 if start_s is None else float(start_s)
    t_end = r.t[-1] if end_s is None else float(end_s)
    period = r.period
    first = int(np.searchsorted(r.t, t_start))
    last = int(np.searchsorted(r.t, t_end, side='right'))
    step = max(1, int(round(segment_s / period)))
    starts = np.arange(max(first, 1), last, step)
    if len(starts) < 2:
        raise ValueError(f'{r.path}: the fit window {t_start:.1f}–{t_end:.1f} s holds fewer than '
                         f'two {segment_s:g}-s segments')
    gyro = r.gyro - rest.gyro_bias
    smooth = savgol_filter(gyro, SMOOTHING_SAMPLES, 2, axis=0, mode='interp')
    mount = rpy_to_matrix(*(float(v) for v in imu_config.mounting_rpy))
    rates = np.array([rotate(mount, *row) for row in smooth.tolist()])
    replay = Replay(r, starts, imu_config, quaternions_from_rpy(r.attitude), rates)
    window = np.zeros(len(r), dtype=bool)
    window[starts[0]:last] = True
    seg = np.zeros(len(r), dtype=int)
    seg[starts[0]:] = np.searchsorted(starts, np.arange(starts[0], len(r)), side='right') - 1
    weights = 1.0 / np.maximum(rest.gyro_sigma, 1e-6)
    return Segmented(replay, gyro, window, seg, weights)
