"""PID cores against hand-computed sequences, anti-windup, bumpless changes, wrap."""

import math

import pytest

from bicopter_control.pid import (MultiWiiAnglePid, MultiWiiGains, MultiWiiSI, TextbookGains,
                                  TextbookPid, gui_to_u8, wrap_pi)


def test_textbook_matches_hand_computed_sequence():
    # e = measured − setpoint; u = −(Kp e + Ki T Σe + Kd (e_k − e_{k−1}) / T)
    pid = TextbookPid(TextbookGains(kp=2.0, ki=1.0, kd=0.5, i_limit=100, out_limit=100,
                                    d_source='error'))
    T = 0.1
    errors = [0.1, 0.2, 0.0]
    expected = [
        -(2 * 0.1 + 1 * T * 0.1 + 0.0),              # no previous error: D = 0
        -(2 * 0.2 + 1 * T * 0.3 + 0.5 * 0.1 / T),
        -(0.0 + 1 * T * 0.3 + 0.5 * -0.2 / T),
    ]
    for e, want in zip(errors, expected):
        r = pid.update(e, 0.0, T)
        assert r.output == pytest.approx(want)
        assert r.p + r.i + r.d == pytest.approx(r.output)
        assert r.error == pytest.approx(e)


def test_textbook_derivative_on_measurement_ignores_setpoint_steps():
    pid = TextbookPid(TextbookGains(kp=0.0, kd=1.0, d_source='measurement'))
    pid.update(0.0, 0.0, 0.01)
    assert pid.update(0.0, 0.5, 0.01).d == 0.0          # setpoint step: no kick
    assert pid.update(0.01, 0.5, 0.01).d == pytest.approx(-1.0)


def test_textbook_gyro_derivative_and_low_pass():
    pid = TextbookPid(TextbookGains(kd=2.0, d_source='gyro', d_lpf_hz=10.0))
    dt = 0.01
    alpha = dt / (dt + 1 / (2 * math.pi * 10.0))
    assert pid.update(0.0, 0.0, dt, rate=1.0).d == pytest.approx(-2.0)  # filter starts at input
    assert pid.update(0.0, 0.0, dt, rate=0.0).d == pytest.approx(-2.0 * (1 - alpha))


def test_integrator_clamped_and_frozen_while_saturated():
    pid = TextbookPid(TextbookGains(kp=100.0, ki=50.0, i_limit=30.0, out_limit=50.0))
    for _ in range(100):
        r = pid.update(1.0, 0.0, 0.01)  # P alone (−100) saturates the output
    assert r.output == -50.0 and r.saturated
    assert pid.i_term == 0.0  # frozen: it would have pushed further into saturation
    pid2 = TextbookPid(TextbookGains(kp=1.0, ki=50.0, i_limit=30.0, out_limit=500.0))
    for _ in range(1000):
        pid2.update(1.0, 0.0, 0.01)
    assert pid2.i_term == -30.0  # clamp
    # unwinding is allowed while saturated
    pid.i_term = -40.0
    pid.update(-0.1, 0.0, 0.01)
    assert pid.i_term > -40.0


def test_gain_change_is_bumpless():
    pid = TextbookPid(TextbookGains(kp=1.0, ki=10.0))
    for _ in range(50):
        before = pid.update(0.1, 0.0, 0.01)
    pid.set_gains(TextbookGains(kp=1.0, ki=100.0))
    after = pid.update(0.1, 0.0, 0.01)
    # the change adds one step of the new Ki (100·0.1·0.01 = 0.1 µs), not the jump of
    # Ki·T·Σe re-evaluated with the new Ki (90·0.01·(51·0.1) ≈ 4.6 µs)
    assert after.output - before.output == pytest.approx(-100.0 * 0.1 * 0.01)


def test_yaw_error_wraps():
    pid = TextbookPid(TextbookGains(kp=1.0, wrap=True))
    r = pid.update(math.radians(179.0), math.radians(-179.0), 0.01)
    assert math.degrees(r.error) == pytest.approx(-2.0)
    assert r.output == pytest.approx(math.radians(2.0))
    assert wrap_pi(3 * math.pi) == pytest.approx(-math.pi)


def test_multiwii_angle_mode_by_hand():
    g = MultiWiiGains(p8=33, i8=30, d8=23, level_p8=90, level_i8=10, level_d8=100)
    pid = MultiWiiAnglePid('roll', g)
    # angle 10.0° (100), gyro 41 (≈10 °/s), stick 0
    out, p, i, d = pid.update(100, 41)
    err = -100
    p_acc = (err * 90) >> 7                       # −71
    i_acc = (err * 10) >> 12                      # −1 (floor)
    p_want = p_acc - ((41 * 33) >> 6)             # −71 − 21
    d_want = ((0 + 0 + 41) * 23) >> 5             # 29
    assert (p, i, d) == (p_want, i_acc, -d_want)
    assert out == p_want + i_acc - d_want
    # second loop: gyro history is the sum of the last three differences
    out2, p2, i2, d2 = pid.update(100, 45)
    assert d2 == -(((41 + 4) * 23) >> 5)
    assert i2 == (-200 * 10) >> 12


def test_multiwii_limits_and_windup():
    pid = MultiWiiAnglePid('pitch', MultiWiiGains(p8=0, i8=0, d8=0, level_p8=200, level_i8=50,
                                                  level_d8=10))
    for _ in range(200):
        out, p, i, d = pid.update(-900, 0)
    assert p == 50                                # ±5·LEVEL D8
    assert pid.error_angle_i == 10000             # windup ±10000
    assert i == (10000 * 50) >> 12
    # setpoint clamped to ±50°: stick 400 → 2·400 = 800 clamped to 500
    pid.reset()
    assert pid.update(0, 0, stick=400)[1] == min((500 * 200) >> 7, 50)


def test_multiwii_yaw_rate_loop():
    pid = MultiWiiAnglePid('yaw', MultiWiiGains(p8=68, i8=45, d8=0))
    out, p, i, d = pid.update(0, 100)
    assert p == (-100 * 68) >> 6
    assert i == (-100 * 45) >> 13
    assert out == p + i


def test_multiwii_gain_change_keeps_i_term():
    pid = MultiWiiAnglePid('roll', MultiWiiGains(level_i8=10))
    for _ in range(500):
        _, _, i_before, _ = pid.update(-50, 0)
    pid.set_gains(MultiWiiGains(level_i8=20))
    _, _, i_after, _ = pid.update(-50, 0)
    assert abs(i_after - i_before) <= 1


def test_gui_values_map_to_u8():
    assert gui_to_u8(3.3, 0.030, 23) == (33, 30, 23)
    assert gui_to_u8(0.1, 0.010, 16) == (1, 10, 16)
    with pytest.raises(ValueError, match='kp'):
        gui_to_u8(3.35, 0.03, 23)
    with pytest.raises(ValueError, match='kd'):
        gui_to_u8(3.3, 0.03, 300)


def test_multiwii_si_adapter_units():
    si = MultiWiiSI('roll', MultiWiiGains(p8=0, i8=0, d8=0, level_p8=128, level_i8=0))
    r = si.update(math.radians(-10.0), 0.0, 0.0)
    assert r.output == 100.0  # 100 tenths of a degree × 128 >> 7
    assert r.error == pytest.approx(math.radians(-10.0))
    si.reset()
    r = si.update(0.0, math.radians(10.0), 0.0)  # setpoint 10° → stick 50 → 2·stick = 100
    assert r.output == 100.0
