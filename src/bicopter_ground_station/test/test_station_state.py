"""The ground station's page state, ROS-free: built once per change, the armed state and the
loop pill from /diagnostics, the checks of a parameter request, setpoints in both sign
conventions."""

import math

import pytest

from bicopter_ground_station.station_state import StationState, gain_order, loop_state

KP = {'value': 3.3, 'type': 'double', 'description': 'P', 'min': 0.0, 'max': 25.5}
MAG = {'value': 40, 'type': 'integer', 'description': 'mag', 'min': 0, 'max': 255}


def _status(name, level=0, message='', **values):
    return {'name': name, 'level': level, 'message': message, 'hardware_id': '',
            'values': {k: str(v) for k, v in values.items()}}


def test_the_state_is_built_once_per_change_and_shows_the_gain_nodes_in_order():
    st = StationState(['pid_roll', 'pid_pitch'], namespace='/uav')
    st.set_node_gains('pid_pitch', {'kp': KP})
    st.set_node_gains('other', {'kp': KP})  # not among gain_nodes: not shown
    version, state = st.state(now=10.0)
    assert list(state['gains']) == ['pid_pitch'] and state['namespace'] == '/uav'
    assert st.state(now=11.0) == (version, state)  # nothing changed: the same object
    st.set_gain_value('pid_pitch', 'kp', 4.0)
    version2, state2 = st.state(now=11.0)
    assert version2 > version and state2['gains']['pid_pitch']['kp']['value'] == 4.0
    assert state['gains']['pid_pitch']['kp']['value'] == 3.3  # copy on write
    st.set_gain_value('pid_pitch', 'nope', 1.0)  # a parameter not shown: no change
    assert st.state(now=12.0)[0] == version2
    st.set_node_gains('pid_pitch', None)
    assert st.state(now=12.0)[1]['gains'] == {}


def test_diagnostics_carry_their_age_and_the_worst_loop_health_is_the_pill():
    st = StationState([])
    st.add_diagnostics([_status('mixer: loop health', 1, 'late'),
                        _status('pid_roll: loop health', 0, 'ok')], now=5.0)
    st.add_diagnostics([_status('mixer: arming', 0, 'armed')], now=7.0)
    state = st.state(now=8.0)[1]
    assert [(d['name'], d['age']) for d in state['diagnostics']] == [
        ('mixer: arming', 1.0), ('mixer: loop health', 3.0), ('pid_roll: loop health', 3.0)]
    assert state['loop'] == {'name': 'mixer: loop health', 'level': 1, 'message': 'late'}
    assert loop_state([]) is None


def test_armed_is_the_arming_nodes_report_else_the_last_accepted_call():
    st = StationState([])
    assert st.armed_state() is None
    st.set_services('/mixer/arm', recorder=False)
    st.accept_arm(True)
    assert st.armed_state() is True  # no report yet: the call's answer
    st.add_diagnostics([_status('mixer: arming', armed=False)], now=1.0)
    assert st.armed_state() is False and st.state(now=1.0)[1]['armed'] is False
    st.add_diagnostics([_status('serial_bridge: arming', armed=True)], now=1.0)
    assert st.armed_state() is False  # another node's report


@pytest.mark.parametrize('node, name, value, reason', [
    ('pid_yaw', 'kp', 1.0, 'node pid_yaw is not running (or not among gain_nodes)'),
    ('pid_roll', 'period', 1.0, 'pid_roll has no writable numeric parameter period'),
    ('pid_roll', 'kp', 'high', "kp must be a number, got 'high'"),
    ('pid_roll', 'kp', True, 'kp must be a number, got True'),
    ('pid_roll', 'mag_kp', 40.5, 'mag_kp is an integer parameter, got 40.5'),
])
def test_a_parameter_request_is_refused_with_its_reason(node, name, value, reason):
    st = StationState(['pid_roll'])
    st.set_node_gains('pid_roll', {'kp': KP, 'mag_kp': MAG})
    assert st.check_parameter(node, name, value) == (None, reason)


def test_a_parameter_request_gets_the_parameters_type():
    st = StationState(['pid_roll'])
    st.set_node_gains('pid_roll', {'kp': KP, 'mag_kp': MAG})
    assert st.check_parameter('pid_roll', 'mag_kp', 41.0) == (41, '')
    value, reason = st.check_parameter('pid_roll', 'kp', 4)
    assert (value, type(value), reason) == (4.0, float, '')


def test_setpoints_in_aircraft_signs_become_flu_and_the_held_axes_stay():
    st = StationState([])
    sent = st.take_setpoint({'roll': 10.0, 'pitch': 5.0, 'signs': 'aircraft'})
    # aircraft: pitch up positive, FLU: pitch up is negative about +y
    assert sent.attitude == pytest.approx((math.radians(10.0), math.radians(-5.0), 0.0))
    assert sent.throttle is None
    sent = st.take_setpoint({'throttle': 1400.0})
    assert sent.attitude is None and sent.throttle == 1400.0
    sent = st.take_setpoint({'yaw': 90.0})
    assert sent.attitude == pytest.approx((math.radians(10.0), math.radians(-5.0),
                                           math.radians(90.0)))
    assert set(st.sent) == {'attitude', 'throttle'}
    assert st.state(now=0.0)[1]['setpoint'] == pytest.approx([10.0, -5.0, 90.0])


def test_gains_sort_kp_ki_kd_first():
    assert sorted(['mag_kp', 'kd', 'out_limit', 'ki', 'kp'], key=gain_order) == [
        'kp', 'ki', 'kd', 'mag_kp', 'out_limit']
