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
    ('kp', 150.0, 'range'),
    ('kp', -1.0, 'range'),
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
    [r] = node.set_parameters([Parameter('gain', value=3.0)])  # no reason given: rclpy's
    assert not r.successful and 'out of range' in r.reason
    # use_sim_time cannot change under a running node; setting the same value is no change
    [r] = node.set_parameters([Parameter('use_sim_time', value=True)])
    assert not r.successful and 'use_sim_time is fixed at start' in r.reason
    [r] = node.set_parameters([Parameter('use_sim_time', value=False)])
    assert r.successful
    node.destroy_node()
