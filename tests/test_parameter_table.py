"""Issue 25: every parameter's bound has its reason, docs/control.md's table is the nodes' own
specs, and every parameter file and profile we ship keeps to the bounds."""

import importlib.util
from pathlib import Path

import pytest
import yaml

from bicopter_common.config import node_parameters
from bicopter_common.params import Param

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('parameter_table',
                                              ROOT / 'scripts' / 'parameter_table.py')
parameter_table = importlib.util.module_from_spec(spec)
spec.loader.exec_module(parameter_table)

#: Executable of each node name used in the shipped parameter files.
EXECUTABLES = {'plant': 'plant', 'imu': 'imu', 'attitude_estimator': 'attitude_estimator',
               'pid_roll': 'pid', 'pid_pitch': 'pid', 'pid_yaw': 'pid', 'mixer': 'mixer',
               'setpoint': 'setpoint', 'serial_bridge': 'serial_bridge',
               'virtual_board': 'virtual_board', 'recorder': 'recorder', 'replay': 'replay',
               'ground_station': 'ground_station'}


def _specs_of(executable, values):
    """The specs a node of ``executable`` declares with these start-up ``values``."""
    if executable == 'pid':
        from bicopter_control import pid_node, pid_params
        return pid_node._structural_specs() + pid_params.gain_specs(
            values.get('axis', 'roll'), values.get('form', 'multiwii'))
    return parameter_table.node_specs()[executable]


def refusals(executable, values):
    """What the node would refuse of ``values`` at start-up (one line each)."""
    if executable == 'virtual_board':
        from bicopter_virtual_board import virtual_board
        argv = virtual_board._ros_args_to_options(
            [a for k, v in values.items() for a in ('-p', f'{k}:={v}')])
        try:
            virtual_board._parser().parse_args(argv)
        except SystemExit:
            return [f'virtual_board options {argv} refused']
        return []
    by_name = {s.name: s for s in _specs_of(executable, values)}
    out = []
    for name, value in values.items():
        if name == 'use_sim_time':
            continue
        param = by_name.get(name)
        if param is None:
            out.append(f'{executable}: no parameter {name}')
            continue
        if isinstance(value, int) and not isinstance(value, bool) and \
                isinstance(param.default, float):
            value = float(value)  # an integer for a double is the number it says
        reason = param.reason_to_reject(value)
        if reason:
            out.append(f'{executable}: {reason}')
    return out


def test_the_doc_shows_the_table_of_the_code():
    text = parameter_table.DOC.read_text()
    assert parameter_table.doc_block(text) == parameter_table.block(), \
        'docs/control.md is out of date: run scripts/parameter_table.py'


def test_every_bound_has_its_reason_and_every_default_keeps_to_it():
    for node, specs in parameter_table.node_specs().items():
        for p in specs:
            numeric = isinstance(p.default, (int, float)) and not isinstance(p.default, bool)
            if numeric or p.min is not None or p.max is not None or p.check is not None:
                assert p.why, f'{node}.{p.name}: a bound without its reason'
            assert p.reason_to_reject(p.default) is None, f'{node}.{p.name}: default refused'
    for option, (kind, low, high, why) in parameter_table.board_options().items():
        assert why and low < high, option


def _parameter_files():
    return sorted(f for f in (ROOT / 'src').glob('*/config/*.yaml')
                  if 'ros__parameters' in f.read_text())


@pytest.mark.parametrize('path', _parameter_files(), ids=lambda p: p.name)
def test_every_shipped_parameter_file_keeps_to_the_bounds(path):
    sections = yaml.safe_load(path.read_text())
    bad = []
    for name in sections:
        bad += refusals(EXECUTABLES[name], node_parameters(path, name))
    assert bad == []


def test_every_profile_starts_its_nodes_within_the_bounds():
    from bicopter_bringup import profiles
    bad = []
    for name in profiles.available_profiles():
        profile = profiles.load_profile(name)
        clock = profile.defaults['clock']
        for node in profile.nodes:
            values = {}
            for ref in node.param_files:
                values.update(node_parameters(profiles.resolve_param_file(ref), node.name))
            values.update(profiles.node_parameters(profile, node, clock, profile.defaults))
            bad += [f'{name}: {r}' for r in refusals(node.executable, values)]
    assert bad == []


def test_the_check_finds_a_value_out_of_its_bound():
    assert refusals('mixer', {'min_command': 1150.0})[0].startswith(
        'mixer: min_command = 1150.0 is above its maximum 1000.0')
    assert refusals('mixer', {'min_comand': 1000.0}) == ['mixer: no parameter min_comand']
    assert refusals('mixer', {'failsafe_timeout': 1}) == []
    assert refusals('virtual_board', {'loop_hz': 0})
    assert isinstance(parameter_table.node_specs()['mixer'][0], Param)
