"""Setpoint sources and the altitude loop core."""

import math

import pytest

from bicopter_control.altitude import AltitudeGains, AltitudeHold
from bicopter_control.setpoints import JoyMapping, Schedule, Setpoint, constant, sine_sweep, steps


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


def test_schedule_applies_by_stamp_whatever_the_arrival_order():
    """The value for a sample is the latest stamped at or before it, however deliveries
    interleave with samples; early setpoints wait, a late one is reported."""
    def run(events):
        s, out, late = Schedule(), [], []
        for kind, stamp, value in events:
            if kind == 'sp':
                late.append(s.add(stamp, value))
            else:
                out.append(s.at(stamp))
        return out, late

    samples = [('imu', k * 10, None) for k in range(6)]
    sps = [('sp', 0, 'a'), ('sp', 20, 'b'), ('sp', 45, 'c')]
    ahead, late = run(sps + samples)  # all setpoints delivered before the first sample
    assert ahead == ['a', 'a', 'b', 'b', 'b', 'c'] and late == [False] * 3
    mixed, late = run([sps[0], samples[0], sps[2], samples[1], sps[1]] + samples[2:])
    assert mixed == ahead and late == [False] * 3  # order of delivery does not matter
    assert run(samples[:1] + sps)[0] == [None]  # nothing applies before a setpoint
    out, late = run([sps[0]] + samples[:3] + [('sp', 15, 'x')] + samples[3:])
    assert out == ['a', 'a', 'a', 'x', 'x', 'x'] and late == [False, True]  # after sample 20
    # while no value is in force a sample waits: a setpoint then is not late
    assert run(samples[:2] + [('sp', 15, 'x')] + samples[2:])[1] == [False]


def test_schedule_ties_and_duplicates_take_the_last_delivered():
    s = Schedule()
    s.add(10, 'first')
    s.add(10, 'second')
    assert s.at(10) == 'second' and s.at(11) == 'second'


def test_schedule_resent_setpoints_change_nothing():
    s = Schedule()
    for stamp, value in ((0, 'a'), (20, 'b'), (40, 'c')):
        s.add(stamp, value)
    assert s.at(25) == 'b'
    # the stream re-sends its window after a stall: applied and pending ones are not late
    assert [s.add(st, v) for st, v in ((0, 'a'), (20, 'b'), (40, 'c'))] == [False] * 3
    assert s.at(39) == 'b' and s.at(40) == 'c'
    assert s.add(30, 'new') is True  # a different setpoint for a time already past is late


def test_schedule_says_when_the_value_at_a_stamp_is_final():
    s = Schedule()
    assert not s.covers(0)
    s.add(0, 1.0)
    assert s.covers(0) and not s.covers(1)
    s.add(20, 2.0)
    assert s.covers(10) and s.at(10) == 1.0  # nothing stamped ≤ 10 can come any more
    s.add(20, 2.0)  # a re-send moves nothing
    assert s.horizon_ns == 20 and not s.covers(21)


def test_excitation_stays_within_its_bounds_and_starts_from_the_base():
    import numpy as np
    from bicopter_control.setpoints import Excitation
    e = Excitation(angle=math.radians(8.0), yaw_angle=math.radians(20.0), throttle=60.0,
                   max_rate=math.radians(150.0), f0=0.2, f1=6.0, period=10.0, start=2.0)
    base = Setpoint(0.1, -0.05, 0.3, 1650.0)
    f = e.source(base)
    assert f(0.0) == base and f(2.0) == base  # before the start, and at it (fade from zero)
    t = np.arange(0.0, 25.0, 1e-4)  # a finer grid than the one the bounds were found on
    v = np.array([[getattr(f(x), c) for c in ('roll', 'pitch', 'yaw', 'throttle')] for x in t])
    d = v - [base.roll, base.pitch, base.yaw, base.throttle]
    assert np.abs(d[:, :2]).max() <= e.angle + 1e-12
    assert np.abs(d[:, 2]).max() <= e.yaw_angle + 1e-12
    assert np.abs(d[:, 3]).max() <= e.throttle + 1e-9
    rate = np.abs(np.diff(v, axis=0)) / 1e-4
    assert rate[:, :3].max() <= e.max_rate
    assert rate[:, 3].max() <= e.max_rate * e.throttle / e.angle
    # every channel moves, each on its own harmonics (uncorrelated over a period)
    h = e.harmonics()
    freqs = [set(h[c][0]) for c in ('roll', 'pitch', 'yaw', 'throttle')]
    assert all(freqs) and sum(len(s) for s in freqs) == len(set().union(*freqs))
    assert min(min(s) for s in freqs) >= 0.2 and max(max(s) for s in freqs) <= 6.0
    w = (t >= 2.0 + e.fade) & (t < 2.0 + e.fade + 10.0)
    c = np.corrcoef(d[w].T)
    assert np.all(np.abs(c[np.triu_indices(4, 1)]) < 0.05)


def test_excitation_with_a_zero_bound_leaves_that_channel_at_its_base():
    from bicopter_control.setpoints import Excitation
    f = Excitation(yaw_angle=0.0, throttle=0.0, start=0.0).source(Setpoint(0, 0, 0.2, 1600))
    assert all(f(x).yaw == 0.2 and f(x).throttle == 1600 for x in (0.5, 3.3, 17.0))
    assert any(abs(f(x).roll) > 1e-3 for x in (0.5, 3.3, 17.0))
