"""Parameter declaration, rclpy's range checks, our choices/cross checks, and one-line errors."""

import re

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from bicopter_common.params import ConfigError, Param, Parameters


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx, domain_id=0)
    yield ctx
    rclpy.try_shutdown(context=ctx)


SPECS = [
    Param('kp', 3.3, 'proportional gain', unit='µs/rad', min=0.0, max=100.0),
    Param('mode', 'textbook', 'PID form', choices=('textbook', 'multiwii')),
    Param('lo', 1000, 'low limit', unit='µs', min=800, max=2200),
    Param('hi', 2000, 'high limit', unit='µs', min=800, max=2200),
    Param('axis', 'roll', 'axis', read_only=True, choices=('roll', 'pitch', 'yaw')),
]


def cross(values):
    return None if values['lo'] < values['hi'] else 'lo must be below hi'


def make(context, overrides=(), on_change=None):
    node = Node('p', context=context, parameter_overrides=list(overrides))
    return node, Parameters(node, SPECS, on_change=on_change, cross_check=cross)


def test_accepted_change_reaches_on_change(context):
    seen = []
    node, params = make(context, on_change=seen.append)
    result = node.set_parameters([Parameter('kp', value=4.0)])[0]
    assert result.successful
    assert params['kp'] == 4.0 and seen == [{'kp': 4.0}]
    node.destroy_node()


@pytest.mark.parametrize('name,value,words', [
    ('kp', 150.0, 'kp = 150.0 is above its maximum 100.0'),
    ('kp', -1.0, 'kp = -1.0 is below its minimum 0.0'),
    ('kp', float('nan'), 'range|finite'),
    ('mode', 'fuzzy', 'one of'),
    ('lo', 2100, 'below hi'),
    ('axis', 'yaw', 'read-only'),
])
def test_rejections_keep_the_old_value_and_say_why(context, name, value, words):
    seen = []
    node, params = make(context, on_change=seen.append)
    before = params[name]
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert re.search(words, result.reason)
    assert params[name] == before and seen == []
    node.destroy_node()


def test_descriptor_announces_range_unit_and_choices(context):
    node, _ = make(context)
    d = node.describe_parameter('kp')
    assert d.floating_point_range[0].to_value == 100.0 and 'µs/rad' in d.description
    assert 'multiwii' in node.describe_parameter('mode').additional_constraints
    assert node.describe_parameter('axis').read_only
    node.destroy_node()


def test_bad_startup_value_is_a_config_error(context):
    with pytest.raises(ConfigError, match='mode'):
        make(context, overrides=[Parameter('mode', value='fuzzy')])


def test_a_range_with_a_reason_says_it_in_the_refusal(context):
    node = Node('w', context=context)
    why = 'standard PWM ESCs accept 1000–2000 µs'
    Parameters(node, [Param('pwm', 1100.0, 'motor', 'µs', min=1000.0, max=2000.0, why=why),
                      Param('gain', 1.0, 'gain', min=0.0, max=2.0)])
    assert why in node.describe_parameter('pwm').description
    [r] = node.set_parameters([Parameter('pwm', value=2200.0)])
    assert not r.successful and r.reason == f'pwm = 2200.0 is above its maximum 2000.0 ({why})'
    assert node.get_parameter('pwm').value == 1100.0
    [r] = node.set_parameters([Parameter('pwm', value=1500.0)])
    assert r.successful and node.get_parameter('pwm').value == 1500.0
    [r] = node.set_parameters([Parameter('gain', value=3.0)])  # no reason given
    assert not r.successful and r.reason == 'gain = 3.0 is above its maximum 2.0'
    # use_sim_time cannot change under a running node; setting the same value is no change
    [r] = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert not r.successful and 'use_sim_time is fixed at start' in r.reason
    [r] = node.set_parameters([Parameter('use_sim_time', value=False)])
    assert r.successful
    node.destroy_node()


WIDE = [Param('g', 8.0, 'full scale', 'g', min=2.0, max=32.0, why='the IMU ranges'),
        Param('rpy', [0.0, 0.0, 0.0], 'angles', 'rad'),
        Param('n', 3, 'count', min=0, max=10)]


def test_an_integer_for_a_double_is_the_number_it_says(context):
    seen = []
    node = Node('w', context=context, parameter_overrides=[Parameter('g', value=16),
                                                           Parameter('rpy', value=[1, 0, 0])])
    params = Parameters(node, WIDE, on_change=seen.append)
    assert params['g'] == 16.0 and isinstance(params['g'], float)
    assert node.get_parameter('g').type_ == Parameter.Type.DOUBLE
    assert node.get_parameter('rpy').type_ == Parameter.Type.DOUBLE_ARRAY
    assert list(params['rpy']) == [1.0, 0.0, 0.0]
    [r] = node.set_parameters([Parameter('g', value=4)])
    assert r.successful and node.get_parameter('g').type_ == Parameter.Type.DOUBLE
    assert seen == [{'g': 4.0}] and isinstance(seen[0]['g'], float)
    [r] = node.set_parameters([Parameter('g', value=64)])  # an integer out of range: why
    assert not r.successful and r.reason == 'g = 64.0 is above its maximum 32.0 (the IMU ranges)'
    [r] = node.set_parameters([Parameter('n', value=4.0)])  # no other type is converted
    assert not r.successful and node.get_parameter('n').value == 3
    node.destroy_node()


@pytest.mark.parametrize('value,message', [
    (64, 'parameter g = 64.0 is above its maximum 32.0 (the IMU ranges)'),
    (1.5, 'parameter g = 1.5 is below its minimum 2.0 (the IMU ranges)'),
    ('fast', "parameter g must be a number, got 'fast'"),
])
def test_a_bad_start_up_value_says_what_and_why_in_one_line(context, value, message):
    node = Node('w', context=context, parameter_overrides=[Parameter('g', value=value)])
    with pytest.raises(ConfigError) as err:
        Parameters(node, WIDE)
    assert str(err.value) == message
    node.destroy_node()


def test_a_second_set_on_the_node_refuses_with_its_own_reason(context):
    """rclpy joins what each pre-set callback returns: one callback serves every set."""
    node = Node('w', context=context)
    first = Parameters(node, [Param('axis', 'roll', 'axis', read_only=True)])
    second = Parameters(node, WIDE)
    [r] = node.set_parameters([Parameter('g', value=40.0)])
    assert not r.successful and r.reason == 'g = 40.0 is above its maximum 32.0 (the IMU ranges)'
    [r] = node.set_parameters([Parameter('g', value=16)])
    assert r.successful and second['g'] == 16.0 and first['axis'] == 'roll'
    node.destroy_node()
