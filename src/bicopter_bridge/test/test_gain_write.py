"""One gain write (SET_PID + read-back) decided by the board's answers, time passed in; and the
GUI-unit tables it writes."""

import pytest

from bicopter_msp import gains, payloads as m, rates
from bicopter_bridge.gain_write import GainWrite
from bicopter_msp.timing import ReplyTiming

OLD = m.Pid(((33, 30, 23),) * 10)
NEW = OLD.with_axis('roll', (40, 30, 23))


def test_read_back_equal_is_success_with_latencies():
    g = GainWrite(NEW, 1.0, 0.5)
    g.on_ack(1.040)
    g.on_readback(NEW, 1.052)
    assert g.done and g.ok
    assert 'acknowledged after 40 ms, read back after 52 ms' in g.message


def test_an_acknowledged_write_is_never_reported_refused():
    g = GainWrite(NEW, 1.0, 1.0)  # a wait of 3 × the measured round trips
    g.on_ack(1.62)  # the 620 ms acknowledgement seen on a busy Betaflight link
    g.tick(1.9)
    assert not g.done
    g.tick(2.1)
    assert g.done and g.ok and g.reread and 'acknowledged SET_PID after 620 ms' in g.message


def test_no_answer_at_all_is_a_failure_and_the_table_is_read_again():
    g = GainWrite(NEW, 1.0, 0.5)
    g.tick(1.51)
    assert g.done and not g.ok and g.reread and 'no answer' in g.message


def test_board_keeping_other_gains_is_a_failure_naming_them():
    g = GainWrite(NEW, 1.0, 0.5)
    g.on_ack(1.01)
    g.on_readback(OLD, 1.02)
    assert g.done and not g.ok
    assert 'acknowledged SET_PID but holds other gains' in g.message and '(33, 30, 23)' in \
        g.message


def test_error_reply_and_lost_link():
    g = GainWrite(NEW, 1.0, 0.5)
    g.on_refused(1.01)
    assert g.done and not g.ok and 'refused SET_PID' in g.message
    g = GainWrite(NEW, 1.0, 0.5)
    g.on_lost(1.01)
    assert g.done and not g.ok
    g = GainWrite(NEW, 1.0, 0.5)
    g.on_ack(1.01)
    g.on_lost(1.02)
    assert g.done and g.ok and g.reread  # the board took it before the link went


def test_the_wait_follows_the_measured_round_trips():
    t = ReplyTiming()
    assert t.wait(0.5) == 0.5
    for i in range(20):
        t.on_reply(i * 0.1, i * 0.1 + 0.3)  # a link answering in 300 ms
    assert t.wait(0.5) == pytest.approx(0.9)
    assert t.min_rtt == pytest.approx(0.3)


def test_tables_from_gui_values_per_dialect():
    values = {'roll.kp': 4.0, 'roll.ki': 0.03, 'roll.kd': 23, 'pitch.kp': 3.3, 'pitch.ki': 0.03,
              'pitch.kd': 23, 'yaw.kp': 6.8, 'yaw.ki': 0.045, 'yaw.kd': 0, 'level.kp': 9.0,
              'level.ki': 0.01, 'level.kd': 100}
    table, reason = gains.table_with(OLD, values, m.MULTIWII)
    assert reason is None and table.axis('roll') == (40, 30, 23)
    assert table.axis('alt') == (33, 30, 23)  # rows without parameters kept as read
    assert gains.values_of(table, m.MULTIWII)['level.ki'] == pytest.approx(0.01)
    assert gains.reasons({**values, 'roll.kp': 3.33}, m.MULTIWII).startswith('roll.kp')
    bf = m.Pid(((45, 80, 40),) * 5)
    table, reason = gains.table_with(bf, {n: 50 for n in gains.names()}, m.BETAFLIGHT)
    assert reason is None and len(table.gains) == 5 and table.axis('level', m.BETAFLIGHT) == (
        50, 50, 50)


def test_each_dialect_refuses_gains_beyond_its_own_tools_with_the_limit_named():
    assert gains.reasons({'roll.kp': 255}, m.BETAFLIGHT) == (
        "roll.kp: 255 is above the limit: 0…250 (Betaflight's p_roll, PID_GAIN_MAX)")
    assert gains.reasons({'roll.kp': 250, 'level.ki': 100}, m.BETAFLIGHT) is None
    assert 'horizon_level_strength' in gains.reasons({'level.ki': 101}, m.BETAFLIGHT)
    assert gains.reasons({'yaw.kd': 101}, m.MULTIWII) == (
        'yaw.kd: 101 is above the limit: 0…100 (MultiWiiConf: its D box stops at 100)')
    assert gains.reasons({'roll.ki': 0.251}, m.MULTIWII).startswith('roll.ki: 0.251 is above')
    held = OLD.with_axis('yaw', (255, 30, 0))  # more than the GUI sets, held by the board
    values = dict(gains.values_of(held, m.MULTIWII), **{'roll.kp': 4.0})
    table, reason = gains.table_with(held, values, m.MULTIWII)
    assert reason is None and table.axis('yaw') == (255, 30, 0)


def test_rates_in_hundredths_within_the_configurators_ranges():
    values = {f'rates.{n}': v for n, v in rates.DEFAULTS.items()}
    tuning, reason = rates.tuning_with(m.RcTuning(), dict(values, **{'rates.yaw_rate': 0.4}))
    assert reason is None and tuning == m.RcTuning(90, 65, 0, 40, 0, 50, 0)
    assert rates.values_of(tuning)['rates.yaw_rate'] == pytest.approx(0.4)
    assert rates.reasons({'rates.rc_rate': 2.51}).startswith(
        "rates.rc_rate: 2.51 is outside 0…2.5 (MultiWiiConf's RC RATE")
    assert 'divides by zero' in rates.reasons({'rates.thr_mid': 0.0})
    assert 'uint8 wraps' in rates.reasons({'rates.dyn_thr_pid': 1.29})
    held = m.RcTuning(90, 120, 0, 0, 0, 50, 0)  # an expo beyond the GUI's, held by the board
    tuning, reason = rates.tuning_with(held, dict(rates.values_of(held), **{'rates.rc_rate': 1}))
    assert reason is None and tuning.rc_expo8 == 120 and tuning.rc_rate8 == 100


def test_a_settings_write_of_rc_tuning_names_its_messages():
    g = GainWrite(m.RcTuning(100, 0, 0, 0, 0, 50, 0), 1.0, 0.5,
                  names=('SET_RC_TUNING', 'RC_TUNING'))
    g.on_ack(1.01)
    g.on_readback(m.RcTuning(90, 65, 0, 0, 0, 50, 0), 1.02)
    assert g.done and not g.ok and 'acknowledged SET_RC_TUNING but holds other settings' in \
        g.message
    g = GainWrite(m.RcTuning(), 1.0, 0.5, names=('SET_RC_TUNING', 'RC_TUNING'))
    g.tick(1.6)
    assert not g.ok and 'no answer to SET_RC_TUNING or RC_TUNING' in g.message
