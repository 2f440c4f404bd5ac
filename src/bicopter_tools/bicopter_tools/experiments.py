"""The paper's experiments as one command: test bed at 8/9/10 kn and the indoor flight, recorded.

Each run is started through the launcher's Python API (:func:`bicopter_bringup.launcher.launch`)
with the lockstep clock and a fixed seed, recorded to ``<out>/<run name>`` by the recorder node,
and then analysed from its bag (:mod:`bicopter_tools.analysis`), so the numbers in the table
are those anyone can recompute with ``bicopter analyze``.

How the paper measured (docs/design.md, "The paper, read carefully"): RMSE of roll and pitch of the
board's own estimate against a zero setpoint over the run, "up to 28 seconds" (10 000 samples at
2.8 ms). Ours is computed the same way — the ``attitude`` estimate against zero over a window of
``duration`` seconds of sim time that starts after the profile's ``rmse_skip`` (arming, spin-up,
take-off) — and also for the true attitude (``sim/state``) against zero, which the hardware could
not measure.
"""

from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
import time

import numpy as np

from .analysis import metrics
from .analysis.series import load_run

PAPER_SAMPLE_WINDOW_S = 28.0


#: The fan-jet disturbance model (``bicopter_sim.wind``, turbulence 'jet') with the hubs' turbulence
#: intensity fitted so that the 8-kn run's roll RMSE is the paper's 1.8868° (in process,
#: ``bicopter_tools.closed_loop``, seed 1: 0.35 gave 2.02°, 0.45 gave 2.53°, linear in between;
#: docs/simulator.md); at 9 and 10 kn the same model predicts.
JET_INTENSITY = 0.33
JET = {'plant.turbulence': 'jet', 'plant.jet_intensity': JET_INTENSITY}


@dataclass(frozen=True)
class PaperRun:
    """One of the paper's experiments and the RMSE (deg) it reports; ``overrides`` are node
    parameters of this run (``{'node.parameter': value}``)."""

    name: str
    profile: str
    wind_knots: float
    paper_rmse_deg: dict
    note: str = ''
    overrides: dict = field(default_factory=dict)


PAPER_RUNS = (
    PaperRun('testbed_8kn', 'testbed', 8.0, {'roll': 1.8868, 'pitch': 3.6764}),
    PaperRun('testbed_9kn', 'testbed', 9.0, {'roll': 2.7628, 'pitch': 4.2332}),
    PaperRun('testbed_10kn', 'testbed', 10.0, {'roll': 3.9183, 'pitch': 9.9868}),
    PaperRun('flight', 'flight', 0.0, {'roll': 2.3728, 'pitch': 4.4219},
             note='paper: yaw oscillates about ±35° in flight'),
)
#: The test-bed runs again with the fan-jet model (:data:`JET`): the rows beside the old.
JET_RUNS = (
    PaperRun('testbed_8kn_jet', 'testbed', 8.0, {'roll': 1.8868, 'pitch': 3.6764},
             note='fan jet: its hub intensity fitted here, on roll', overrides=JET),
    PaperRun('testbed_9kn_jet', 'testbed', 9.0, {'roll': 2.7628, 'pitch': 4.2332},
             note='fan jet: predicted', overrides=JET),
    PaperRun('testbed_10kn_jet', 'testbed', 10.0, {'roll': 3.9183, 'pitch': 9.9868},
             note='fan jet: predicted', overrides=JET),
)


@dataclass
class RunOutcome:
    """What one experiment run gave."""

    run: PaperRun
    bag: str
    ok: bool
    message: str = ''
    rmse_estimate_deg: dict = field(default_factory=dict)   # vs zero setpoint (paper's way)
    rmse_truth_deg: dict = field(default_factory=dict)      # true attitude vs zero
    rmse_estimate_vs_truth_deg: dict = field(default_factory=dict)
    yaw_amplitude_deg: float = math.nan                      # half the peak-to-peak (true)
    samples: int = 0
    window_s: tuple = (0.0, 0.0)
    wall_s: float = 0.0
    plot: str = ''


def measure(bag, skip, duration, origin=0.0):
    """RMSE of a recorded run over [skip, skip + duration] s after ``origin``, the paper's way
    and ours. ``origin`` 0 = sim time of a lockstep run; None = the first recorded estimate.

    Returns ``((estimate vs 0, truth vs 0, estimate vs truth, yaw amplitude, samples, window),
    run series)``.
    """
    run = load_run(bag, origin=origin)
    run.setpoint = None  # the paper measured against a zero setpoint
    end = skip + duration
    table = metrics.rmse_table(run, start=skip, end=end)
    m = metrics.window(run, skip, end)
    t = run.estimate.t[m]
    yaw_amp = math.nan
    if run.truth is not None and len(run.truth):
        tm = (run.truth.t >= skip) & (run.truth.t <= end)
        yaw = np.degrees(np.unwrap(run.truth.rpy[tm, 2]))
        if len(yaw):
            yaw_amp = float((yaw.max() - yaw.min()) / 2)
    return (table['estimate_vs_setpoint'], table.get('truth_vs_setpoint', {}),
            table.get('estimate_vs_truth', {}), yaw_amp, int(m.sum()),
            (float(t[0]), float(t[-1])) if len(t) else (0.0, 0.0)), run


def run_paper(out_dir, duration=PAPER_SAMPLE_WINDOW_S, seed=1, only=None, skip=None,
              progress=None, launch_fn=None, plots=True, clock='lockstep', domain_id=None,
              profile=None, overrides=None, launch_kwargs=None):
    """Run the paper's experiments; return ``[RunOutcome]``.

    ``duration``: measured window per run (s of sim time); ``skip``: seconds before it (default:
    the profile's ``rmse_skip``); ``only``: run names to run (default all); ``progress(done,
    total, text)`` is called before and after each run; ``launch_fn`` defaults to the launcher's
    :func:`launch` (tests inject a stand-in); ``domain_id`` goes to it (default: the
    environment's ``ROS_DOMAIN_ID``). ``profile`` replaces the profile of every selected run
    (e.g. ``testbed_textbook``), ``overrides`` (``{'node.parameter': value}``, e.g. gains) go to
    every run, ``launch_kwargs`` are further arguments of ``launch_fn`` (e.g. ``composed``).
    """
    from bicopter_bringup.profiles import load_profile
    if launch_fn is None:
        from bicopter_bringup.launcher import launch as launch_fn
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    every = PAPER_RUNS + JET_RUNS
    runs = [r for r in every if not only or r.name in only]
    unknown = sorted(set(only or ()) - {r.name for r in every})
    if unknown:
        raise ValueError(f'unknown run {", ".join(unknown)}; runs: '
                         f'{", ".join(r.name for r in every)}')
    outcomes = []
    say = progress or (lambda done, total, text: None)
    for i, run in enumerate(runs):
        run_profile = profile or run.profile
        run_skip = load_profile(run_profile).rmse_skip if skip is None else float(skip)
        bag = out / run.name
        if bag.exists():
            raise ValueError(f'{bag} exists already; choose another --out directory')
        say(i, len(runs), f'{run.name}: running ({run_skip + duration:.1f} s sim)')
        t_wall = time.monotonic()
        result = launch_fn(run_profile, wind_knots=run.wind_knots, duration=run_skip + duration,
                           seed=seed, clock=clock, record=str(out),
                           overrides={**run.overrides, **(overrides or {}),
                                      'recorder.bag_name': run.name},
                           domain_id=domain_id, rmse_skip=run_skip, **(launch_kwargs or {}))
        outcome = RunOutcome(run, str(bag), False, wall_s=time.monotonic() - t_wall)
        if getattr(result, 'failed_node', ''):
            outcome.message = f'node {result.failed_node} failed: {result.stopped_by}'
        elif getattr(result, 'error', ''):  # e.g. a stray publisher on a loop topic
            outcome.message = f'run ended in error: {result.error}'
        elif not bag.exists():
            outcome.message = f'no bag at {bag} (recorder did not start?)'
        else:
            from bicopter_bags.errors import BagError
            try:
                (outcome.rmse_estimate_deg, outcome.rmse_truth_deg,
                 outcome.rmse_estimate_vs_truth_deg, outcome.yaw_amplitude_deg,
                 outcome.samples, outcome.window_s), series = measure(
                    bag, run_skip, duration, 0.0 if clock == 'lockstep' else None)
                outcome.ok = outcome.samples > 0
                outcome.message = '' if outcome.ok else 'no estimate samples in the window'
                if plots and outcome.ok:
                    from .analysis.plots import plot_attitude
                    outcome.plot = str(plot_attitude(
                        series, out / f'{run.name}_attitude.png',
                        title=f'{run.name}: {run_profile}, wind {run.wind_knots:g} kn, '
                              f'seed {seed} (aircraft signs: pitch nose up +, yaw right +)'))
            except BagError as exc:
                outcome.message = str(exc)
        outcomes.append(outcome)
        say(i + 1, len(runs), f'{run.name}: ' + ('done' if outcome.ok else outcome.message))
    return outcomes


def _f(v):
    return '–' if v is None or (isinstance(v, float) and math.isnan(v)) else f'{v:.4f}'


def markdown_table(outcomes, duration):
    """The paper's RMSE table with ours beside it (degrees), from the runs' outcomes."""
    return results_table(outcomes_json(outcomes, duration, None))


def results_table(data):
    """The paper's RMSE table with ours beside it (degrees), from a ``results.json``
    (:func:`outcomes_json`): what ``results.md`` and docs/experiments.md show."""
    lines = [f'RMSE (°) over {data["duration_s"]:g} s of sim time per run, against a zero '
             'setpoint. paper = board estimate on hardware; sim est = our estimate (paper\'s '
             'measure); sim true = true attitude.', '',
             '| run | roll paper | roll sim est | roll sim true | pitch paper | pitch sim est '
             '| pitch sim true | est−true roll | est−true pitch |',
             '|---|---|---|---|---|---|---|---|---|']
    runs = data['runs']
    for r in runs:
        p, e, t, d = (r['paper_rmse_deg'], r['rmse_estimate_deg'], r['rmse_truth_deg'],
                      r['rmse_estimate_vs_truth_deg'])
        lines.append(f'| {r["name"]} | {_f(p.get("roll"))} | {_f(e.get("roll"))} | '
                     f'{_f(t.get("roll"))} | {_f(p.get("pitch"))} | {_f(e.get("pitch"))} | '
                     f'{_f(t.get("pitch"))} | {_f(d.get("roll"))} | {_f(d.get("pitch"))} |')
    for r in runs:
        if r['name'] == 'flight' and r['ok'] and r['yaw_amplitude_deg'] is not None:
            lines.append(f'\n{r["name"]}: the true yaw oscillates ±{r["yaw_amplitude_deg"]:.1f}° '
                         f'(half its peak-to-peak over the window; {r.get("note", "")}).')
    if any(r.get('jet') for r in runs):
        lines.append(f'\n`_jet` rows: the fan-jet disturbance model (hub turbulence intensity '
                     f'{JET_INTENSITY:g}, fitted on the 8-kn roll RMSE); the 9 and 10 kn jet rows '
                     'are its predictions. The other test-bed rows: the uniform head wind with '
                     'Dryden turbulence.')
    for r in runs:
        if not r['ok']:
            lines.append(f'\n{r["name"]}: FAILED — {r["message"]}')
    return '\n'.join(lines) + '\n'


def provenance(argv=None):
    """When, from which tree and by what command a set of runs was made: ``{'date_utc',
    'commit', 'command'}``. ``commit`` is the short git commit of the source tree (``+dirty``
    with uncommitted changes to tracked files), None outside a git checkout."""
    import datetime
    import subprocess
    here = Path(__file__).resolve().parent

    def git(*args):
        return subprocess.run(['git', '-C', str(here), *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
    try:
        commit = git('rev-parse', '--short', 'HEAD')
        if git('status', '--porcelain', '--untracked-files=no'):
            commit += '+dirty'
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {'date_utc': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M'),
            'commit': commit, 'command': ' '.join(argv) if argv else None}


def outcomes_json(outcomes, duration, seed, made=None):
    """Everything the table shows, per run; ``made``: :func:`provenance` of the set."""
    return {'duration_s': duration, 'seed': seed, 'made': made, 'runs': [{
        'name': o.run.name, 'profile': o.run.profile, 'wind_knots': o.run.wind_knots,
        'jet': o.run.overrides.get('plant.turbulence') == 'jet', 'note': o.run.note,
        'ok': o.ok, 'message': o.message, 'bag': o.bag, 'plot': o.plot,
        'paper_rmse_deg': o.run.paper_rmse_deg, 'rmse_estimate_deg': o.rmse_estimate_deg,
        'rmse_truth_deg': o.rmse_truth_deg,
        'rmse_estimate_vs_truth_deg': o.rmse_estimate_vs_truth_deg,
        'yaw_amplitude_deg': None if math.isnan(o.yaw_amplitude_deg) else o.yaw_amplitude_deg,
        'samples': o.samples, 'window_s': list(o.window_s), 'wall_s': o.wall_s,
    } for o in outcomes]}


class ProgressBar:
    """A one-line text progress bar on a stream (redrawn with ``\\r`` on a terminal)."""

    def __init__(self, stream=None, width=24):
        self.stream = stream or sys.stderr
        self.width = width
        self.start = time.monotonic()
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()

    def __call__(self, done, total, text):
        filled = int(self.width * done / max(total, 1))
        bar = '#' * filled + '-' * (self.width - filled)
        line = f'[{bar}] {done}/{total} {time.monotonic() - self.start:6.0f} s  {text}'
        if self.tty:
            self.stream.write('\r\033[K' + line + ('\n' if done == total else ''))
        else:
            self.stream.write(line + '\n')
        self.stream.flush()
