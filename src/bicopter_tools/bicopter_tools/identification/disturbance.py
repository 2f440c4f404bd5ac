"""The disturbance's intensity per axis from a run with the fan on: how strongly the fan jet
shakes the vehicle beyond what its commands explain.

With the vehicle known (:func:`.identify.identify` on a run in still air), the fan-on run is
replayed in segments with the mean wind alone: the residual — measured gyro less the replay —
holds the turbulence's effect (within each segment, open loop: the commands are the recorded
ones) and the gyro's noise. The same replay with the turbulence switched on (each of the jet's
two intensities alone, at a reference value, several seeds) gives residuals of known intensity.
Their mean squares are linear in the intensities squared, per body axis:
MS_axis = Σ_j A[axis, j]·I_j² + noise², so the two intensities — ``jet_intensity`` at the hubs
(it rolls the vehicle) and ``intensity`` at its centre (it pitches and yaws it) — follow by
non-negative least squares over the three axes, with 95 % intervals from resampling the
segments (bootstrap).
"""

from dataclasses import dataclass, replace

import numpy as np

REFERENCE = 0.2  # the reference intensity of the simulated residuals
SEEDS = 4


@dataclass
class DisturbanceFit:
    """The fitted ``intensity`` (centre) and ``jet_intensity`` (hubs), their 95 % intervals,
    the measured and modelled mean-square residual per axis ((rad/s)², roll, pitch, yaw) and
    the gyro noise² removed."""

    intensity: float
    jet_intensity: float
    interval: dict
    measured: np.ndarray
    modelled: np.ndarray
    noise: np.ndarray
    wind_knots: float


def _segment_ms(r, seg, window):
    """(G, 3) mean square of the residual ``r`` (N, 3) per segment over the window."""
    ids = seg[window]
    groups = np.unique(ids)
    out = np.zeros((len(groups), 3))
    for k, g in enumerate(groups):
        out[k] = np.mean(r[window][ids == g] ** 2, axis=0)
    return out


def fit_disturbance(segmented, rest, vehicle, wind, progress=None):
    """The :class:`DisturbanceFit` of one prepared fan-on recording (``segmented``, its
    ``rest``) for the known ``vehicle`` in ``wind`` (:class:`~bicopter_sim.wind.Wind`: speed,
    direction, onset, the jet's geometry; its intensities are what is fitted)."""
    from scipy.optimize import nnls
    say = progress or (lambda text: None)
    s = segmented
    still = replace(wind, turbulence='none')
    base = s.replay.run([vehicle], still)[0]
    window = s.window & (s.replay.recording.t >= wind.onset)
    if window.sum() < 100:
        raise ValueError('the fit window holds under 100 samples with the fan on')
    measured = _segment_ms(s.target - base, s.segment, window)
    columns = []
    for kind in ('intensity', 'jet_intensity'):
        w = replace(wind, turbulence='jet', intensity=REFERENCE if kind == 'intensity' else 0.0,
                    jet_intensity=REFERENCE if kind == 'jet_intensity' else 0.0)
        if kind == 'jet_intensity':  # Dryden off, only the hubs' gusts: a tiny centre σ
            w = replace(w, intensity=1e-9)
        runs = s.replay.run([vehicle] * SEEDS, w, seeds=list(range(1, SEEDS + 1)))
        columns.append(np.mean([_segment_ms(run - base, s.segment, window) for run in runs],
                               axis=0) / REFERENCE ** 2)
        say(f'disturbance: {kind} at {REFERENCE:g} → mean square per axis '
            f'{", ".join(f"{v:.3g}" for v in columns[-1].mean(axis=0) * REFERENCE ** 2)}')
    noise = rest.gyro_sigma ** 2

    def solve(rows):
        A = np.column_stack([c[rows].mean(axis=0) for c in columns])
        b = measured[rows].mean(axis=0) - noise
        x, _ = nnls(A / noise[:, None] ** 0.5, b / noise ** 0.5)
        return np.sqrt(x), A

    (ic, ij), A = solve(np.arange(len(measured)))
    rng = np.random.default_rng(0)
    boot = np.array([solve(rng.integers(0, len(measured), len(measured)))[0]
                     for _ in range(200)])
    lo, hi = np.percentile(boot, [2.5, 97.5], axis=0)
    return DisturbanceFit(float(ic), float(ij), {'intensity': (lo[0], hi[0]),
                                                 'jet_intensity': (lo[1], hi[1])},
                          measured.mean(axis=0), A @ np.array([ic ** 2, ij ** 2]) + noise, noise,
                          wind.speed_knots)
