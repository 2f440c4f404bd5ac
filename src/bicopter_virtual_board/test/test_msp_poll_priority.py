"""The poll plan's priority order with explicit time (issue 24 item 6): the RC keep-alive, then
RAW_IMU, then STATUS, then the rest, when the link cannot carry the whole plan.

Against Betaflight 4.5.2 SITL on a loaded host the bridge served whatever had been due longest:
RAW_IMU fell to 1–3 of its 20 Hz while attitude, motors and status kept their plan, and RC frames
queued behind polls reached the board 103–151 ms apart (RXLOSS). The simulated board here is the
virtual board's Betaflight personality with its serial task slowed down (one command per 20 or
40 ms instead of 10), driven step by step with the session core: no ports, no threads.
"""

from bicopter_msp import payloads as m
from bicopter_msp.client import READY, BoardClient
from bicopter_msp.parser import StreamParser
from bicopter_msp.plan import PLANS, POLLABLE, Poller
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_virtual_board.board_firmware import LOOP_TIME_US, MultiWiiFirmware
from bicopter_virtual_board.board_msp import BetaflightResponder

RC = (1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000)  # AETR, throttle low, AUX low


def test_raw_imu_then_status_go_before_items_due_longer():
    p = Poller({m.ATTITUDE: 5, m.MOTOR: 3, m.STATUS: 4, m.RAW_IMU: 20}, max_in_flight=1,
               reply_timeout=1.0)
    order = []
    for t in (0.0, 0.01, 0.02, 0.03):
        (cmd,) = p.take(t)
        order.append(cmd)
        p.on_reply(cmd)
    # all four were due at 0; RAW_IMU is due again at 0.05, so the others get their turn
    assert order[:2] == [m.RAW_IMU, m.STATUS] and set(order[2:]) == {m.ATTITUDE, m.MOTOR}
    p.take(0.2)  # ATTITUDE due since 0.2, RAW_IMU since 0.05: RAW_IMU
    assert p.in_flight[-1][0] == m.RAW_IMU


def test_an_acknowledged_keep_alive_holds_a_slot_and_one_is_kept_for_it():
    p = Poller({m.RAW_IMU: 20, m.ATTITUDE: 5}, max_in_flight=2, reply_timeout=0.25, rc_hz=25,
               rc_acked=True)
    assert p.take(0.0, rc_on=True) == [m.RAW_IMU]  # one of the two slots is the keep-alive's
    assert p.take_rc(0.0)
    assert p.take(0.001, rc_on=True) == []  # RC and RAW_IMU await replies
    assert p.on_reply(m.SET_RAW_RC) == 0.0
    assert p.take(0.002, rc_on=True) == []  # RAW_IMU still out: the kept slot stays free
    p.on_reply(m.RAW_IMU)
    assert p.take(0.003, rc_on=True) == [m.ATTITUDE]
    assert p.take(0.004) == []  # without RC both slots are polls': RAW_IMU is not due yet
    unacked = Poller({}, rc_hz=25, rc_acked=False)
    assert unacked.take_rc(0.0) and unacked.in_flight == []  # MultiWii: no acknowledgement


def test_a_keep_alive_waits_for_the_previous_acknowledgement_up_to_one_period():
    p = Poller({}, reply_timeout=0.25, rc_hz=25, rc_acked=True)
    assert p.take_rc(0.0)
    assert p.rc_due(0.04) and not p.take_rc(0.04)  # the first is still queued at the board
    p.on_reply(m.SET_RAW_RC)
    assert p.take_rc(0.05)  # acknowledged: the next goes at once
    assert not p.take_rc(0.09) and p.take_rc(0.13)  # an acknowledgement lost: one period late


def run_slow_board(task_ms, seconds=10.0, warmup=2.0):
    """The bridge's session core polling Betaflight's default plan (RC at 25 Hz) from a board
    that handles one command per ``task_ms``; every 1 ms a link pass, every 2.8 ms a board loop,
    bytes delivered at once. Returns (replies/s by message after ``warmup``, the board's RC
    counters over the same time, the board's queue at the end)."""
    fw = MultiWiiFirmware(SimulatedBicopter(seed=1), arm_aux=1)
    board = BetaflightResponder(fw)
    board.SERIAL_TASK_US = int(task_ms * 1000)
    wire = bytearray()
    got = {}

    class Count:
        def on_message(self, msg, now, stamp):
            if now >= warmup:
                got[type(msg)] = got.get(type(msg), 0) + 1

    rates = {POLLABLE[k]: hz for k, hz in PLANS[m.BETAFLIGHT]['default'].items()}
    client = BoardClient(wire.extend, rates=rates, rc_hz=25.0, listener=Count())
    host = StreamParser()
    client.on_connect(0.0)
    rx = None
    next_loop = 0.0
    for ms in range(int(seconds * 1000)):
        t = ms / 1000.0
        client.tick(t)
        if client.state == READY and client.rc is None:
            client.set_rc(RC)
        if wire:
            board.receive(bytes(wire), t)
            wire.clear()
        while next_loop <= t:
            fw.step()
            out = board.service()
            if out:
                client.on_frames(host.feed(out, t), t)
            next_loop += LOOP_TIME_US * 1e-6
        if rx is None and t >= warmup:
            board.n['rc_gap_max_ms'] = 0.0
            rx = board.n['rx_losses']
    span = seconds - warmup
    return ({k: v / span for k, v in got.items()},
            {'gap_ms': board.n['rc_gap_max_ms'], 'rx_losses': board.n['rx_losses'] - rx},
            board.backlog)


def test_a_board_at_half_its_pace_still_gets_raw_imu_and_status_at_plan():
    """50 commands/s for a plan of 60 (35 polls + 25 RC): RAW_IMU and STATUS keep their plan,
    attitude, motors, servos and battery take what is left."""
    hz, rc, backlog = run_slow_board(20)
    plan = PLANS[m.BETAFLIGHT]['default']
    assert hz.get(m.RawImu, 0) >= 0.9 * plan['raw_imu'], hz
    assert hz.get(m.Status, 0) >= 0.9 * plan['status'], hz
    assert rc['gap_ms'] < 100 and rc['rx_losses'] == 0, rc
    assert backlog <= 2


def test_a_board_slower_than_the_plan_keeps_the_rc_within_its_lapse():
    """25 commands/s, the keep-alive's own rate: RC reaches the board less than 100 ms apart
    (Betaflight's RXLOSS) and its queue stays short instead of growing with stale frames."""
    hz, rc, backlog = run_slow_board(40)
    assert rc['gap_ms'] < 100 and rc['rx_losses'] == 0, rc
    assert backlog <= 2, f'{backlog} commands queued at the board'
