"""The autotune report: gain sets side by side as flown through the ROS graph (markdown + plots).

Input: the dicts of :func:`.verify.verify_set` (one per set, the tuned one last) and, optionally,
the fast loop's predictions (:func:`.verify.model_check`). Output in a directory:
``report.md``, ``verification.json`` (everything the tables hold), ``rmse.png`` (RMSE per wind
and set, estimate and truth, and saturation) and ``steps.png`` (one step per axis, every set).
"""

import json
import math
from pathlib import Path

import numpy as np

from bicopter_common.conventions import AIRCRAFT_SIGNS

from .gains import MULTIWII_SCALE

BAR_BASELINE = 'MultiWii defaults'
STOPS_DEG = 20.0  # true RMSE beyond this: the vehicle rests at the rig's end stops (±30°)


def _paper():
    from ..experiments import PAPER_RUNS
    return {r.wind_knots: r.paper_rmse_deg for r in PAPER_RUNS if r.profile == 'testbed'}


def _f(v, digits=3):
    return '–' if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        f'{v:.{digits}f}'


def _rmse(row, kind, axis):
    r = row.get(f'rmse_{kind}_deg') or {}
    return r.get(axis) if row.get('ok') else None


def _winds(sets):
    return sorted({w['wind_knots'] for s in sets for w in s['winds']})


def _by_wind(s):
    return {w['wind_knots']: w for w in s['winds']}


def rmse_table(sets, kind):
    """Markdown: one row per set, pitch and roll RMSE per wind (deg), the paper's hardware row
    first for the estimate (its metric)."""
    winds = _winds(sets)
    head = ('| set | ' + ' | '.join(f'pitch {w:g} kn' for w in winds) + ' | '
            + ' | '.join(f'roll {w:g} kn' for w in winds) + ' |')
    lines = [head, '|---' * (1 + 2 * len(winds)) + '|']
    if kind == 'estimate':
        paper = _paper()
        lines.append('| paper, hardware (board estimate) | '
                     + ' | '.join(_f(paper.get(w, {}).get('pitch')) for w in winds) + ' | '
                     + ' | '.join(_f(paper.get(w, {}).get('roll')) for w in winds) + ' |')
    for s in sets:
        rows = _by_wind(s)
        lines.append(f'| {s["label"]} | '
                     + ' | '.join(_f(_rmse(rows.get(w, {}), kind, 'pitch')) for w in winds)
                     + ' | '
                     + ' | '.join(_f(_rmse(rows.get(w, {}), kind, 'roll')) for w in winds)
                     + ' |')
    return '\n'.join(lines)


def bar_verdict(sets, tuned_label, baseline=BAR_BASELINE):
    """``(lines, met)``: the set ``tuned_label`` against ``baseline`` on the estimate's pitch
    RMSE at every wind; ``met`` None when either is missing a run."""
    base = next((s for s in sets if s['label'] == baseline), None)
    tuned = next((s for s in sets if s['label'] == tuned_label), None)
    if base is None or tuned is None:
        return [], None
    lines, verdicts = [], []
    b, t = _by_wind(base), _by_wind(tuned)
    for w in _winds([base, tuned]):
        x, y = _rmse(t.get(w, {}), 'estimate', 'pitch'), _rmse(b.get(w, {}), 'estimate', 'pitch')
        if x is None or y is None:
            lines.append(f'- {w:g} kn: a run failed, no verdict')
            verdicts.append(None)
            continue
        verdicts.append(x < y)
        lines.append(f'- {w:g} kn: {tuned["label"]} {x:.3f}° vs {baseline} {y:.3f}° '
                     f'({100 * (x - y) / y:+.1f} %): ' + ('beats it' if x < y else
                                                         'does NOT beat it'))
    met = False if False in verdicts else (None if None in verdicts or not verdicts else True)
    return lines, met


def saturation_table(sets):
    winds = _winds(sets)
    lines = ['| set | ' + ' | '.join(f'{w:g} kn' for w in winds) + ' | worst actuator |',
             '|---' * (2 + len(winds)) + '|']
    for s in sets:
        rows = _by_wind(s)
        worst = {}
        cells = []
        for w in winds:
            sat = (rows.get(w) or {}).get('saturation') or {}
            cells.append(_f(100 * sat['max'], 2) if sat.get('max') is not None else '–')
            for name, v in (sat.get('actuators') or {}).items():
                worst[name] = max(worst.get(name, 0.0), v)
        name = max(worst, key=worst.get) if worst and max(worst.values()) > 0 else '–'
        lines.append(f'| {s["label"]} | ' + ' | '.join(cells) + f' | {name} |')
    return '\n'.join(lines)


def step_table(sets):
    lines = ['| set | axis | steps | rise 10→90 % (s) | overshoot (%) | settling (s) |',
             '|---|---|---|---|---|---|']
    for s in sets:
        for st in s['steps']:
            if not st.get('ok'):
                lines.append(f'| {s["label"]} | {st["axis"]} | – | failed: {st["message"]} | | |')
                continue
            settle = st.get('settling_s')
            lines.append(f'| {s["label"]} | {st["axis"]} | {len(st["steps"])} × '
                         f'{2 * st["amplitude_deg"]:g}° | {_f(st.get("rise_s"))} | '
                         f'{_f(st.get("overshoot_pct"), 1)} | '
                         + (_f(settle) if settle is not None
                            else f'not within {st["half_s"]:g} s') + ' |')
    return '\n'.join(lines)


def model_table(sets, model):
    """The fast loop's objective and pitch RMSE per wind beside the graph's."""
    by_label = {m['label']: m for m in model}
    winds = sorted({float(w) for m in model for w in m['rmse_pitch_deg']})
    lines = ['| set | objective | ' + ' | '.join(f'pitch {w:g} kn loop / graph' for w in winds)
             + ' |', '|---' * (2 + len(winds)) + '|']
    for s in sets:
        m = by_label.get(s['label'])
        if m is None:
            continue
        rows = _by_wind(s)
        cells = [f'{_f(m["rmse_pitch_deg"].get(w))} / '
                 f'{_f(_rmse(rows.get(w, {}), "estimate", "pitch"))}' for w in winds]
        lines.append(f'| {s["label"]} | {_f(m["objective"])} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def gains_table(sets):
    """The gains of each set per tuned-relevant axis, as the nodes take them."""
    lines = ['| set | form | roll | pitch | yaw |', '|---|---|---|---|---|']
    for s in sets:
        cells = []
        for axis in ('roll', 'pitch', 'yaw'):
            p = s['gains'][f'pid_{axis}']['ros__parameters']
            names = ['kp', 'ki', 'kd'] + (['level_kp', 'level_ki'] if s['form'] == 'multiwii'
                                          and axis != 'yaw' else [])
            if s['form'] == 'multiwii':
                cells.append(' '.join(f'{n} {round(p[n] * MULTIWII_SCALE[n])}' for n in names))
            else:
                cells.append(' '.join(f'{n} {p[n]:.4g}' for n in names))
        lines.append(f'| {s["label"]} | {s["form"]} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def _span(values, digits=1):
    """``'2.2'`` when the values agree to ``digits`` decimals, else ``'2.1–2.4'``."""
    lo, hi = f'{min(values):.{digits}f}', f'{max(values):.{digits}f}'
    return lo if lo == hi else f'{lo}–{hi}'


def saturated(sets):
    """The largest share of armed time (0–1) any actuator of any run spent at a mixer limit;
    None when no run measured it."""
    shares = [w['saturation']['max'] for s in sets for w in s['winds']
              if (w.get('saturation') or {}).get('max') is not None]
    return max(shares) if shares else None


def notes_lines(sets):
    """What the tables alone do not say: sets the rig's end stops hold (true RMSE beyond
    :data:`STOPS_DEG`), and sets whose true pitch RMSE is more than twice the estimate's (the
    estimator's bias, invisible to the paper's metric)."""
    out = []
    for s in sets:
        for axis in ('pitch', 'roll'):
            stops = [w['wind_knots'] for w in s['winds']
                     if (_rmse(w, 'truth', axis) or 0.0) > STOPS_DEG]
            if stops:
                out.append(f'- {s["label"]}: at {", ".join(f"{w:g}" for w in stops)} kn the '
                           f'{axis} axis rests at the rig\'s end stop (true RMSE beyond '
                           f'{STOPS_DEG:g}°): these gains do not hold it against the wind.')
        ratios = [(_rmse(w, 'truth', 'pitch') or 0.0) / max(_rmse(w, 'estimate', 'pitch'), 1e-9)
                  for w in s['winds'] if w.get('ok')]
        if ratios and min(ratios) > 2.0:
            w0 = next(w for w in s['winds'] if w.get('ok'))
            vs = w0.get('rmse_estimate_vs_truth_deg') or {}
            out.append(f'- {s["label"]}: the true pitch RMSE is {_span(ratios)}× the '
                       'estimate\'s: the loop holds the *estimate* at '
                       'zero and the truth sits at the estimator\'s bias (estimate vs truth '
                       f'{_f(vs.get("pitch"))}° pitch, {_f(vs.get("roll"))}° roll at '
                       f'{w0["wind_knots"]:g} kn). The paper\'s metric cannot see this; '
                       '`--metric truth` tunes against the true attitude.')
    return out


def limits_text(sets):
    """Where the model is weaker than the rig, with this verification's numbers."""
    paper = _paper()
    base = next((s for s in sets if s['label'] == BAR_BASELINE), None)
    ours = _by_wind(base).get(8.0, {}) if base else {}
    roll, pitch = _rmse(ours, 'estimate', 'roll'), _rmse(ours, 'estimate', 'pitch')
    numbers = ''
    if roll is not None and pitch is not None:
        numbers = (f' With MultiWii\'s defaults at 8 kn this verification gives {roll:.2f}° roll '
                   f'and {pitch:.2f}° pitch where the paper\'s rig gave '
                   f'{paper[8.0]["roll"]:.2f}° and {paper[8.0]["pitch"]:.2f}°.')
    return (
        'The simulated test bed is far quieter in roll than the paper\'s rig.' + numbers + ' The '
        'real fan\'s turbulence, a rig that is not symmetric and its friction shake roll; ours '
        'sees an almost pure head wind with Dryden turbulence. Pitch is modelled through one '
        'fitted coefficient (blade flapping, fitted so that 8 kn gives the paper\'s nose-up '
        'offset); 9 and 10 kn are predictions of that fit. So the tuned gains are tuned to the '
        'pitch response to a steady head wind, to our MPU6050 model and to our estimator: the '
        'pitch RMSE they reach here is what they promise against *that* disturbance. They '
        'promise nothing measurable about roll (the model gives the tuner almost no roll error '
        'to reduce), and their margins against what the model leaves out — frame flex and '
        'propeller vibration in the IMU, ESC non-linearity, servo backlash beyond the dead '
        'band, a fan whose gusts are not Dryden — are only as good as the perturbations of '
        '`bicopter sweep`. Fly them first on the rig with the wind off, then at 8 kn, and '
        'compare with this table before trusting the 9 and 10 kn columns.')


def plot_rmse(sets, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    winds = _winds(sets)
    paper = _paper()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    width = 0.8 / max(1, len(sets))
    x = np.arange(len(winds))
    for k, s in enumerate(sets):
        rows = _by_wind(s)
        for ax, axis in zip(axes[:2], ('pitch', 'roll')):
            est = [_rmse(rows.get(w, {}), 'estimate', axis) for w in winds]
            tru = [_rmse(rows.get(w, {}), 'truth', axis) for w in winds]
            pos = x - 0.4 + width * (k + 0.5)
            ax.bar(pos, [np.nan if v is None else v for v in est], width, label=s['label'])
            ax.plot(pos, [np.nan if v is None else v for v in tru], 'k.', ms=6,
                    label='true attitude' if k == 0 else None)
        sat = [((rows.get(w) or {}).get('saturation') or {}).get('max') for w in winds]
        axes[2].bar(x - 0.4 + width * (k + 0.5), [np.nan if v is None else 100 * v for v in sat],
                    width, label=s['label'])
    for ax, axis in zip(axes[:2], ('pitch', 'roll')):
        ax.plot(x, [paper.get(w, {}).get(axis, np.nan) for w in winds], 'r_', ms=30, mew=2,
                label='paper (hardware)')
        ax.set_title(f'{axis} RMSE, estimate vs setpoint (bars), true (dots)')
        ax.set_ylabel('deg')
    axes[2].set_title('worst actuator at a mixer limit')
    axes[2].set_ylabel('% of armed time')
    worst = saturated(sets)
    # Bars of height 0 alone would leave matplotlib a ±0.05 axis around nothing.
    axes[2].set_ylim(0.0, max(1.0, 110 * (worst or 0.0)))
    if not worst:
        axes[2].text(0.5, 0.5, 'no actuator reached a mixer limit' if worst == 0.0
                     else 'saturation not measured', transform=axes[2].transAxes,
                     ha='center', va='center')
    for ax in axes:
        ax.set_xticks(x, [f'{w:g} kn' for w in winds])
        ax.grid(True, axis='y', alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def plot_steps(sets, path):
    """One panel per step axis: the first measured step of every set (the estimate solid, the
    true attitude thin; aircraft signs), the setpoint dashed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    axes_names = list(dict.fromkeys(st['axis'] for s in sets for st in s['steps']))
    if not axes_names:
        return None
    fig, axes = plt.subplots(1, len(axes_names), figsize=(6.5 * len(axes_names), 4),
                             squeeze=False)
    for ax, axis in zip(axes[0], axes_names):
        sign = AIRCRAFT_SIGNS[('roll', 'pitch', 'yaw').index(axis)]
        drawn_sp = False
        for s in sets:
            st = next((x for x in s['steps'] if x['axis'] == axis and x.get('ok')), None)
            if st is None or not st.get('series') or not Path(st['series']).exists():
                continue
            d = np.load(st['series'])
            t0 = st['steps'][0]['t_s']
            m = (d['t'] >= t0 - 0.5) & (d['t'] <= t0 + st['half_s'])
            if not drawn_sp:
                ax.plot(d['t'][m] - t0, sign * np.degrees(d['setpoint'][m]), 'k--', lw=1,
                        label='setpoint')
                drawn_sp = True
            line, = ax.plot(d['t'][m] - t0, sign * np.degrees(d['estimate'][m]), lw=1.2,
                            label=s['label'])
            ax.plot(d['t'][m] - t0, sign * np.degrees(d['truth'][m]), lw=0.6, alpha=0.6,
                    color=line.get_color())
        ax.set_title(f'{axis} step, still air (estimate; thin: true attitude)')
        ax.set_xlabel('s after the step')
        ax.set_ylabel(f'{axis} (deg, aircraft signs)')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def write_report(sets, out, context=(), model=None, tuned_label=None):
    """Write ``report.md``, ``verification.json``, ``rmse.png`` and ``steps.png`` into ``out``;
    ``context``: lines on what was tuned (the result header); ``tuned_label``: the set the bar
    (beat MultiWii's defaults on pitch at every wind) is judged for. Returns (path of
    report.md, the bar's verdict: True, False or None when undecided or not asked)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'verification.json').write_text(json.dumps({'sets': sets, 'model': model},
                                                      indent=1, default=str))
    plots = []
    try:
        plots.append(plot_rmse(sets, out / 'rmse.png'))
        steps_png = plot_steps(sets, out / 'steps.png')
        if steps_png:
            plots.append(steps_png)
    except ImportError:
        pass
    verdict_lines, met = bar_verdict(sets, tuned_label)
    first = sets[0] if sets else {}
    parts = ['# Gain sets through the ROS graph', '']
    parts += [f'> {line}' for line in context] + ([''] if context else [])
    parts += [
        'Every set flown through the full ROS graph in lockstep (`bicopter_bringup.launcher.'
        'launch`, what `bicopter launch` runs; loop nodes composed in one process, the same '
        'result to the last digit), the paper\'s test-bed runs: seed '
        f'{first.get("seed", "–")}, the fan on at 8 s, RMSE over {first.get("duration_s", 28):g} '
        's after the profile\'s start-up skip (3 s) against the zero setpoint. Bags and '
        'per-run plots under `runs/`.', '',
        '## Gains', '', 'MultiWii sets in the board\'s u8 units (P8, I8, D8, LEVEL P8, I8); '
        'textbook sets in µs/rad, µs/(rad·s), µs·s/rad.', '', gains_table(sets), '',
        '## RMSE of the estimate (the paper\'s metric), degrees', '', rmse_table(sets, 'estimate'),
        '', '## RMSE of the true attitude, degrees', '', rmse_table(sets, 'truth'), '']
    if verdict_lines:
        parts += ['## Bar: the tuned set against MultiWii\'s defaults on pitch', '',
                  *verdict_lines, '', 'Bar ' + {True: 'met', False: 'NOT met',
                                               None: 'undecided'}[met] + '.', '']
    parts += ['## Actuator saturation', '', 'Share of armed time (%) the worst actuator spent at '
              'a mixer limit over the RMSE window.', '', saturation_table(sets), '']
    if saturated(sets) == 0.0:
        parts += ['No actuator of any set reached a mixer limit in any run.', '']
    if any(s['steps'] for s in sets):
        step = next(st for s in sets for st in s['steps'])
        parts += ['## Step response', '', f'Square wave of ±{step["amplitude_deg"]:g}° on the '
                  f'setpoint every {step["half_s"]:g} s in still air, steps after the vehicle '
                  'has armed, mean over the steps, of the estimate (what the loop holds to the '
                  'setpoint; the true attitude sits beside it by the estimator\'s bias, no '
                  'property of the gains). Settling: within ±5 % of the step (at least ±0.5°) '
                  'for good.', '', step_table(sets), '']
    if model:
        parts += ['## The fast loop beside the graph', '', 'The tuning objective and the pitch '
                  'RMSE of the estimate per wind (mean over the seeds) in the fast loop, where '
                  'the fan comes on earlier and the window is all wind, and in the graph.', '',
                  model_table(sets, model), '']
    notes = notes_lines(sets)
    if notes:
        parts += ['## Notes', '', *notes, '']
    parts += ['## What the model promises, and what it does not', '', limits_text(sets), '']
    if plots:
        parts += ['## Plots', ''] + [f'![{p.stem}]({p.name})' for p in plots] + ['']
    path = out / 'report.md'
    path.write_text('\n'.join(parts))
    return path, met
