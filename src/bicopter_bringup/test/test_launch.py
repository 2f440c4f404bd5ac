"""Launcher without processes: profiles, the commands they give, options, RMSE arithmetic."""

import math

import pytest

from bicopter_bringup.launcher import plan, rmse_from_series
from bicopter_bringup.profiles import available_profiles, load_profile
from bicopter_common import affinity
from bicopter_common.params import ConfigError


def test_profiles_are_installed_and_valid():
    names = available_profiles()
    assert {'testbed', 'flight'} <= set(names)
    for name in names:
        load_profile(name)
    for name in ('testbed', 'flight'):
        prof = load_profile(name)
        assert {n.name for n in prof.nodes} >= {'plant', 'imu', 'attitude_estimator', 'pid_roll',
                                               'pid_pitch', 'pid_yaw', 'mixer', 'setpoint'}


def _args(commands, name):
    return dict(commands)[name]


def test_lockstep_sets_sim_time_everywhere_and_lockstep_on_loop_nodes():
    _, settings, commands = plan('testbed', wind_knots=8, seed=7)
    cpus = affinity.lockstep_loop_cpus()
    loop = ('plant', 'imu', 'attitude_estimator', 'pid_roll', 'pid_pitch', 'pid_yaw', 'mixer')
    assert settings == {'clock': 'lockstep', 'wind': 8.0, 'seed': 7, 'duration': 30.0,
                        'cpus': cpus and affinity.format_cpus(cpus),
                        'pinned': loop if cpus else (), 'prioritized': loop + ('setpoint',),
                        'priority': affinity.LOOP_PRIORITY}
    for name, argv in commands:
        assert 'use_sim_time:=true' in argv
        assert 'lockstep:=true' in argv  # the setpoint too: it stamps ahead in sim time
        assert argv[argv.index('-r') + 1] == f'__node:={name}'
    plant = _args(commands, 'plant')
    assert 'wind_speed_knots:=8.0' in plant and 'seed:=7' in plant
    assert 'seed:=7' in _args(commands, 'imu')
    _, _, realtime = plan('testbed', clock='realtime')
    assert not any('use_sim_time:=true' in a for _, a in realtime)


def test_overrides_record_and_param_files():
    _, _, commands = plan('flight', overrides={'pid_roll.kp': 2.5}, record='/tmp/bags')
    roll = _args(commands, 'pid_roll')
    assert 'kp:=2.5' in roll
    assert any(a.endswith('pid_flight.yaml') for a in roll)
    assert 'kp:=2.5' not in _args(commands, 'pid_pitch')
    rec = _args(commands, 'recorder')
    assert 'output_dir:=/tmp/bags' in rec
    assert 'throttle_source:=altitude' in _args(commands, 'mixer')


@pytest.mark.parametrize('kwargs, match', [
    ({'clock': 'sometimes'}, 'clock'), ({'duration': 0}, 'duration'),
    ({'wind_knots': -1}, 'wind')])
def test_bad_options_are_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        plan('testbed', **kwargs)


def test_bad_profiles(tmp_path):
    with pytest.raises(ConfigError, match='no profile'):
        load_profile('nonexistent')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('nodes: [{name: a}]\n')
    with pytest.raises(ConfigError, match='needs name, package and executable'):
        load_profile(str(bad))
    bad.write_text('nodes: [{name: a, package: p, executable: e}]\n'
                   'options: {wind: [{node: b, parameter: w}]}\n')
    with pytest.raises(ConfigError, match='unknown node'):
        load_profile(str(bad))
    bad.write_text('nodes: [unclosed\n')
    with pytest.raises(ConfigError, match='bad.yaml'):
        load_profile(str(bad))


def test_rmse_window_matching_and_duplicates():
    d = math.radians(1.0)
    att = [(0.0, 9 * d, 0, 0, 0), (1.0, d, -d, 0, 0), (2.0, -d, d, 0, 0), (2.0, -d, d, 0, 0),
           (3.0, d, 0, 0, 0)]
    truth = [(0.0, 0, 0), (1.0, 2 * d, 0), (2.0, 0, 0), (2.5, 0, 0)]
    rmse, n = rmse_from_series(att, truth, 0.5, 3.0)
    assert n == 3  # the duplicate stamp 2.0 counts once; t = 0 is outside the window
    assert rmse['estimate_vs_setpoint']['roll'] == pytest.approx(1.0)
    assert rmse['estimate_vs_setpoint']['pitch'] == pytest.approx(math.sqrt(2 / 3))
    # truth at 1.0 → 2°, at 2.0 → 0, at 3.0 → the one at 2.5 (nearest earlier): 0
    assert rmse['truth_vs_setpoint']['roll'] == pytest.approx(math.sqrt(4 / 3))
    assert rmse['estimate_vs_truth']['roll'] == pytest.approx(1.0)


def test_composed_plan_puts_pids_and_mixer_in_one_process():
    import json
    _, _, commands = plan('testbed', composed=True)
    names = [n for n, _ in commands]
    assert 'control_loop' in names and not {'pid_roll', 'mixer'} & set(names)
    argv = dict(commands)['control_loop']
    assert argv[-3:-1] == ['bicopter_common', 'container']
    group = json.loads(argv[-1])
    assert [g['executable'] for g in group] == ['pid', 'pid', 'pid', 'mixer']
    assert {g['package'] for g in group} == {'bicopter_control'}
    assert group[0]['args'][:3] == ['--ros-args', '-r', '__node:=pid_roll']


def test_composed_loop_plan_puts_every_loop_node_in_one_process():
    import json
    _, settings, commands = plan('testbed', clock='lockstep', composed='loop', cpus='0')
    assert [n for n, _ in commands] == ['setpoint', 'loop']
    assert settings['cpus'] == '0' and settings['pinned'] == ('loop',)
    group = json.loads(dict(commands)['loop'][-1])
    assert [g['executable'] for g in group] == ['plant', 'imu', 'attitude_estimator', 'pid',
                                                'pid', 'pid', 'mixer']
    assert all('lockstep:=true' in g['args'] for g in group)
    with pytest.raises(ConfigError, match='composed must be one of'):
        plan('testbed', composed='everything')


def test_container_finds_node_classes_and_rejects_bad_lists():
    from bicopter_common.container import node_class, parse
    plant = node_class('bicopter_sim', 'plant')
    assert (plant.__module__, plant.__name__) == ('bicopter_sim.plant_node', 'PlantNode')
    with pytest.raises(ConfigError, match='has no composable node .nope.*has: imu, plant'):
        node_class('bicopter_sim', 'nope')
    with pytest.raises(ConfigError, match='not found'):
        node_class('no_such_package', 'plant')
    with pytest.raises(ConfigError, match='JSON'):
        parse('[')
    with pytest.raises(ConfigError, match='package'):
        parse('[{"executable": "plant"}]')
    with pytest.raises(ConfigError, match='args'):
        parse('[{"package": "bicopter_sim", "executable": "plant", "args": "x"}]')


def test_cpu_placement_pins_loop_processes_in_lockstep_only_by_default():
    _, realtime, _ = plan('testbed', clock='realtime')
    assert realtime['cpus'] is None and realtime['pinned'] == ()
    _, unpinned, _ = plan('testbed', clock='lockstep', cpus='all')
    assert unpinned['cpus'] is None and unpinned['pinned'] == ()
    _, chosen, _ = plan('testbed', clock='realtime', composed='control', cpus='0')
    assert chosen['cpus'] == '0'
    assert set(chosen['pinned']) == {'plant', 'imu', 'attitude_estimator', 'control_loop'}
    with pytest.raises(ConfigError, match="cpus '1-0'"):
        plan('testbed', cpus='1-0')


def test_the_loop_priority_goes_to_the_loop_in_real_time_and_to_every_process_in_lockstep():
    _, settings, commands = plan('testbed', clock='realtime', record='/tmp/bags',
                                 priority='auto')
    assert settings['priority'] == affinity.LOOP_PRIORITY == 'nice:-10'
    assert set(settings['prioritized']) == {n for n, _ in commands} - {'setpoint', 'recorder'}
    _, settings, commands = plan('testbed', clock='lockstep', record='/tmp/bags')
    assert set(settings['prioritized']) == {n for n, _ in commands}
    assert plan('testbed', priority='normal')[1]['priority'] is None
    assert plan('testbed', priority='nice:4')[1]['priority'] == 'nice:4'
    with pytest.raises(ConfigError, match="priority 'nice:-30'"):
        plan('testbed', priority='nice:-30')


def test_ros2_launch_description_pins_loop_nodes_like_the_launcher(monkeypatch):
    """launch/launch_ros are not in the venv: record what the description asks of them."""
    import sys
    import types

    class Rec:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class Config:
        values = {'clock': 'lockstep', 'wind': '8', 'seed': '3', 'duration': '0', 'cpus': '0',
                  'priority': 'nice:-5'}

        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return self.values[self.name]

    modules = {'launch': {'LaunchDescription': Rec},
               'launch.actions': dict.fromkeys(('DeclareLaunchArgument', 'OpaqueFunction',
                                                'Shutdown', 'TimerAction'), Rec),
               'launch.substitutions': {'LaunchConfiguration': Config},
               'launch_ros': {}, 'launch_ros.actions': {'Node': Rec}}
    for name, attrs in modules.items():
        module = types.ModuleType(name)
        module.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, module)
    from bicopter_bringup.ros2_launch import generate
    entries = generate('testbed').args[0]
    declared = {e.args[0] for e in entries if e.args}
    assert {'wind', 'seed', 'clock', 'duration', 'cpus', 'priority'} <= declared
    make_nodes = next(e.kwargs['function'] for e in entries if 'function' in e.kwargs)
    nodes = {n.kwargs['name']: n.kwargs for n in make_nodes(None)}
    _, settings, _ = plan('testbed', wind_knots=8, seed=3, clock='lockstep', cpus='0')
    assert {name for name, n in nodes.items() if n['additional_env']} == set(settings['pinned'])
    assert all(n['additional_env'] == {'BICOPTER_CPUS': '0', 'BICOPTER_PRIORITY': 'nice:-5'}
               for n in nodes.values() if n['additional_env'])
    assert {'lockstep': True, 'use_sim_time': True}.items() <= \
        nodes['plant']['parameters'][-1].items()
