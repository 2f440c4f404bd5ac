"""``bicopter sweep``: Monte-Carlo robustness of a gain set over wind, seed and the vehicle.

Runs :func:`~bicopter_tools.tuning.scenarios.sample_scenarios` through an executor, writes
every run as a CSV row, prints the distribution (mean, percentiles, worst) and the share of runs
within a stated RMSE, lists the worst runs with their perturbations, and plots the distribution
of the error (histograms and its cumulative share against the bound) and the pitch RMSE against
each perturbation.
"""

import csv
import math
from pathlib import Path

import numpy as np

from .evaluation import Objective

PERCENTILES = (50, 90, 99)


def run_sweep(gains, scenarios, executor, on_result=None):
    """Evaluate ``gains`` on every scenario; the list of :class:`RunMetrics`, in order."""
    return executor.evaluate([(gains, s) for s in scenarios], on_result)


def write_csv(metrics, path):
    """One row per run (:meth:`RunMetrics.row`)."""
    rows = [m.row() for m in metrics]
    names = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        w.writerows(rows)


def summary(metrics, within_deg, objective=None):
    """``{column: {'mean', 'p50', 'p90', 'p99', 'max'}}`` of the RMSEs, saturation and
    oscillation, plus ``within``: the share of runs whose error (``objective``'s metric and
    axes) is ≤ ``within_deg`` and that did not diverge."""
    objective = objective or Objective()
    errors = [objective.run_error(m) for m in metrics]
    cols = {
        f'error (deg): {objective.metric} √({"² + ".join(objective.axes)}²)': errors,
        'rmse roll (deg)': [m.rmse['roll'] for m in metrics],
        'rmse pitch (deg)': [m.rmse['pitch'] for m in metrics],
        'true rmse roll (deg)': [m.rmse_truth['roll'] for m in metrics],
        'true rmse pitch (deg)': [m.rmse_truth['pitch'] for m in metrics],
        'saturation (%)': [100 * m.saturation for m in metrics],
        'oscillation (deg)': [m.oscillation for m in metrics],
    }
    out = {}
    for name, values in cols.items():
        v = np.asarray(values, dtype=float)
        out[name] = {'mean': float(np.mean(v)), 'max': float(np.max(v)),
                     **{f'p{q}': float(np.percentile(v, q)) for q in PERCENTILES}}
    ok = [e <= within_deg and not m.diverged for e, m in zip(errors, metrics)]
    out['within'] = {'deg': within_deg, 'share': float(np.mean(ok)), 'runs': len(ok),
                     'diverged': sum(m.diverged for m in metrics)}
    return out


def spread_table(spread):
    """Markdown: what a sweep perturbs and how far (:class:`~.scenarios.Spread`)."""
    from dataclasses import fields

    from .scenarios import IMU_SCALES, VEHICLE_SCALES, VEHICLE_VALUES
    what = {**VEHICLE_SCALES, **VEHICLE_VALUES, **IMU_SCALES, 'wind_knots': 'fan wind (kn)'}
    lines = ['| quantity | drawn uniformly from |', '|---|---|']
    for f in fields(spread):
        v = getattr(spread, f.name)
        text = (f'{v[0]:g} … {v[1]:g}' if isinstance(v, tuple) else
                (f'nominal × (1 ± {v:g})' if v > 0 else 'nominal'))
        lines.append(f'| {f.name}: {what.get(f.name, f.name).split(":")[0]} | {text} |')
    lines.append('| simulator seed (turbulence, sensor noise, turn-on biases) | a fresh one per '
                 'run |')
    return '\n'.join(lines)


def worst_runs(metrics, objective=None, n=5):
    """Markdown: the ``n`` runs with the largest error and what they were given."""
    objective = objective or Objective()
    order = sorted(range(len(metrics)), key=lambda i: -objective.run_error(metrics[i]))[:n]
    lines = ['| run | error (deg) | wind (kn) | diverged | perturbations |',
             '|---|---|---|---|---|']
    for i in order:
        m = metrics[i]
        perturb = ', '.join(f'{k} {v:.3g}' for k, v in m.scenario.perturbation_columns().items())
        lines.append(f'| {m.scenario.tag or i} | {objective.run_error(m):.3f} | '
                     f'{m.scenario.wind_knots:.2f} | {"yes" if m.diverged else "no"} | '
                     f'{perturb} |')
    return '\n'.join(lines)


def format_summary(s):
    """The summary as a markdown table and one line on the share within the bound."""
    lines = ['| | mean | p50 | p90 | p99 | max |', '|---|---|---|---|---|---|']
    for name, v in s.items():
        if name == 'within':
            continue
        lines.append(f'| {name} | {v["mean"]:.3f} | {v["p50"]:.3f} | {v["p90"]:.3f} | '
                     f'{v["p99"]:.3f} | {v["max"]:.3f} |')
    w = s['within']
    lines.append('')
    lines.append(f'{100 * w["share"]:.1f} % of {w["runs"]} runs within {w["deg"]:g}° RMSE '
                 f'({w["diverged"]} diverged)')
    return '\n'.join(lines)


def plot(metrics, path, title='', within_deg=None, objective=None):
    """The share of runs within each error (cumulative, the bound ``within_deg`` marked),
    histograms of the roll and pitch RMSE and scatter plots of the pitch RMSE against wind and
    each perturbation, in one PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rows = [m.row() for m in metrics]
    factors = ['wind_knots'] + [k for k in rows[0] if k not in (
        'gains', 'tag', 'wind_knots', 'seed', 'rmse_roll', 'rmse_pitch', 'rmse_truth_roll',
        'rmse_truth_pitch', 'max_abs', 'saturation', 'oscillation', 'command_activity',
        'diverged')]
    n = 3 + len(factors)
    cols = 4
    fig, axes = plt.subplots(math.ceil(n / cols), cols, figsize=(4 * cols, 3 * math.ceil(n / cols)),
                             squeeze=False)
    flat = axes.ravel()
    objective = objective or Objective()
    errors = np.sort([objective.run_error(m) for m in metrics])
    share = np.arange(1, len(errors) + 1) / len(errors)
    flat[0].step(errors, 100 * share, where='post')
    flat[0].set_xlabel(f'error (deg, {objective.metric} {"+".join(objective.axes)})')
    flat[0].set_ylabel('% of runs within')
    if within_deg is not None:
        inside = 100 * float(np.mean([e <= within_deg and not m.diverged for e, m in zip(
            [objective.run_error(m) for m in metrics], metrics)]))
        flat[0].axvline(within_deg, color='r', ls='--', lw=1)
        flat[0].set_title(f'{inside:.1f} % within {within_deg:g}°', fontsize=10)
    flat[0].grid(True, alpha=0.3)
    for ax, key in zip(flat[1:3], ('rmse_roll', 'rmse_pitch')):
        ax.hist([r[key] for r in rows], bins=20)
        ax.set_xlabel(f'{key.replace("_", " ")} (deg)')
        ax.set_ylabel('runs')
    pitch = [r['rmse_pitch'] for r in rows]
    for ax, key in zip(flat[3:], factors):
        ax.scatter([r.get(key, np.nan) for r in rows], pitch, s=8)
        ax.set_xlabel(key)
        ax.set_ylabel('rmse pitch (deg)')
    for ax in flat[n:]:
        ax.axis('off')
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)
