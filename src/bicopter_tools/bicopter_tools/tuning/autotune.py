"""``bicopter autotune``: search a gain set that minimises the robust objective, with optuna.

The search space is the form's own units: for the MultiWii form the board's u8 integers (P8,
I8, D8 and LEVEL P8, I8 per axis; the gain set carries them as the GUI shows them, P8/10 …),
for the textbook form kp, ki, kd in µs per rad (log-uniform kp and kd). Each trial evaluates
the candidate on every scenario (winds × seeds) through an executor; trials are asked and told
in batches so a pool or a cluster stays busy. The study lives in an SQLite file: running the
same command again resumes it (trials interrupted mid-way are marked failed).

``shared_level``: MultiWii boards have one LEVEL PID for roll and pitch (``conf.pid[PIDLEVEL]``);
with it the LEVEL gains are one pair of trial parameters, ``level.level_kp`` and
``level.level_ki``, set on both axes, so the result can go on a board.
"""

from dataclasses import dataclass
import math

from .evaluation import Objective
from .gains import MULTIWII_SCALE

#: (name, low, high) per tuned parameter and form; MultiWii values are the u8 integers.
SPACES = {
    'multiwii': (('kp', 5, 120), ('ki', 0, 200), ('kd', 0, 100), ('level_kp', 10, 250),
                 ('level_ki', 0, 100)),
    'textbook': (('kp', 20.0, 3000.0), ('ki', 0.0, 1000.0), ('kd', 1.0, 300.0)),
}
SAMPLERS = ('tpe', 'cmaes')


LEVELLED = ('roll', 'pitch')


def _key(axis, name, shared_level):
    """The trial parameter of ``axis``'s ``name`` (``level.level_kp`` when shared)."""
    return f'level.{name}' if shared_level and name.startswith('level_') else f'{axis}.{name}'


def _targets(key):
    """The gain-set keys a trial parameter sets: ``level.level_kp`` → roll's and pitch's."""
    axis, name = key.split('.', 1)
    return [f'{a}.{name}' for a in LEVELLED] if axis == 'level' else [key]


def _space(base, axes, shared_level):
    """``[(key, name, lo, hi)]`` of the tuned trial parameters, each once."""
    if shared_level and base.form != 'multiwii':
        raise ValueError('--shared-level is for the MultiWii form (its LEVEL PID)')
    out = {}
    for axis in axes:
        for name, lo, hi in SPACES[base.form]:
            if name.startswith('level_') and axis not in LEVELLED:
                continue
            out.setdefault(_key(axis, name, shared_level), (name, lo, hi))
    return [(k, *v) for k, v in out.items()]


def suggest(trial, base, axes, shared_level=False):
    """The candidate :class:`GainSet` of an optuna ``trial``: ``base`` with the tuned
    parameters of ``axes`` replaced."""
    changes = {}
    for key, name, lo, hi in _space(base, axes, shared_level):
        if base.form == 'multiwii':
            value = trial.suggest_int(key, lo, hi) / MULTIWII_SCALE[name]
        elif name in ('kp', 'kd'):
            value = trial.suggest_float(key, lo, hi, log=True)
        else:
            value = trial.suggest_float(key, lo, hi)
        changes.update({t: value for t in _targets(key)})
    return base.replace(label=f'trial {trial.number}', **changes)


def start_values(base, axes, shared_level=False):
    """The base gains as trial parameters (enqueued as the first trial, so the study starts from
    what is flown today and can only improve on it); None where they lie outside the space
    (or, shared, where roll's and pitch's LEVEL gains differ)."""
    params = {}
    for key, name, lo, hi in _space(base, axes, shared_level):
        values = {base.axes[t.split('.')[0]][name] for t in _targets(key)}
        if len(values) > 1:
            return None
        v = values.pop()
        if base.form == 'multiwii':
            v = int(round(v * MULTIWII_SCALE[name]))
        if not lo <= v <= hi:
            return None
        params[key] = v
    return params


@dataclass
class TuneResult:
    """The best trial: its gains, objective value and details, and the study's size."""

    gains: object
    value: float
    details: dict
    trials: int
    study_name: str
    storage: str


def make_sampler(name, seed):
    import optuna
    if name == 'cmaes':
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    if name == 'tpe':
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    raise ValueError(f'sampler must be one of {SAMPLERS}, got {name!r}')


def open_study(storage, study_name, sampler):
    """Create or resume the study; trials left RUNNING by an interrupted run are failed."""
    import optuna
    from optuna.trial import TrialState
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(storage=storage, study_name=study_name, direction='minimize',
                                sampler=sampler, load_if_exists=True)
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(t.number, state=TrialState.FAIL)
    return study


def tune(base, axes, scenarios, executor, trials, storage, study_name, sampler='tpe', seed=0,
         objective=None, batch=None, progress=None, shared_level=False):
    """Run the study until it holds ``trials`` complete trials; the :class:`TuneResult`.

    ``base``: the :class:`GainSet` whose ``axes`` are tuned (the others kept); ``scenarios``:
    what each candidate is evaluated on; ``batch``: trials evaluated together (default: enough
    to give every worker a run); ``progress(done, total, best)`` after each batch;
    ``shared_level``: one LEVEL pair for roll and pitch (module docstring).
    """
    from optuna.trial import TrialState
    objective = objective or Objective()
    study = open_study(storage, study_name, make_sampler(sampler, seed))
    complete = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    if not study.get_trials(deepcopy=False):
        start = start_values(base, axes, shared_level)
        if start is not None:
            study.enqueue_trial(start, user_attrs={'start': 'base gains'})
    batch = batch or max(1, math.ceil(executor.workers / len(scenarios)))
    done = len(complete)
    while done < trials:
        asked = [study.ask() for _ in range(min(batch, trials - done))]
        candidates = [suggest(t, base, axes, shared_level) for t in asked]
        pairs = [(g, s) for g in candidates for s in scenarios]
        results = executor.evaluate(pairs)
        for i, (trial, gains) in enumerate(zip(asked, candidates)):
            runs = results[i * len(scenarios):(i + 1) * len(scenarios)]
            value, details = objective(runs)
            for k, v in details.items():
                trial.set_user_attr(k, v)
            study.tell(trial, value)
        done += len(asked)
        if progress:
            progress(done, trials, study.best_value)
    return best_of(study, base, storage)


def best_of(study, base, storage):
    """The :class:`TuneResult` of ``study``'s best trial on ``base`` (``storage``: its URL)."""
    best = study.best_trial
    gains = base.replace(label='autotuned', **_gain_changes(base, best.params))
    return TuneResult(gains, best.value, dict(best.user_attrs), len(study.trials),
                      study.study_name, storage)


def load_result(base, storage, study_name):
    """The best trial of an existing study, without running any (for ``--no-search``);
    ValueError with one line when there is no such study or it has no complete trial."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = optuna.load_study(study_name=study_name, storage=storage)
    except KeyError:
        names = optuna.get_all_study_names(storage)
        raise ValueError(f'no study {study_name!r} in {storage}'
                         + (f' (it holds {", ".join(names)})' if names else '')) from None
    try:
        return best_of(study, base, storage)
    except ValueError:
        raise ValueError(f'study {study_name!r} in {storage} has no complete trial') from None


def _gain_changes(base, params):
    out = {}
    for key, value in params.items():
        name = key.split('.', 1)[1]
        value = value / MULTIWII_SCALE[name] if base.form == 'multiwii' else value
        out.update({t: value for t in _targets(key)})
    return out


def result_header(result, base, scenarios, objective):
    """The comment block of the result YAML: what was tuned against what."""
    winds = sorted({s.wind_knots for s in scenarios})
    seeds = sorted({s.seed for s in scenarios})
    d = result.details
    return '\n'.join([
        f'bicopter autotune: {result.trials} trials of study {result.study_name!r} '
        f'({result.storage})',
        f'base gains: {base.label}; winds {winds} kn, seeds {seeds}, '
        f'{scenarios[0].duration:g} s runs on {scenarios[0].profile}/{scenarios[0].mode}',
        f'objective {result.value:.4f} = mean {d.get("mean_deg", math.nan):.4f}° + '
        f'{objective.worst:g} × worst {d.get("worst_deg", math.nan):.4f}° + '
        f'{objective.saturation:g} × saturation {d.get("saturation_pct", math.nan):.3f} % + '
        f'{objective.oscillation:g} × oscillation {d.get("oscillation_deg", math.nan):.4f}° '
        f'({objective.metric} RMSE of {"+".join(objective.axes)})',
        'start nodes with --params-file THIS.yaml; on running nodes load the per-node files:',
        'bicopter param load pid_pitch THIS.pid_pitch.yaml (or ros2 param load /pid_pitch …)',
    ])
