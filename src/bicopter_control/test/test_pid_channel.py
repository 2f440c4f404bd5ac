"""The PID channel core: stamp order, dt from stamps, the integrators held below the reset
throttle, input clamps, the yaw wrap and bad input, on both forms."""

import math

import numpy as np
import pytest

from bicopter_control.pid import MultiWiiSI, TextbookGains, TextbookPid
from bicopter_control.pid_channel import (MAX_ANGLE, MAX_RATE, ORDER_NEW, ORDER_OLD,
                                          ORDER_REPEATED, ORDER_REWOUND, STEP_BAD, STEP_OK,
                                          STEP_OLD, STEP_REPEATED, PidChannel, wrap_heading)

PERIOD = 0.0028
MS = 1_000_000  # ns


def textbook(yaw=False, **kw):
    gains = TextbookGains(kp=400.0, ki=200.0, kd=30.0, i_limit=200.0, wrap=yaw, **kw)
    return PidChannel(TextbookPid(gains), yaw, PERIOD)


def test_a_repeated_or_older_stamp_leaves_the_state_alone():
    ch = textbook()
    assert ch.order(5 * MS) == ORDER_NEW
    assert ch.step(0.1, 0.0, 0.0, 5 * MS, 1500.0)[0] == STEP_OK
    before = ch.controller.state.copy()
    assert ch.order(5 * MS) == ORDER_REPEATED
    assert ch.step(0.1, 0.0, 0.0, 5 * MS, 1500.0)[0] == STEP_REPEATED
    assert ch.order(4 * MS) == ORDER_OLD
    status, rewound, _, result = ch.step(0.1, 0.0, 0.0, 4 * MS, 1500.0)
    assert (status, rewound, result) == (STEP_OLD, False, None)
    assert np.array_equal(ch.controller.state, before) and ch.last_stamp == 5 * MS


def test_lockstep_follows_a_rewound_stamp_and_says_so():
    ch = PidChannel(TextbookPid(TextbookGains(kp=400.0)), False, PERIOD, follow_rewind=True)
    ch.step(0.1, 0.0, 0.0, 5 * MS, 1500.0)
    assert ch.order(4 * MS) == ORDER_REWOUND
    status, rewound, _, result = ch.step(0.1, 0.0, 0.0, 4 * MS, 1500.0)
    assert status == STEP_OK and rewound and ch.last_stamp == 4 * MS


@pytest.mark.parametrize('gap_ns, dt', [(2 * MS, 0.002), (0, None), (21 * 2800000, PERIOD),
                                        (20 * 2800000, 20 * PERIOD)])
def test_dt_is_the_stamp_difference_within_twenty_periods_else_the_period(gap_ns, dt):
    """The I term grows by ki·error·dt: it shows the dt the step took."""
    ch = PidChannel(TextbookPid(TextbookGains(ki=100.0, i_limit=1000.0, out_limit=1000.0)),
                    False, PERIOD)
    ch.step(0.0, 0.0, 0.0, 10 * MS, 1500.0)
    status, _, _, r = ch.step(0.5, 0.0, 0.0, 10 * MS + gap_ns, 1500.0)
    if dt is None:
        assert status == STEP_REPEATED
    else:
        assert r.i == pytest.approx(-100.0 * 0.5 * dt, rel=1e-9)


def test_the_first_sample_integrates_over_the_nominal_period():
    ch = PidChannel(TextbookPid(TextbookGains(ki=100.0, i_limit=1000.0)), False, PERIOD)
    assert ch.step(0.5, 0.0, 0.0, 123 * MS, 1500.0)[3].i == pytest.approx(-100.0 * 0.5 * PERIOD)


@pytest.mark.parametrize('form', ['textbook', 'multiwii'])
def test_integrators_are_held_at_zero_below_the_reset_throttle(form):
    pid = (TextbookPid(TextbookGains(ki=200.0, i_limit=200.0)) if form == 'textbook'
           else MultiWiiSI('roll'))
    ch = PidChannel(pid, False, PERIOD, i_reset_throttle=1100.0)
    stamp = 0
    for _ in range(200):
        stamp += 2800000
        r = ch.step(0.2, 0.0, 0.0, stamp, 1500.0)[3]
    assert r.i != 0.0
    stamp += 2800000
    held = ch.step(0.2, 0.0, 0.0, stamp, 1099.0)[3]
    pid.reset()
    fresh = PidChannel(pid, False, PERIOD).step(0.2, 0.0, 0.0, stamp, 1099.0)[3]
    assert held.i == pytest.approx(fresh.i, rel=1e-9) and abs(held.i) < abs(r.i) / 10
    # without a throttle (none known yet) nothing is reset
    ch2 = PidChannel(pid, False, PERIOD, i_reset_throttle=1100.0)
    pid.reset()
    for k in range(1, 50):
        r = ch2.step(0.2, 0.0, 0.0, k * 2800000, None)[3]
    assert r.i != 0.0


def test_yaw_setpoints_wrap_across_pi_and_roll_setpoints_are_clamped():
    yaw = textbook(yaw=True)
    # a heading of 3.1 rad measured, −3.1 asked: 0.083 rad apart across ±π, not 6.2
    r = yaw.step(3.1, -3.1, 0.0, MS, 1500.0)[3]
    assert r.error == pytest.approx(6.2 - 2.0 * math.pi)
    r = yaw.step(0.0, 2.0 * math.pi + 0.25, 0.0, 2 * MS, 1500.0)[3]
    assert r.error == pytest.approx(-0.25)
    roll = textbook()
    status, _, clamped, r = roll.step(0.0, 1e9, 1e308, MS, 1e308)
    assert status == STEP_OK and clamped == 3
    assert r.error == -MAX_ANGLE
    assert math.isfinite(r.output) and abs(r.output) <= 500.0


def test_wrap_heading_is_math_remainder_off_the_tie():
    for a in np.linspace(-40.0, 40.0, 2001):
        assert wrap_heading(a) == math.remainder(a, 2.0 * math.pi)


@pytest.mark.parametrize('bad', ['measured', 'setpoint', 'rate', 'throttle'])
def test_a_non_finite_input_is_bad_and_changes_nothing(bad):
    ch = textbook()
    ch.step(0.1, 0.0, 0.0, MS, 1500.0)
    state, stamp = ch.controller.state.copy(), ch.last_stamp
    args = {'measured': 0.1, 'setpoint': 0.0, 'rate': 0.0, 'throttle': 1500.0}
    args[bad] = math.nan
    status, _, _, result = ch.step(args['measured'], args['setpoint'], args['rate'], 2 * MS,
                                   args['throttle'])
    assert (status, result) == (STEP_BAD, None)
    assert np.array_equal(ch.controller.state, state) and ch.last_stamp == stamp
    assert ch.step(0.1, 0.0, 0.0, 2 * MS, 1500.0)[0] == STEP_OK


def test_the_rate_clamp_is_the_sensors_full_scale():
    ch = PidChannel(TextbookPid(TextbookGains(kd=1.0, d_source='gyro', out_limit=1e6)),
                    False, PERIOD)
    assert ch.step(0.0, 0.0, -1e9, MS, 1500.0)[3].d == pytest.approx(MAX_RATE)
