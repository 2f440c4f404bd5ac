"""Tuning at scale: gain sets and their params files, scenarios, the loop-evaluation interface,
the executors (a local pool and a local Ray instance give the same numbers), autotune resuming
its study, the sweep's summary."""

from importlib.util import find_spec
import os

import numpy as np
import pytest

from bicopter_common.params import ConfigError
from bicopter_tools.tuning import autotune
from bicopter_tools.tuning.evaluation import InProcessLoop, Objective
from bicopter_tools.tuning.gains import GainSet
from bicopter_tools.tuning.parallel import PoolExecutor, RayExecutor, SerialExecutor
from bicopter_tools.tuning.scenarios import Scenario, Spread, sample_scenarios, scaled_inertia
from bicopter_tools.tuning.sweep import run_sweep, summary

SHORT = dict(duration=3.0, wind_start=1.0, measure_from=1.0, arm_after=0.5)


def test_presets_are_the_node_configs_and_bad_gains_are_refused(tmp_path):
    g = GainSet.preset('testbed')
    assert g.form == 'multiwii'
    assert (g.axes['pitch']['kp'], g.axes['pitch']['ki'], g.axes['pitch']['kd']) == (3.3, 0.03, 23)
    assert g.axes['yaw']['kp'] == 6.8
    with pytest.raises(ValueError, match='u8'):
        g.replace(**{'pitch.kp': 3.35})  # P8 = 33.5 is not an integer
    assert GainSet.preset('textbook').form == 'textbook'
    path = tmp_path / 'g.yaml'
    g.replace(**{'pitch.kp': 4.1, 'roll.level_ki': 0.02}).dump(path, 'a header')
    back = GainSet.load(path)
    assert back.axes['pitch']['kp'] == 4.1 and back.axes['roll']['level_ki'] == 0.02
    bad = tmp_path / 'bad.yaml'
    bad.write_text('pid_pitch: {ros__parameters: {kp: [1, 2]}}\n')
    with pytest.raises(ConfigError, match='kp'):
        GainSet.load(bad)
    bad.write_text('{')
    with pytest.raises(ConfigError):
        GainSet.load(bad)


def test_perturbed_inertia_stays_physical():
    rng = np.random.default_rng(0)
    base = (14.0e-3, 0.89e-3, 13.9e-3)
    assert scaled_inertia(base, (1, 1, 1)) == pytest.approx(base)
    for _ in range(1000):
        ixx, iyy, izz = scaled_inertia(base, rng.uniform(0.5, 1.5, 3))
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy
    for s in sample_scenarios(20, Spread(inertia=0.5, mass=0.3), seed=4, **SHORT):
        s.vehicle_params()  # raises if not physical


def test_a_diverged_run_costs_the_penalty():
    loop = InProcessLoop()
    gains = GainSet.preset('testbed')
    calm = loop.evaluate([(gains, Scenario(wind_knots=8.0, **SHORT))])[0]
    # no pitch control at all: a 10 kn head wind pushes the nose into the rig's stops
    off = {f'pitch.{k}': 0.0 for k in ('kp', 'ki', 'kd', 'level_kp', 'level_ki')}
    wild = loop.evaluate([(gains.replace(**off),
                           Scenario(wind_knots=10.0, duration=8.0, wind_start=1.0,
                                    measure_from=1.0, arm_after=0.5))])[0]
    assert not calm.diverged and calm.rmse['pitch'] < 8
    assert wild.diverged and wild.max_abs > 25
    obj = Objective()
    assert obj.run_error(wild) == obj.diverged_deg
    assert obj([calm])[0] < obj([wild])[0]


@pytest.mark.process  # the pool's and Ray's worker processes
def test_a_ray_sweep_equals_the_pool_sweep(tmp_path):
    if find_spec('ray') is None:  # not importorskip: the executor sets Ray's address first
        pytest.skip('ray is not installed (scripts/setup --with-ray)')
    gains = GainSet.preset('testbed')
    scenarios = sample_scenarios(4, Spread(), seed=11, **SHORT)
    pool = PoolExecutor(2)
    try:
        by_pool = run_sweep(gains, scenarios, pool)
    finally:
        pool.close()
    ray = RayExecutor('local', cpus=2)
    try:
        assert {n['NodeManagerAddress'] for n in ray._ray.nodes()} == {'127.0.0.1'}
        niceness = ray._ray.remote(lambda: os.nice(0)).remote()
        assert ray._ray.get(niceness) == os.nice(0)  # not Ray's nice 15
        by_ray = run_sweep(gains, scenarios, ray)
    finally:
        ray.close()
    assert [m.key() for m in by_ray] == [m.key() for m in by_pool]
    assert len({m.rmse['pitch'] for m in by_pool}) == 4  # four different runs


def test_autotune_resumes_its_study_and_starts_from_the_base_gains(tmp_path):
    base = GainSet.preset('testbed')
    scenarios = [Scenario(wind_knots=9.0, seed=1, **SHORT)]
    storage = f'sqlite:///{tmp_path / "study.db"}'
    ex = SerialExecutor()
    first = autotune.tune(base, ['pitch'], scenarios, ex, 2, storage, 's', seed=1)
    again = autotune.tune(base, ['pitch'], scenarios, ex, 4, storage, 's', seed=1)
    assert (first.trials, again.trials) == (2, 4)
    import optuna
    trials = optuna.load_study(study_name='s', storage=storage).trials
    assert trials[0].params == {'pitch.kp': 33, 'pitch.ki': 30, 'pitch.kd': 23,
                                'pitch.level_kp': 90, 'pitch.level_ki': 10}
    assert again.value == min(t.value for t in trials)
    g = again.gains.axes['pitch']
    assert all(abs(g[k] * s - round(g[k] * s)) < 1e-9 for k, s in autotune.MULTIWII_SCALE.items())
    assert again.gains.axes['roll'] == base.axes['roll']


def test_sweep_summary_counts_the_share_within_the_bound():
    loop = InProcessLoop()
    gains = GainSet.preset('testbed')
    metrics = loop.evaluate([(gains, s) for s in sample_scenarios(3, Spread(), seed=2, **SHORT)])
    errors = sorted(Objective().run_error(m) for m in metrics)
    s = summary(metrics, within_deg=(errors[0] + errors[1]) / 2)
    assert s['within']['share'] == pytest.approx(1 / 3)


def test_shared_level_tunes_one_level_pair_for_roll_and_pitch(tmp_path):
    base = GainSet.preset('testbed')
    storage = f'sqlite:///{tmp_path / "study.db"}'
    result = autotune.tune(base, ['roll', 'pitch'], [Scenario(wind_knots=9.0, **SHORT)],
                           SerialExecutor(), 3, storage, 'shared', seed=2, shared_level=True)
    import optuna
    trials = optuna.load_study(study_name='shared', storage=storage).trials
    assert trials[0].params['level.level_kp'] == 90
    assert all('roll.level_kp' not in t.params and 'level.level_ki' in t.params for t in trials)
    g = result.gains.axes
    assert (g['roll']['level_kp'], g['roll']['level_ki']) == (g['pitch']['level_kp'],
                                                              g['pitch']['level_ki'])
    with pytest.raises(ValueError, match='MultiWii'):
        autotune.tune(GainSet.preset('textbook'), ['pitch'], [Scenario(**SHORT)],
                      SerialExecutor(), 1, storage, 'tb', shared_level=True)
