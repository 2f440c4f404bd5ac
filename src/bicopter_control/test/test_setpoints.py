"""Setpoint sources and the altitude loop core."""

import math

import pytest

from bicopter_control.altitude import AltitudeGains, AltitudeHold
from bicopter_control.setpoints import JoyMapping, Setpoint, constant, sine_sweep, steps


def test_constant_and_steps():
    base = Setpoint(0.1, 0.0, 0.0, 1500.0)
    assert constant(base)(12.0) is base
    f = steps(base, 'pitch', 0.05, 4.0)
    assert f(1.0).pitch == pytest.approx(0.05) and f(3.0).pitch == pytest.approx(-0.05)
    assert f(5.0).pitch == pytest.approx(0.05) and f(1.0).roll == 0.1 and f(1.0).throttle == 1500


def test_sine_sweep_frequency_rises():
    f = sine_sweep(Setpoint(), 'roll', 1.0, 1.0, 3.0, 10.0)
    assert f(0.0).roll == pytest.approx(0.0)
    # phase 2π(f0 t + (f1 − f0) t² / (2 T)): at t = 0.25 s, 2π(0.25 + 0.00625)
    assert f(0.25).roll == pytest.approx(math.sin(2 * math.pi * (0.25 + 0.00625)))
    assert f(10.25).roll == pytest.approx(f(0.25).roll)  # repeats


def test_joy_mapping_signs_and_garbage():
    m = JoyMapping(max_angle=0.4, max_yaw_rate=1.0)
    axes = [0.0] * 6
    axes[3] = 1.0    # right stick left
    axes[4] = 1.0    # right stick forward
    axes[0] = 0.5    # left stick left
    axes[1] = -1.0   # throttle down
    sp = m.apply(axes, 0.0, 0.1)
    assert sp.roll == pytest.approx(-0.4)   # stick left → roll left (negative FLU roll)
    assert sp.pitch == pytest.approx(0.4)   # stick forward → nose down (positive FLU pitch)
    assert sp.yaw == pytest.approx(0.05)    # yaw left integrates
    assert sp.throttle == pytest.approx(1000.0)
    sp = m.apply([float('nan'), 7.0], 3.1, 1.0)  # NaN → 0, out of range → clamped, short axes
    assert sp.throttle == pytest.approx(1850.0) and sp.roll == 0.0
    assert -math.pi <= sp.yaw <= math.pi


def test_altitude_hold_climbs_and_compensates_tilt():
    a = AltitudeHold(AltitudeGains(kp=100, ki=0, kd=0, hover=1500))
    assert a.update(1.0, 0.0, 0.0, 0.0, 0.01) == pytest.approx(1600)
    assert a.update(1.0, 1.0, 0.0, 0.0, 0.01) == pytest.approx(1500)
    assert a.update(1.0, 0.0, 0.0, math.radians(60), 0.01) == pytest.approx(1700)
    assert a.update(100.0, 0.0, 0.0, 0.0, 0.01) == 1850  # clamped to MAXTHROTTLE
