"""BI mixer against MultiWii's formulas and saturation cases; arming, failsafe, combining."""

import math

import pytest

from bicopter_control.mixer import (FLU_DIRECTIONS, MULTIWII_DIRECTIONS, MixerConfig, mix,
                                    mix_multiwii_int)
from bicopter_control.pole_placement import from_polynomial, from_zeta_omega, to_microseconds
from bicopter_control.supervisor import ArmingConfig, StampCombiner, Supervisor


def test_multiwii_default_formulas():
    ml, mr, sl, sr = mix_multiwii_int(1500, 40, 30, 20)
    assert (ml, mr) == (1540, 1460)
    assert (sl, sr) == (1500 + 20 + 30, 1500 + 20 - 30)  # LEFT mid+yaw+pitch, RIGHT mid+yaw−pitch


def test_flu_directions_reverse_yaw_only():
    r = mix(MixerConfig(directions=FLU_DIRECTIONS), 1500, 0, 30, 20)
    assert (r.servo_left, r.servo_right) == (1500 - 20 + 30, 1500 - 20 - 30)
    assert MULTIWII_DIRECTIONS[:2] == FLU_DIRECTIONS[:2]


def test_top_saturation_keeps_roll_difference():
    ml, mr, _, _ = mix_multiwii_int(1800, 100, 0, 0)
    assert (ml, mr) == (1850, 1650)
    assert ml - mr == 200


def test_bottom_saturation_lift_and_clamp():
    cfg = MixerConfig()
    r = mix(cfg, 1200, 100, 0, 0)
    assert (r.motor_left, r.motor_right) == (1350, 1150) and r.motor_saturated
    # the firmware itself only clamps at the bottom
    assert mix_multiwii_int(1200, 100, 0, 0)[:2] == (1300, 1150)
    # too much roll for the range: both ends clamp
    r = mix(cfg, 1500, 1000, 0, 0)
    assert (r.motor_left, r.motor_right) == (1850, 1150)


def test_servo_clamp_and_disarmed():
    r = mix(MixerConfig(), 1500, 0, 800, 0)
    assert (r.servo_left, r.servo_right) == (2000, 1020) and r.servo_saturated
    r = mix(MixerConfig(servo_middle_left=1480), 1700, 100, 50, 50, armed=False)
    assert r.as_tuple() == (1000, 1000, 1480, 1500)


def test_config_check():
    assert MixerConfig().check() is None
    assert 'min_throttle' in MixerConfig(min_throttle=1900).check()
    assert 'servo_middle_left' in MixerConfig(servo_middle_left=900).check()


def test_combiner_by_stamp():
    c = StampCombiner()
    assert c.add(10, 'roll', 1.0) is None
    assert c.add(20, 'roll', 2.0) is None
    assert c.add(20, 'pitch', 3.0) is None
    assert c.add(10, 'pitch', 4.0) is None
    assert c.add(20, 'yaw', 5.0) == {'roll': 2.0, 'pitch': 3.0, 'yaw': 5.0}
    assert c.dropped == 1  # stamp 10 never completed
    assert c.add(10, 'yaw', 6.0) is None and c.stale == 1


def test_arming_refusals_and_failsafe_latch():
    s = Supervisor(ArmingConfig(input_timeout=0.25, failsafe_timeout=0.25))
    ok, msg = s.request_arm(True, 1.0)
    assert not ok and 'imu/data' in msg
    s.note_imu(1.0, math.radians(40.0))
    s.note_pid(1.0)
    ok, msg = s.request_arm(True, 1.1)
    assert not ok and 'level' in msg
    s.note_imu(1.1, 0.01)
    s.note_throttle(1500)
    ok, msg = s.request_arm(True, 1.1)
    assert not ok and 'throttle' in msg
    s.note_throttle(1000)
    assert s.request_arm(True, 1.1) == (True, 'armed')
    assert not s.check(1.2)
    assert s.check(1.26) and s.failsafe and not s.armed
    assert not s.check(5.0)  # latched, no second trip
    s.note_pid(5.0)
    s.note_imu(5.0, 0.0)
    assert s.failsafe and not s.armed  # recovery needs a new arm
    assert s.request_arm(True, 5.0)[0] and not s.failsafe


def test_pole_placement_reproduces_the_paper():
    g = from_polynomial(331.0, 1950.0, 1939.7)
    assert round(g.kd, 4) == 0.1706
    assert round(g.kp, 4) == 1.0053
    h = from_zeta_omega(g.zeta, g.omega_n, 1939.7)
    assert h.kp == pytest.approx(g.kp) and h.kd == pytest.approx(g.kd)
    assert to_microseconds(1.0, 0.005) == pytest.approx(100.0)
    with pytest.raises(ValueError):
        from_polynomial(-1.0, 1.0, 1.0)


# --- MultiWii's safety rules (Output.cpp, mixTable) -------------------------------------------

def test_multiwii_motors_idle_below_mincheck_while_armed():
    # motor[i] = conf.minthrottle when rcData[THROTTLE] < MINCHECK (1100), PID or not
    assert mix_multiwii_int(1099, 300, 0, 0)[:2] == (1150, 1150)
    # the curved throttle (rcCommand ≥ MINTHROTTLE) is mixed, the stick decides
    assert mix_multiwii_int(1150, 300, 0, 0, stick_throttle=1050)[:2] == (1150, 1150)
    assert mix_multiwii_int(1150, 300, 0, 0, stick_throttle=1100)[:2] == (1450, 1150)
    assert mix_multiwii_int(1150, 300, 0, 0, armed=False, stick_throttle=1050)[:2] == (1000, 1000)


def test_multiwii_servos_are_mixed_while_disarmed():
    # the firmware keeps mixing and writing the servos; only the motors go to MINCOMMAND
    assert mix_multiwii_int(1383, 4, 4, 0, armed=False) == (1000, 1000, 1504, 1496)
    assert mix_multiwii_int(1000, 0, 800, 0, armed=False)[2:] == (2000, 1020)


def test_textbook_mixer_has_the_mincheck_rule_on_by_default():
    r = mix(MixerConfig(), 1050, 300, 0, 0)
    assert (r.motor_left, r.motor_right) == (1150, 1150)
    # without the rule: 1350/750, lifted by the bottom rule as far as 1150 at the low side
    r = mix(MixerConfig(idle_below_min_check=False), 1050, 300, 0, 0)
    assert (r.motor_left, r.motor_right) == (1750, 1150)
    r = mix(MixerConfig(min_check=1000), 1050, 300, 0, 0)
    assert (r.motor_left, r.motor_right) == (1750, 1150)


def test_mixer_node_parameters_reach_the_core():
    from bicopter_control.mixer_node import _config, _specs
    values = {p.name: p.default for p in _specs()}
    cfg = _config(values)
    assert cfg.idle_below_min_check and cfg.min_check == 1100.0 and not cfg.mix_servos_disarmed
    values.update(idle_below_min_check=False, min_check=1050.0)
    cfg = _config(values)
    assert not cfg.idle_below_min_check and cfg.min_check == 1050.0


def test_inputs_are_clamped_to_their_range_before_any_arithmetic():
    cfg = MixerConfig()
    # 1e308 + roll − (1e308 − 1850) cancelled to 0 and the bottom lift made 1150 of it
    r = mix(cfg, 1e308, 0.0, 0.0, 0.0)
    assert (r.motor_left, r.motor_right) == (1850, 1850) and r.input_clamped
    assert mix(cfg, -1e308, 0.0, 0.0, 0.0).as_tuple()[:2] == (1150, 1150)
    r = mix(cfg, 1500, 1e308, -1e308, 1e308)
    assert r.as_tuple() == (1850, 1150, 1020, 1500) and r.input_clamped  # as ±1000 µs
    assert not mix(cfg, 1500, 40, 30, 20).input_clamped
    # inside the physical range nothing changes
    assert mix(cfg, 2000, 100, 0, 0).as_tuple()[:2] == mix(cfg, 1900, 100, 0, 0).as_tuple()[:2]
    assert mix(cfg, 1e308, 1e308, 0, 0, armed=False).input_clamped


def test_combiner_in_lockstep_follows_a_stamp_before_the_last():
    # real time: an older stamp is stale; lockstep: the plant is the only clock, so an older
    # stamp means the newer one came from elsewhere, and it is the next sample
    c = StampCombiner(monotonic=False)
    for axis in ('roll', 'pitch', 'yaw'):
        out = c.add(20, axis, 1.0)
    assert out is not None and c.last_stamp == 20
    for axis in ('roll', 'pitch'):
        assert c.add(10, axis, 2.0) is None
    assert c.add(10, 'yaw', 2.0) == {'roll': 2.0, 'pitch': 2.0, 'yaw': 2.0}
    assert c.rewound == 1 and c.stale == 0
    assert c.add(10, 'roll', 3.0) is None and c.stale == 1  # the same stamp again: stale
    m = StampCombiner()
    for axis in ('roll', 'pitch', 'yaw'):
        m.add(20, axis, 1.0)
    assert m.add(10, 'roll', 2.0) is None and m.stale == 1


def _armed_supervisor(now=1.0):
    s = Supervisor(ArmingConfig(failsafe_timeout=0.25))
    s.note_imu(now, 0.0)
    s.note_pid(now)
    for name in ('imu/data', 'control/roll', 'control/pitch', 'control/yaw'):
        s.note_input(name, now)
    assert s.request_arm(True, now)[0]
    return s


def test_failsafe_names_the_input_that_stopped():
    s = _armed_supervisor()
    for t in (1.02, 1.04):
        s.note_input('control/roll', t)
        s.note_input('control/yaw', t)
        s.note_input('imu/data', t)
        s.check(t)
    t = 1.04
    while not s.check(t):
        t += 0.02
        s.note_input('imu/data', t)
    assert s.failsafe and not s.armed and s.failsafe_count == 1
    assert 'control/pitch stopped (pid_pitch)' in s.reason, s.reason
    assert 'control/roll' not in s.reason.split(';')[1] and 'timeout 0.25 s' in s.reason
    assert s.last_trip == s.reason

    s = _armed_supervisor()
    t = 1.0
    while not s.check(t):
        t += 0.02
    assert 'imu/data stopped (the estimator' in s.reason, s.reason


def test_a_late_check_defers_the_verdict_once():
    # a check that comes long after the previous one means the mixer itself did not run: the
    # PID sets may be waiting in its queue, so it looks again on the next check first
    s = _armed_supervisor()
    s.check(1.02)
    assert not s.check(1.5) and s.armed and s.deferred == 1
    s.note_pid(1.505)  # the queued set, taken right after the late check
    assert not s.check(1.52) and s.armed
    assert s.worst_gap == pytest.approx(0.505) and s.gaps_over == {0.1: 1, 0.25: 1, 0.5: 1,
                                                                   1.0: 0}
    # of two late checks in a row the second judges: a starved mixer cannot hold it off
    assert not s.check(2.0) and s.deferred == 2
    assert s.check(2.5) and s.failsafe
