"""The arming state machine, one transition per test, time passed in (no port, no ROS).

The rule under test: arming never comes back by itself."""

import pytest

from bicopter_bridge.arming import (ARM_GESTURE, ARMED, ARMING, AUX, DISARM_FAILED,
                                        DISARM_GESTURE, DISARMED, DISARMING, GESTURE_HOLD,
                                        GESTURE_REST, STICKS, Arming)


def ready(method=AUX, now=0.0, **kw):
    a = Arming(method=method, timeout=2.0, rc_lapse=0.1, setpoint_timeout=1.0, **kw)
    a.on_connect(now)
    a.on_ready(now)
    a.on_status(False, None, now)
    return a


def outcome(a):
    [o] = a.take_outcomes()
    return o


def armed(method=AUX):
    a = ready(method)
    a.request(True, 0.1, 'arm')
    a.on_status(False, None, 0.12)
    a.rc_intent(0.12)
    a.on_status(True, None, 0.3)
    assert a.state == ARMED and outcome(a).ok
    a.on_setpoint(0.3)
    return a


def test_arm_waits_for_a_fresh_status_then_is_confirmed():
    a = ready()
    a.on_status(False, ['CALIB'], 0.05)  # an old STATUS: it does not refuse a later request
    a.request(True, 0.1, 'req')
    assert a.state == ARMING and a.take_outcomes() == []
    assert not a.rc_intent(0.1).aux_high  # nothing asked before a STATUS taken after it
    a.on_status(False, ['CALIB'], 0.2, sampled=0.08)  # polled before the request
    assert a.state == ARMING and not a.rc_intent(0.14).aux_high
    a.on_status(False, [], 0.2)
    assert a.rc_intent(0.18).aux_high
    a.on_status(True, None, 0.3)
    o = outcome(a)
    assert (o.token, o.ok, a.state) == ('req', True, ARMED)
    assert a.rc_intent(0.14).aux_high


def test_arm_refused_by_the_board_names_its_flags():
    a = ready()
    a.request(True, 0.6, 'req')
    a.on_status(False, ['RXLOSS', 'CALIB'], 0.7)
    o = outcome(a)
    assert not o.ok and 'RXLOSS, CALIB' in o.message and a.state == DISARMED
    assert not a.rc_intent(0.7).aux_high  # the AUX never went high


def test_arm_refused_while_trying_drops_the_aux_at_once():
    a = ready()
    a.request(True, 1.0, 'req')
    a.on_status(False, [], 1.02)
    assert a.rc_intent(1.02).aux_high
    a.on_status(False, ['ANGLE'], 1.05)  # sampled before the RC frame reached the board
    assert a.state == ARMING
    a.on_status(False, ['ANGLE', 'ARMSWITCH'], 1.2)
    o = outcome(a)
    assert not o.ok and 'ANGLE, ARMSWITCH' in o.message
    assert a.state == DISARMED and not a.rc_intent(1.21).aux_high


def test_arm_timeout_without_flags_gives_the_multiwii_reason_and_lets_go():
    a = ready(STICKS)
    a.request(True, 0.0, 'req')
    a.on_status(False, None, 0.01)
    assert a.rc_intent(0.01).gesture == ARM_GESTURE
    a.tick(1.0)
    assert a.state == ARMING
    a.tick(2.1)
    o = outcome(a)
    assert not o.ok and 'calibrates its gyro' in o.message
    assert a.state == DISARMED and a.rc_intent(2.1).gesture is None


def test_arm_gesture_is_given_again_after_a_rest_until_the_timeout():
    a = ready(STICKS)
    a.timeout = 10.0
    a.request(True, 0.0, 'req')
    a.on_status(False, None, 0.01)
    changes, t, gesture = [], 0.01, ARM_GESTURE
    assert a.rc_intent(t).gesture == ARM_GESTURE
    while t < 9.9:
        t += 0.04  # the RC keep-alive's 25 Hz
        g = a.rc_intent(t).gesture
        if g != gesture:
            changes.append((t, g))
            gesture = g
    want, at = [], 0.01
    for hold in (GESTURE_HOLD, 2 * GESTURE_HOLD, 4 * GESTURE_HOLD):  # each hold twice as long
        at += hold
        want.append((at, None))
        at += GESTURE_REST
        want.append((at, ARM_GESTURE))
    assert [g for _, g in changes] == [g for _, g in want]
    for (t_seen, _), (t_want, _) in zip(changes, want):
        assert abs(t_seen - t_want) < 0.045, changes  # within one RC frame
    a.tick(10.1)
    o = outcome(a)
    assert not o.ok and 'the gesture given 4 times' in o.message, o.message
    a.request(True, 11.0, 'again')  # a new request starts again from the first, short hold
    a.on_status(False, None, 11.01)
    assert a.rc_intent(11.01).gesture == ARM_GESTURE
    assert a.rc_intent(11.02 + GESTURE_HOLD).gesture is None


def test_disarm_confirmed():
    a = armed(STICKS)
    a.request(False, 0.5, 'req')
    assert a.state == DISARMING and a.rc_intent(0.5).gesture == DISARM_GESTURE
    a.on_status(False, None, 0.7)
    o = outcome(a)
    assert o.ok and o.message == 'board disarmed' and a.state == DISARMED
    assert a.rc_intent(0.72).gesture is None


def test_disarm_timeout_is_an_error_and_never_reverted():
    a = armed(AUX)
    a.request(False, 0.5, 'req')
    a.on_status(True, None, 1.0)
    a.tick(2.6)
    o = outcome(a)
    assert not o.ok and 'still reports armed' in o.message and 'keeps sending' in o.message
    assert a.state == DISARM_FAILED and a.error
    for t in (2.7, 5.0, 60.0):
        a.on_status(True, None, t)
        a.tick(t)
        assert a.state == DISARM_FAILED and not a.rc_intent(t).aux_high
    a.request(True, 61.0, 'again')
    o = outcome(a)
    assert not o.ok and 'unconfirmed' in o.message and not a.want_armed
    a.on_status(False, None, 62.0)
    assert a.state == DISARMED and not a.error


def test_lost_disarm_link_gone_before_the_confirmation():
    a = armed(STICKS)
    a.request(False, 0.5, 'req')
    a.on_disconnect(0.6)
    o = outcome(a)
    assert not o.ok and 'link lost before the board confirmed' in o.message
    assert a.state == DISARM_FAILED
    a.on_connect(1.0)
    a.on_ready(1.0)
    a.on_status(True, None, 1.1)  # the board kept running armed
    assert a.rc_intent(1.1).gesture == DISARM_GESTURE
    a.on_status(False, None, 1.5)
    assert a.state == DISARMED and a.rc_intent(1.5).gesture is None


def test_reconnect_while_armed_wants_disarmed_and_never_rearms():
    a = armed(AUX)
    a.on_disconnect(1.0)
    assert a.state == DISARMED and not a.want_armed
    a.on_connect(1.5)
    a.on_ready(1.6)
    assert not a.rc_intent(1.6).aux_high
    a.on_status(True, None, 1.7)  # the board was still armed: the bridge disarms it
    assert a.state == DISARMING and not a.rc_intent(1.7).aux_high
    a.on_status(False, None, 1.9)
    for t in (2.0, 10.0, 100.0):
        a.tick(t)
        assert a.state == DISARMED and not a.rc_intent(t).aux_high
    assert a.take_outcomes() == []  # no request was ever made again


def test_reboot_while_armed_no_link_drop():
    a = armed(AUX)
    a.on_status(False, None, 0.5)  # the board came back from a reset, disarmed
    assert a.state == DISARMED and 'by itself' in a.reason
    for t in (0.6, 5.0):
        assert not a.rc_intent(t).aux_high


def test_rc_keep_alive_gap_disarms_an_aux_armed_board():
    a = armed(AUX)
    for i in range(1, 8):  # every 40 ms
        assert a.rc_intent(0.1 + 0.04 * i).aux_high
    intent = a.rc_intent(0.60)  # 220 ms without a frame: the board may have let go
    assert not intent.aux_high and a.state == DISARMING and 'gap of 220 ms' in a.reason
    a.on_status(False, None, 0.7)
    assert a.state == DISARMED and not a.rc_intent(0.72).aux_high


def test_rc_keep_alive_gap_with_sticks_is_counted_only():
    a = armed(STICKS)
    for i in range(1, 8):
        a.rc_intent(0.1 + 0.04 * i)
    a.rc_intent(0.60)
    assert a.state == ARMED and a.n['rc_lapses'] == 1  # resumed sticks cannot arm by themselves


def test_stale_setpoints_disarm():
    a = armed(AUX)
    a.on_setpoint(0.8)
    a.tick(1.7)
    assert a.state == ARMED
    a.tick(1.9)
    assert a.state == DISARMING and 'setpoints stale' in a.reason
    assert not a.rc_intent(1.9).aux_high


def test_setpoint_clock_starts_at_arming():
    a = ready(AUX)
    a.request(True, 10.0, 'req')
    a.on_status(False, None, 10.1)
    a.on_status(True, None, 10.2)
    a.tick(11.0)
    assert a.state == ARMED  # no setpoint yet, but armed only 0.8 s ago
    a.tick(11.3)
    assert a.state == DISARMING


def test_refusals_before_the_board_is_ready():
    a = Arming()
    a.request(True, 0.0, 'arm')
    a.request(False, 0.0, 'disarm')
    arm, disarm = a.take_outcomes()
    assert not arm.ok and 'not connected' in arm.message
    assert not disarm.ok and 'sends the disarmed state' in disarm.message


def test_caller_refusal_and_duplicates():
    a = ready()
    a.request(True, 0.0, 'a', refusal='throttle setpoint 1400 µs is not low')
    assert not outcome(a).ok and a.state == DISARMED
    a.request(True, 0.1, 'b')
    a.request(True, 0.1, 'c')
    assert not outcome(a).ok and a.state == ARMING  # one attempt at a time
    a.request(False, 0.2, 'd')
    cancelled = outcome(a)
    assert (cancelled.token, cancelled.ok) == ('b', False) and a.state == DISARMING
    a.on_status(False, None, 0.3)
    assert outcome(a).token == 'd'


def test_board_reporting_armed_against_the_wish_is_disarmed():
    a = ready(STICKS)
    a.on_status(True, None, 1.0)  # e.g. armed from its own receiver
    assert a.state == DISARMING and a.rc_intent(1.0).gesture == DISARM_GESTURE
    a.tick(3.1)
    assert a.state == DISARM_FAILED


@pytest.mark.parametrize('method', [AUX, STICKS])
def test_arming_again_needs_a_new_request_after_any_loss(method):
    a = armed(method)
    a.on_disconnect(1.0)
    a.on_connect(2.0)
    a.on_ready(2.0)
    a.on_status(False, None, 2.1)
    for t in (2.2, 3.0, 30.0):
        a.tick(t)
        i = a.rc_intent(t)
        assert not i.aux_high and i.gesture is None and not a.want_armed
    a.request(True, 31.0, 'new')
    assert a.state == ARMING
    a.on_status(False, None, 31.1)
    a.on_status(True, None, 31.2)
    assert a.state == ARMED and outcome(a).ok
