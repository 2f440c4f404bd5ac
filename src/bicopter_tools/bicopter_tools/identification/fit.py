"""The fit: nonlinear least squares over batched replays, confidence intervals, identifiability.

The residual is the measured gyro minus the replayed one (:mod:`.replay`), per axis divided by
the gyro's noise at rest, over the samples of the fit window; a parameter vector θ holds
ln(value / start value) of the fitted parameters (:mod:`.parameters`). ``scipy.optimize.
least_squares`` (trust-region reflective) minimises it; its Jacobian is a finite difference in
which all the perturbed vehicles run as one batch of :func:`.replay.replay` (the kernel call
costs about what one vehicle does plus the per-vehicle work, so a Jacobian of n parameters costs
n runs of compiled code and no Python per run).

Confidence intervals: the covariance of θ is the segment-clustered sandwich
(JᵀJ)⁻¹·(Σ_g J_gᵀ r_g r_gᵀ J_g)·(JᵀJ)⁻¹ with a G/(G − 1) correction, G segments: residuals
within a replay segment are correlated (an error at its start persists), segments are not, so
the plain σ²(JᵀJ)⁻¹ would be too optimistic. A parameter counts as **identifiable** when its 95 %
interval is within ``tolerance`` (relative) and it is not correlated beyond ``max_correlation``
with another fitted parameter; the others are fixed at their start values and the rest refitted,
until every fitted parameter is identifiable. What was left out is reported with why (its interval,
or the parameter it cannot be told apart from) and keeps the value it started with: nothing is
invented.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from . import parameters as params_mod

Z95 = 1.959963984540054  # two-sided 95 % of the normal
#: Finite-difference step in θ (1 %). The replay is not smooth on the finest scale (the servo's
#: dead band, the rig's smoothed Coulomb friction): with 0.1 % steps the Jacobian was noisy and
#: the fit took ~90 iterations to creep to the minimum, with 1 % about 20 (benchmarks/
#: bench_identify.py --methods).
FD_STEP = 1e-2
#: Residual RMS over gyro noise beyond which nothing counts as identified (:func:`fit`).
MAX_MISFIT = 2.0


@dataclass
class Segmented:
    """One recording prepared for the fit: its :class:`~.replay.Replay`, the measured gyro with
    the bias removed ``target`` (N, 3), the ``window`` (N,) bool of the samples fitted, the
    segment id of each sample ``segment`` (N,) and the per-axis weights ``weights`` (3,)
    (1 / noise σ, rad/s)⁻¹."""

    replay: object
    target: np.ndarray
    window: np.ndarray
    segment: np.ndarray
    weights: np.ndarray


@dataclass
class Estimate:
    """One parameter: start value, value, 95 % interval and its relative half-width (NaN where
    not fitted), whether it was identified, and why not (or, fitted but not identified, what the
    effective value stands for)."""

    name: str
    start: float
    value: float
    low: float
    high: float
    relative: float
    identifiable: bool
    reason: str = ''


@dataclass
class FitResult:
    """The outcome: the fitted vehicle, every parameter's :class:`Estimate` (``estimates``,
    the identifiable ones fitted, the others at their start values), the correlation matrix of
    the last fit (``correlation``, over ``names``), the normalised Jacobian's singular values,
    the residual RMS per axis (rad/s) before and after, and how the fit went."""

    vehicle: object
    estimates: list
    names: list
    correlation: np.ndarray
    singular_values: np.ndarray
    rms_start: np.ndarray
    rms_end: np.ndarray
    evaluations: int
    rounds: int
    cpu_s: float
    history: list = field(default_factory=list)

    def estimate(self, name):
        return next(e for e in self.estimates if e.name == name)

    @property
    def fitted(self):
        """Names of the parameters the final round fitted (identified or effective)."""
        return list(self.names)


class Problem:
    """The residual of a parameter vector over every prepared recording."""

    def __init__(self, segmented, base, names):
        self.segmented = list(segmented)
        self.base = base
        self.names = list(names)
        self.start = params_mod.values(base, self.names)
        self.evaluations = 0
        clusters, offset = [], 0
        for s in self.segmented:
            seg = s.segment[s.window]
            clusters.append(np.repeat(seg + offset, 3))
            offset += int(seg.max()) + 1 if len(seg) else 0
        self.clusters = np.concatenate(clusters) if clusters else np.zeros(0, dtype=int)

    def vehicle(self, theta):
        return params_mod.with_values(self.base, self.names, self.start * np.exp(theta))

    def residuals(self, thetas):
        """(V, M) weighted residuals of the parameter vectors ``thetas`` (V, n), one batch."""
        vehicles = [self.vehicle(t) for t in np.atleast_2d(thetas)]
        self.evaluations += len(vehicles)
        parts = []
        for s in self.segmented:
            out = s.replay.run(vehicles)
            r = (out[:, s.window, :] - s.target[s.window]) * s.weights
            parts.append(r.reshape(len(vehicles), -1))
        return np.concatenate(parts, axis=1)

    def jacobian(self, theta, r0=None, step=FD_STEP, central=False):
        """(M, n) ∂r/∂θ by finite differences, every perturbed vector in one batch."""
        n = len(theta)
        plus = theta + step * np.eye(n)
        if central:
            rows = self.residuals(np.vstack([plus, theta - step * np.eye(n)]))
            return ((rows[:n] - rows[n:]) / (2 * step)).T
        if r0 is None:
            r0 = self.residuals(theta)[0]
        return ((self.residuals(plus) - r0) / step).T


def covariance(J, r, clusters):
    """The segment-clustered sandwich covariance of θ (module docstring)."""
    A = J.T @ J
    Ainv = np.linalg.pinv(A)
    score = J * r[:, None]
    groups = np.unique(clusters)
    sums = np.zeros((len(groups), J.shape[1]))
    np.add.at(sums, np.searchsorted(groups, clusters), score)
    B = sums.T @ sums
    G = len(groups)
    return Ainv @ B @ Ainv * (G / max(G - 1, 1))


def fit(segmented, base, names=params_mod.DEFAULT_FIT, tolerance=0.05, max_correlation=0.95,
        max_misfit=MAX_MISFIT, progress=None):
    """Fit ``names`` of the ``base`` vehicle to the prepared recordings; a :class:`FitResult`.

    ``tolerance``: largest relative 95 % half-width of an identified parameter;
    ``max_correlation``: largest |correlation| it may have with another fitted parameter;
    ``max_misfit``: largest ratio of the fitted residual's RMS to the gyro noise on any axis for
    anything to count as identified; ``progress(text)`` gets a line per stage.

    A parameter whose 10 % change moves the weighted residual by less than one noise σ in all
    is set aside first and keeps its start value (the data does not depend on it: a servo rate
    limit never reached). The others are fitted together. Each is then *identified* when its
    interval is within ``tolerance`` and it is not correlated beyond ``max_correlation`` with
    another; a fitted parameter that is not keeps its fitted value (the model needs it: fixed at
    a wrong start value it would bias the identified ones) and is reported as not identified,
    with its interval or the parameter it cannot be told apart from. When the fitted model
    still leaves more than ``max_misfit`` times the noise, the intervals do not hold (a parameter
    fixed at a wrong value, or dynamics the model lacks, biases the fit beyond them) and nothing
    is reported as identified.
    """
    import time

    from scipy.optimize import least_squares
    say = progress or (lambda text: None)
    t_cpu = time.process_time()
    all_names = list(names)
    screen = Problem(segmented, base, all_names)
    zero = np.zeros(len(all_names))
    r_start = screen.residuals(zero)[0]
    J0 = screen.jacobian(zero, r_start)
    effect = 0.1 * np.linalg.norm(J0, axis=0)
    reasons, active = {}, []
    for name, e in zip(all_names, effect):
        if e < 1.0:
            reasons[name] = (f'set aside: the data hardly depends on it (a 10 % change moves '
                             f'the residual by {e:.2g} noise σ)')
        else:
            active.append(name)
    if reasons:
        say(f'set aside, no effect on the data: {", ".join(reasons)}')
    estimates = []
    if not active:
        vehicle, corr, singular, r_end = base, np.zeros((0, 0)), np.zeros(0), r_start
        fitted, cost, nfev = {}, float(0.5 * r_start @ r_start), 0
    else:
        problem = Problem(segmented, base, active)
        cache = {}

        def fun(theta):
            r = problem.residuals(theta)[0]
            cache['theta'], cache['r'] = theta.copy(), r
            return r

        def jac(theta):
            r0 = cache['r'] if np.array_equal(cache.get('theta'), theta) else None
            return problem.jacobian(theta, r0)

        sol = least_squares(fun, np.zeros(len(active)), jac=jac, method='trf',
                            bounds=(-3.0, 3.0), x_scale='jac', max_nfev=40)
        J = problem.jacobian(sol.x, central=True)
        r_end = problem.residuals(sol.x)[0]
        cov = covariance(J, r_end, problem.clusters)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        with np.errstate(invalid='ignore', divide='ignore'):
            corr = cov / np.outer(sd, sd)
        scaled = J / np.maximum(np.linalg.norm(J, axis=0), 1e-300)
        singular = np.linalg.svd(scaled, compute_uv=False)
        relative = np.expm1(Z95 * sd)
        vehicle = problem.vehicle(sol.x)
        values_now = problem.start * np.exp(sol.x)
        fitted = dict(zip(active, zip(values_now, sd, relative)))
        cost, nfev = float(sol.cost), int(sol.nfev)
        misfit = _rms(segmented, r_end) / _noise(segmented)
        worst = int(np.argmax(misfit))
        for i, name in enumerate(active):
            if misfit[worst] > max_misfit:
                reasons[name] = (f'the fitted model leaves {misfit[worst]:.2g}× the gyro noise on '
                                 f'{"xyz"[worst]}: a parameter fixed at a wrong value or dynamics '
                                 'the model lacks bias the fit (an effective value)')
                continue
            partners = [(corr[i, j], active[j]) for j in range(len(active))
                        if j != i and abs(corr[i, j]) > max_correlation]
            if partners:
                c, other = max(partners, key=lambda p: abs(p[0]))
                reasons[name] = (f'correlated {c:+.3f} with {other}: the data cannot tell them '
                                 'apart (an effective value)')
            elif not math.isfinite(relative[i]) or relative[i] > tolerance:
                reasons[name] = (f'95 % interval ±{100 * relative[i]:.3g} %, wider than '
                                 f'±{100 * tolerance:g} % (an effective value)')
        say(f'fitted {len(active)} parameters: cost {r_start @ r_start / 2:.6g} → {cost:.6g} in '
            f'{nfev} evaluations; identified: '
            f'{", ".join(n for n in active if n not in reasons) or "none"}')
    start = params_mod.values(base, all_names)
    for name, s in zip(all_names, start):
        if name in fitted:
            v, sdev, rel = fitted[name]
            estimates.append(Estimate(name, s, v, v * math.exp(-Z95 * sdev),
                                      v * math.exp(Z95 * sdev), rel, name not in reasons,
                                      reasons.get(name, '')))
        else:
            estimates.append(Estimate(name, s, s, math.nan, math.nan, math.nan, False,
                                      reasons.get(name, 'not fitted')))
    evaluations = screen.evaluations + (problem.evaluations if active else 0)
    return FitResult(vehicle, estimates, active, corr, singular, _rms(segmented, r_start),
                     _rms(segmented, r_end), evaluations, 1, time.process_time() - t_cpu,
                     [{'fitted': list(active), 'cost': cost, 'nfev': nfev}])


def _noise(segmented):
    """Per-axis gyro noise σ (rad/s) the residuals are weighted by, pooled over recordings."""
    w = np.array([s.weights for s in segmented])
    n = np.array([s.window.sum() for s in segmented], dtype=float)
    return np.sqrt((n[:, None] / w ** 2).sum(axis=0) / n.sum())


def _rms(segmented, r):
    """Per-axis RMS (rad/s) of a weighted residual vector."""
    r = r.reshape(-1, 3)
    w = np.concatenate([np.tile(s.weights, (int(s.window.sum()), 1)) for s in segmented])
    return np.sqrt(np.mean((r / w) ** 2, axis=0))
