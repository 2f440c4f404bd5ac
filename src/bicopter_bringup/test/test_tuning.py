"""Tuning at scale: gain sets and their params files (against a real PID node and rcl's own
params-file parser), scenarios, the loop-evaluation interface, the executors (a local pool and a
local Ray instance give the same numbers), ``bicopter autotune`` resuming its study and
``bicopter sweep``'s outputs."""

from importlib.util import find_spec
import json
import os

import numpy as np
import pytest

from bicopter_common.config import config_file
from bicopter_common.params import ConfigError
from bicopter_common.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_bringup.cli.main import main as cli_main
from bicopter_bringup.tuning import autotune
from bicopter_bringup.tuning.evaluation import InProcessLoop, Objective
from bicopter_bringup.tuning.executors import PoolExecutor, RayExecutor, SerialExecutor
from bicopter_bringup.tuning.gains import GainSet
from bicopter_bringup.tuning.scenarios import Scenario, Spread, sample_scenarios, scaled_inertia
from bicopter_bringup.tuning.sweep import run_sweep, summary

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


def test_the_result_file_is_taken_by_a_pid_node_at_start_and_by_param_load(
        ros_graph, tmp_path, capsys, monkeypatch):  # noqa: F811
    tuned = GainSet.preset('testbed').replace(**{'pitch.kp': 4.7, 'pitch.kd': 31.0,
                                                 'pitch.level_kp': 12.3})
    first = tmp_path / 'tuned.yaml'
    tuned.dump(first, 'test')
    # rcl's own params-file parser, at start, over the profile's file
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_pitch',
                    '--params-file', config_file('bicopter_control', 'pid_testbed.yaml'),
                    '--params-file', str(first))
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_graph.domain_id))

    def get(name):
        capsys.readouterr()
        assert cli_main(['param', 'get', 'pid_pitch', name, '--hide-type',
                         '--timeout', '30']) == 0
        return float(capsys.readouterr().out)

    ros_graph.probe.wait_until(
        lambda: ('pid_pitch', '/') in ros_graph.probe.node.get_node_names_and_namespaces(),
        timeout=60, what='the pid_pitch node')
    assert (get('kp'), get('kd'), get('level_kp')) == (4.7, 31.0, 12.3)
    files = tuned.replace(**{'pitch.kp': 2.2, 'pitch.ki': 0.05}).dump_per_node(
        tmp_path / 'again.yaml')
    capsys.readouterr()
    assert cli_main(['param', 'load', 'pid_pitch', str(files['pitch']), '--timeout', '30']) == 0
    out = capsys.readouterr().out
    assert 'Set parameter kp successful' in out
    assert (get('kp'), get('ki')) == (2.2, 0.05)
    # what `ros2 param load /pid_pitch FILE` runs in Jazzy: rclpy's parameter client, which
    # sets every section of the file on the node — hence one file per node
    from rclpy.parameter_client import AsyncParameterClient
    probe = ros_graph.probe
    client = AsyncParameterClient(probe.node, 'pid_pitch')
    probe.wait_until(client.services_are_ready, 30, 'the parameter services')
    files = tuned.replace(**{'pitch.kp': 5.5, 'pitch.kd': 17.0}).dump_per_node(
        tmp_path / 'third.yaml')
    future = client.load_parameter_file(str(files['pitch']))
    probe.wait_until(future.done, 30, 'set_parameters')
    assert all(r.successful for r in future.result().results)
    assert (get('kp'), get('kd'), get('ki')) == (5.5, 17.0, 0.03)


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


def test_sweep_writes_its_table_summary_and_plot(tmp_path, capsys):
    out = tmp_path / 'sw'
    rc = cli_main(['sweep', '--runs', '2', '--workers', '1', '--duration', '6',
                   '--wind-start', '3', '--measure-from', '3', '--within', '50',
                   '--spread', 'mass=0.2', 'servo_deadband_us=0:8', '--no-progress',
                   '--out', str(out)])
    assert rc == 0, capsys.readouterr().err
    assert (out / 'sweep.png').stat().st_size > 1000
    rows = (out / 'sweep.csv').read_text().splitlines()
    assert len(rows) == 3 and 'rmse_pitch' in rows[0] and 'servo_deadband_us' in rows[0]
    s = json.loads((out / 'summary.json').read_text())
    assert s['within']['share'] == 1.0 and s['within']['runs'] == 2
    text = (out / 'summary.md').read_text()
    # what was drawn, the distribution of the error the share counts, the worst runs
    assert '| servo_deadband_us: servo dead band (µs) | 0 … 8 |' in text
    assert '| mass: mass (kg) | nominal × (1 ± 0.2) |' in text
    assert '| error (deg): estimate √(roll² + pitch²) |' in text
    assert text.count('| run ') == 3  # header + 2 runs
    assert cli_main(['sweep', '--spread', 'nonsense=1', '--out', str(out)]) == 2
    assert 'nonsense' in capsys.readouterr().err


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


def test_no_search_takes_the_best_of_a_finished_study_and_says_why_not(tmp_path, capsys):
    db = tmp_path / 'a.db'
    args = ['autotune', '--axes', 'pitch', '--winds', '9', '--seeds', '1', '--duration', '3',
            '--wind-start', '1', '--measure-from', '1', '--workers', '1', '--no-progress',
            '--study', str(db), '--out', str(tmp_path / 'a.yaml')]
    assert cli_main(args + ['--trials', '2']) == 0
    searched = capsys.readouterr().out
    assert cli_main(args + ['--no-search']) == 0
    again = capsys.readouterr().out
    best = [line for line in searched.splitlines() if line.startswith('  pitch:')]
    assert best and best == [line for line in again.splitlines() if line.startswith('  pitch:')]
    assert 'of 2 trials' in again
    assert cli_main(args + ['--no-search', '--study-name', 'other']) == 2
    assert "no study 'other'" in capsys.readouterr().err
    assert cli_main(args + ['--no-search', '--study', str(tmp_path / 'none.db')]) == 2
    assert 'no study file' in capsys.readouterr().err
    assert not (tmp_path / 'none.db').exists()
    back = GainSet.load(tmp_path / 'a.pid_pitch.yaml')
    assert back.form == 'multiwii' and back.axes['pitch']['kp'] > 0
