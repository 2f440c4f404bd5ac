"""Finite values that are unsafe are refused with the reason, through the real parameter services
(what ``ros2 param set`` calls) and at start-up (``-p``: one line, exit 2) (issue 25)."""

import math

import pytest

# value, and the words of the reason each refusal must give
UNSAFE_MIXER = {
    'min_command': (1150.0, 'a stop pulse: at most 1000 µs'),
    'failsafe_timeout': (10.0, "holding a dead loop's last command for 1 s tips"),
    'max_tilt': (math.pi, 'at most 50°'),
    'min_throttle': (1900.0, 'MINTHROTTLE, the idle of an armed motor'),
    'min_check': (1600.0, 'the low end of the stick'),
    'input_timeout': (5.0, 'at most 1 s, the longest failsafe_timeout'),
    'max_attitude_stddev': (1.0, 'at most 15°'),
}


def test_unsafe_values_are_refused_on_a_running_node_with_the_reason(ros_graph):
    ros_graph.start('bicopter_control', 'mixer')
    ros_graph.start('bicopter_control', 'setpoint')
    probe = ros_graph.probe
    names = list(UNSAFE_MIXER)
    before = probe.get_parameters('mixer', names, timeout=120.0)
    for name, (value, words) in UNSAFE_MIXER.items():
        [(ok, reason)] = probe.set_parameters('mixer', {name: value})
        assert not ok and reason.startswith(f'{name} = {value} is ') and words in reason, \
            (name, reason)
    assert probe.get_parameters('mixer', names) == before
    # the failsafe timeout is bounded below too; the value a user means as an integer is taken
    [(ok, reason)] = probe.set_parameters('mixer', {'failsafe_timeout': 0.05})
    assert not ok and 'at least 0.1 s' in reason, reason
    assert probe.set_parameters('mixer', {'failsafe_timeout': 1}) == [(True, '')]
    assert probe.get_parameters('mixer', ['failsafe_timeout']) == {'failsafe_timeout': 1.0}
    # arming inputs may not be staler than the failsafe tolerates
    [(ok, reason)] = probe.set_parameters('mixer', {'failsafe_timeout': 0.2})
    assert not ok and 'input_timeout 0.25 s must not exceed failsafe_timeout 0.2 s' in reason
    # the setpoint node: no angle beyond what the PIDs take, also at the end of a step
    before = probe.get_parameters('setpoint', ['roll'], timeout=120.0)
    [(ok, reason)] = probe.set_parameters('setpoint', {'roll': 1.0})
    assert not ok and "MultiWii's angle mode commands at most ±50°" in reason, reason
    assert probe.get_parameters('setpoint', ['roll']) == before


@pytest.mark.parametrize('name,value,shown', [
    ('min_command', '1150.0', '1150.0'),
    ('min_command', '1150', '1150.0'),  # an integer is the number it says, and refused as it
    ('failsafe_timeout', '10.0', '10.0'),
    ('max_tilt', '3.14159', '3.14159'),
])
def test_unsafe_start_up_values_end_the_node_in_one_line(ros_graph, name, value, shown):
    proc = ros_graph.start('bicopter_control', 'mixer', '--ros-args', '-p', f'{name}:={value}')
    proc.proc.wait(120)
    lines = [line for line in proc.output().splitlines() if line.strip()]
    assert proc.proc.returncode == 2, proc.output()
    assert len(lines) == 1 and lines[0].startswith(
        f'error: parameter {name} = {shown} is above its maximum'), proc.output()
    assert UNSAFE_MIXER[name][1] in lines[0]
