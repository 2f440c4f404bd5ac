"""Gain sets through the full ROS graph in lockstep: RMSE per wind, saturation, step response.

The fast loop (:mod:`.evaluation`) is a model of the graph, not the graph: the arming time, the
estimator's calibration start and the message timing differ. A tuned set is therefore flown
again here the way ``bicopter launch`` and ``bicopter experiment paper`` fly it — every node its
own process (or ``composed='loop'``: the same nodes in one process, the same lockstep result to
the last digit), the plant owning time, the recorder writing a bag — and measured from the bag:

- per wind (8, 9, 10 kn): the paper's RMSE (the estimate against the zero setpoint over 28 s
  after the profile's ``rmse_skip``, fan on at 8 s; :func:`bicopter_tools.experiments.
  run_paper`), the true attitude's RMSE beside it, and the share of armed time each actuator
  spent at a mixer limit (:func:`bicopter_tools.analysis.metrics.saturation`);
- per step axis: a square wave of ±``amplitude`` on the setpoint in still air, and the rise time
  (10→90 %), overshoot and settling time (±5 % of the step, at least ±0.5°) of the estimate —
  what the loop holds to the setpoint; the true attitude sits beside it by the estimator's bias
  (0.4–0.8° here), which is no property of the gains — for each step once the vehicle is armed
  (:func:`bicopter_tools.analysis.metrics.steps`).

Every run's numbers are stored beside its bag under ``<out>/runs/<set key>/``; a run whose
numbers are there is not flown again, so a report can be written again from a finished
verification in seconds. The key is a hash of everything the run depends on (form and gains,
seed, window, step settings).
"""

from dataclasses import dataclass
import hashlib
import json
import math
from pathlib import Path
import re
import shutil

import numpy as np

from .gains import AXES, GainSet

WINDS = (8.0, 9.0, 10.0)  # the paper's test-bed runs (experiments.PAPER_RUNS)
PROFILES = {'multiwii': 'testbed', 'textbook': 'testbed_textbook'}


@dataclass(frozen=True)
class StepPlan:
    """A square wave of ±``amplitude_deg`` on ``axis`` with half-period ``half_s`` (s) in still
    air; steps from ``first_s`` on (the vehicle calibrates and arms before) are measured,
    ``count`` of them."""

    amplitude_deg: float = 5.0
    half_s: float = 5.0
    first_s: float = 5.0
    count: int = 3

    @property
    def duration(self):
        return self.first_s + self.count * self.half_s


def paper_set():
    """The paper's flight table (tab:pid terbang) in the MultiWii form."""
    return GainSet.preset('flight').replace(label='paper flight table')


def multiwii_defaults():
    """MultiWii 2.4's default PIDs = the paper's test-bed table (docs/paper_decisions)."""
    return GainSet.preset('testbed').replace(label='MultiWii defaults')


def pole_placement_set():
    """The paper's pole placement (``bicopter tune``: s² + 331 s + 1950 on the roll model
    b = 1939.7 → Kp 1.0053 N/rad, Kd 0.1706 N·s/rad) in the textbook node's µs units for the
    default vehicle's thrust slope, ki 0, on roll and pitch (the paper designs roll only and
    flies the same law on pitch); yaw keeps the textbook preset."""
    from bicopter_control.pole_placement import from_polynomial, to_microseconds

    from .gains import default_thrust_slope
    pd = from_polynomial(331.0, 1950.0, 1939.7)
    slope = default_thrust_slope()[0]
    changes = {}
    for axis in ('roll', 'pitch'):
        changes.update({f'{axis}.kp': to_microseconds(pd.kp, slope),
                        f'{axis}.kd': to_microseconds(pd.kd, slope), f'{axis}.ki': 0.0})
    return GainSet.preset('textbook').replace(label='pole placement', **changes)


def comparison_sets(tuned=None):
    """The sets a report puts side by side: the paper's, MultiWii's defaults, the pole
    placement and (if given) the tuned one."""
    sets = [paper_set(), multiwii_defaults(), pole_placement_set()]
    return sets + ([tuned] if tuned is not None else [])


def overrides(gains):
    """``{'pid_<axis>.<name>': value}`` for the launcher: the form and every gain parameter, typed
    as the node declares them (a double stays a double even if the file said ``23``)."""
    out = {}
    for axis in AXES:
        out[f'pid_{axis}.form'] = gains.form
        out.update({f'pid_{axis}.{k}': v for k, v in gains.node_values(axis).items()})
    return out


def set_key(gains, seed, duration, step_plan, step_axes):
    """A short hash of what a set's verification runs depend on."""
    text = json.dumps({'form': gains.form, 'gains': gains.to_params(), 'seed': seed,
                       'duration': duration, 'step': step_plan.__dict__,
                       'step_axes': list(step_axes)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def slug(label):
    return re.sub(r'[^A-Za-z0-9]+', '_', label).strip('_').lower() or 'gains'


def _finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def saturation_of(bag, start, end):
    """``{'max': share, 'actuators': {name: share}}``: the share of armed time each actuator was
    at a mixer limit over [start, end] s of sim time, and the largest of them."""
    from ..analysis import metrics
    from ..analysis.series import load_run
    run = load_run(bag, origin=0.0)
    per = {name: v['fraction'] for name, v in metrics.saturation(run, start=start,
                                                                   end=end).items()}
    return {'max': max(per.values()) if per else None, 'actuators': per}


def wind_runs(gains, out, seed=1, duration=28.0, winds=WINDS, progress=None, launch_kwargs=None,
              domain_id=None):
    """The paper's test-bed runs of ``gains`` at ``winds``: a list of dicts (wind, ok, message,
    RMSE of the estimate and of the truth per axis in degrees, saturation, samples, wall time,
    bag, plot), each stored as ``<out>/<run>.json`` and taken from there when present.
    ``launch_kwargs`` go to the launcher (e.g. ``composed``), ``domain_id`` too (default: the
    environment's)."""
    from ..experiments import PAPER_RUNS, run_paper
    names = {r.wind_knots: r.name for r in PAPER_RUNS if r.profile == 'testbed'}
    unknown = [w for w in winds if float(w) not in names]
    if unknown:
        raise ValueError(f'verification winds are the paper\'s {sorted(names)} kn, not {unknown}')
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for wind in winds:
        name = names[float(wind)]
        stored = out / f'{name}.json'
        if stored.exists():
            results.append(json.loads(stored.read_text()))
            continue
        if (out / name).exists():  # a bag without its numbers: an interrupted run
            shutil.rmtree(out / name)
        [o] = run_paper(out, duration=duration, seed=seed, only=[name], progress=progress,
                        profile=PROFILES[gains.form], overrides=overrides(gains),
                        launch_kwargs=launch_kwargs, domain_id=domain_id)
        row = {'wind_knots': float(wind), 'ok': o.ok, 'message': o.message,
               'rmse_estimate_deg': o.rmse_estimate_deg, 'rmse_truth_deg': o.rmse_truth_deg,
               'rmse_estimate_vs_truth_deg': o.rmse_estimate_vs_truth_deg,
               'samples': o.samples, 'window_s': list(o.window_s), 'wall_s': o.wall_s,
               'bag': o.bag, 'plot': o.plot, 'saturation': None}
        if o.ok:
            row['saturation'] = saturation_of(o.bag, *o.window_s)
            stored.write_text(json.dumps(row, indent=1))
        results.append(row)
    return results


def step_run(gains, axis, out, plan=StepPlan(), seed=1, launch_kwargs=None, domain_id=None):
    """A square wave on ``axis`` in still air through the graph: a dict with the mean rise time,
    overshoot and settling time over the measured steps (None where a step never got there:
    settling is then reported as not within the half-period), each step's numbers, and the
    series of the axis (``<out>/steps_<axis>.npz``: t s, setpoint, truth and estimate rad)."""
    from bicopter_bags.errors import BagError

    from ..analysis import metrics
    from ..analysis.series import load_run
    from bicopter_bringup.launcher import launch
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = f'steps_{axis}'
    stored = out / f'{name}.json'
    if stored.exists():
        return json.loads(stored.read_text())
    if (out / name).exists():
        shutil.rmtree(out / name)
    sets = {**overrides(gains), 'setpoint.mode': 'steps', 'setpoint.axis': axis,
            'setpoint.amplitude': math.radians(plan.amplitude_deg),
            'setpoint.period': 2 * plan.half_s, 'recorder.bag_name': name}
    result = launch(PROFILES[gains.form], wind_knots=0.0, duration=plan.duration, seed=seed,
                    clock='lockstep', record=str(out), overrides=sets, domain_id=domain_id,
                    rmse_skip=plan.first_s - 1.0, **(launch_kwargs or {}))
    row = {'axis': axis, 'ok': False, 'message': '', 'amplitude_deg': plan.amplitude_deg,
           'half_s': plan.half_s, 'steps': [], 'wall_s': result.wall_time}
    if result.failed_node or not (out / name).exists():
        row['message'] = result.error or result.stopped_by or 'no bag'
        return row
    try:
        run = load_run(out / name, origin=0.0)
    except BagError as exc:
        row['message'] = str(exc)
        return row
    i = AXES.index(axis)
    found = [s for s in metrics.steps(run, use_truth=False) if s['axis'] == axis
             and plan.first_s - 1e-6 <= s['t_s'] < plan.duration - 1e-6]
    row['steps'] = found
    row['ok'] = len(found) > 0
    if not found:
        row['message'] = 'no setpoint step measured'
        return row
    for key in ('rise_s', 'overshoot_pct', 'settling_s'):
        values = [s[key] for s in found]
        row[key] = None if any(v is None for v in values) else float(np.mean(values))
    t = run.estimate.t
    m = t >= plan.first_s - plan.half_s
    sp = metrics.hold(run.setpoint, t[m])[:, i]
    truth = metrics.interpolate(run.truth, t[m])[:, i] if run.truth is not None else t[m] * np.nan
    np.savez_compressed(out / f'{name}.npz', t=t[m], setpoint=sp, truth=truth,
                        estimate=run.estimate.rpy[m, i])
    row['series'] = str(out / f'{name}.npz')
    stored.write_text(json.dumps(row, indent=1))
    return row


def verify_set(gains, out, seed=1, duration=28.0, winds=WINDS, step_axes=('pitch', 'roll'),
               step_plan=StepPlan(), progress=None, launch_kwargs=None, domain_id=None):
    """Everything the report needs of one set: ``{'label', 'form', 'profile', 'key', 'dir',
    'gains', 'seed', 'duration_s', 'winds': [wind_runs rows], 'steps': [step_run rows]}``;
    ``progress(done, total, text)`` before and after each run."""
    key = set_key(gains, seed, duration, step_plan, step_axes)
    where = Path(out) / 'runs' / f'{slug(gains.label)}-{key}'
    where.mkdir(parents=True, exist_ok=True)
    gains.dump(where / 'gains.yaml', f'{gains.label}: verified through the ROS graph')
    say = progress or (lambda done, total, text: None)
    rows = wind_runs(gains, where, seed, duration, winds,
                     lambda d, t, text: say(d, t, f'{gains.label}, {text}'), launch_kwargs,
                     domain_id)
    steps = []
    for axis in step_axes:
        say(0, 1, f'{gains.label}, {axis} steps: running ({step_plan.duration:g} s sim)')
        steps.append(step_run(gains, axis, where, step_plan, seed, launch_kwargs, domain_id))
        say(1, 1, f'{gains.label}, {axis} steps: ' + ('done' if steps[-1]['ok']
                                                     else steps[-1]['message']))
    return {'label': gains.label, 'form': gains.form, 'profile': PROFILES[gains.form],
            'key': key, 'dir': str(where), 'gains': gains.to_params(), 'seed': seed,
            'duration_s': duration, 'winds': rows, 'steps': steps}


def model_check(sets, scenarios, executor, objective):
    """What the fast loop predicts for each set on the tuning scenarios: ``[{'label',
    'objective', 'details', 'rmse_pitch_deg': {wind: mean over seeds}, 'rmse_roll_deg': …}]``
    (the estimate's RMSE, the paper's metric)."""
    pairs = [(g, s) for g in sets for s in scenarios]
    runs = executor.evaluate(pairs)
    out = []
    for k, g in enumerate(sets):
        mine = runs[k * len(scenarios):(k + 1) * len(scenarios)]
        value, details = objective(mine)
        row = {'label': g.label, 'objective': value, 'details': details}
        for axis in ('roll', 'pitch'):
            by_wind = {}
            for m in mine:
                by_wind.setdefault(m.scenario.wind_knots, []).append(m.rmse[axis])
            row[f'rmse_{axis}_deg'] = {w: float(np.mean(v)) for w, v in sorted(by_wind.items())}
        out.append(row)
    return out
