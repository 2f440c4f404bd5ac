"""The loop-health core on synthetic command streams, time passed in."""

import pytest

from bicopter_control.loop_health import ERROR, OK, WARN, HealthPlan, LoopHealth, health_plan

P = 0.0028


def feed(health, t0, seconds, every=1, latency=0.003, saturated=lambda k: False, period=P):
    """Commands for samples k = every, 2·every, … over ``seconds`` from ``t0``: each sent
    ``latency`` s after its stamp. Returns the levels seen after each command, by send time."""
    levels = []
    k0 = round(t0 / period)
    n = round(seconds / period)
    for k in range(k0, k0 + n, every):
        stamp = k * period
        lat = latency(k) if callable(latency) else latency
        health.note(stamp + lat, stamp, saturated(k))
        levels.append((stamp + lat, health.level))
    return levels


def first_time(levels, level):
    return next((t for t, lv in levels if lv >= level), None)


def test_a_healthy_loop_is_in_plan():
    h = LoopHealth()
    levels = feed(h, 0.0, 10.0, latency=lambda k: 0.002 + 0.004 * (k % 50 == 0))
    assert {lv for _, lv in levels} == {OK}
    assert h.message().startswith('in plan: rate 100 % of 357 Hz')
    run = h.run_figures()
    assert run['rate'] == pytest.approx(1.0, abs=0.01)
    assert run['missed'] == 0.0 and run['saturated'] == 0.0
    assert run['latency'] == pytest.approx(0.0061, abs=2e-4)  # 2 % of samples at 6 ms
    assert h.worst == OK and h.seconds == {WARN: 0.0, ERROR: 0.0}


def test_the_degraded_stream_of_issue_24_is_not_ok():
    # beside two busy loops: 111–255 of 357 commands/s, 36–82 % saturated, and the mixer said OK
    h = LoopHealth()
    levels = feed(h, 0.0, 5.0, every=2, latency=0.012, saturated=lambda k: k % 4 == 0)
    assert h.level == WARN and h.worst == WARN
    # out of plan from the start: WARN once every bin of a full second was out, not before
    assert first_time(levels, WARN) - levels[0][0] == pytest.approx(1.0, abs=0.01)
    message = h.message()
    assert 'rate WARN' in message and 'missed WARN' in message and 'saturated WARN' in message
    assert 'latency' not in message.split(';')[0]  # 12 ms: inside the plan's 15 ms
    f = h.figures()
    assert f['rate'] == pytest.approx(0.5, abs=0.01) and f['missed'] == pytest.approx(0.5, 0.02)
    assert f['saturated'] == pytest.approx(0.5, abs=0.01)


def test_past_the_error_limits_for_a_second_is_an_error():
    h = LoopHealth()
    levels = feed(h, 0.0, 3.0, every=5, latency=0.030)  # a fifth of the samples, 30 ms late
    assert first_time(levels, WARN) == first_time(levels, ERROR)
    assert first_time(levels, ERROR) - levels[0][0] == pytest.approx(1.0, abs=0.012)
    assert h.level == ERROR
    assert 'latency ERROR' in h.message() and 'rate ERROR' in h.message()


def test_a_short_excursion_is_no_fault_and_the_level_follows_the_loop_back():
    h = LoopHealth()
    feed(h, 0.0, 2.0)
    levels = feed(h, 2.0, 0.7, every=3)  # 0.7 s at a third of the rate: under the 1 s hold
    assert {lv for _, lv in levels} == {OK}
    levels = feed(h, 2.7, 3.0)
    levels = feed(h, 5.7, 2.0, every=5) + feed(h, 7.7, 3.0)
    assert h.worst == ERROR and h.level == OK
    back = [t for t, lv in levels if lv == OK and t > 7.7]
    assert back and back[0] < 7.7 + 0.25 + 0.25 / 2  # the first bin back in plan clears it
    # from 1 s into the 2-s stretch on, give or take the bins that straddle its ends
    assert 1.0 <= h.seconds[ERROR] <= h.seconds[WARN] <= 1.5


def test_no_command_at_all_is_judged_by_the_clock():
    h = LoopHealth()
    feed(h, 0.0, 1.0)
    changed = [h.update(1.0 + 0.02 * i) for i in range(100)]  # the upstream went silent
    assert h.level == ERROR and sum(changed) == 1  # rate 0 for a second
    assert h.figures()['rate'] == 0.0


def test_lockstep_does_not_judge_latency_and_counts_missed_samples_by_stamp():
    h = LoopHealth(HealthPlan(judge_latency=False))
    levels = feed(h, 0.0, 3.0, latency=5.0)  # the caller's clock is the stamps: any offset
    assert {lv for _, lv in levels} == {OK} and h.figures()['latency'] is None
    for k in range(round(3.0 / P), round(6.0 / P)):
        if k % 12:  # one sample in twelve gets no command
            h.note(k * P + 5.0, k * P)
    assert h.level == WARN and 'missed WARN' in h.message() and 'rate' not in h.sustained
    assert h.run_figures()['missed'] == pytest.approx(0.5 / 12, abs=0.005)


def test_stamps_from_another_stream_are_counted_not_missed():
    h = LoopHealth()
    feed(h, 0.0, 1.0)
    h.note(1.0, 0.5)  # a stamp from before: another publisher, a restarted plant
    assert h.totals['rewound'] == 1
    feed(h, 1.0, 2.0)
    assert h.level == OK and h.run_figures()['missed'] == pytest.approx(0.0, abs=0.001)


def test_the_error_limits_of_missed_samples_are_the_failsafes_margin():
    # a 0.75-s failsafe: missing more than 75 % of a second is, in one block, its trip
    plan = health_plan(P, 0.75)
    assert (plan.error_missed, plan.error_rate) == (0.75, 0.25)
    h = LoopHealth(plan)
    levels = feed(h, 0.0, 3.0, every=3)  # two thirds missed: WARN, not an ERROR
    assert {lv for _, lv in levels[-200:]} == {WARN}
    levels = feed(h, 3.0, 3.0, every=5)  # four fifths missed
    assert h.level == ERROR and 'missed ERROR' in h.message()
    plan = health_plan(P, 2.0)  # longer than the hold: left to the failsafe
    assert (plan.error_missed, plan.error_rate) == (1.0, 0.0)
    assert not health_plan(P, 0.75, judge_latency=False).judge_latency


def test_plan_follows_the_period():
    h = LoopHealth(HealthPlan(period=0.01))
    levels = feed(h, 0.0, 3.0, period=0.01)
    assert {lv for _, lv in levels} == {OK}
    assert 'of 100 Hz' in h.message()
