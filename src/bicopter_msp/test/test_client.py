"""The host session core driven frame by frame (no port): identification of both dialects,
transactions, refusals, timeouts, RC keep-alive first and its gaps, sample stamps, parser bound,
nothing of a previous board kept."""

import pytest

from bicopter_msp import payloads as m
from bicopter_msp import units
from bicopter_msp.client import (DISCONNECTED, IDENTIFYING, PID_RETRY, READY,
                                        BoardClient, MspRefused, MspTimeout)
from bicopter_msp.codec import ERROR, FROM_BOARD, encode_v1
from bicopter_msp.parser import StreamParser


class Wire:
    def __init__(self):
        self.out = bytearray()

    def __call__(self, data):
        self.out += data

    def frames(self):
        f = StreamParser().feed(bytes(self.out), 0.0)
        self.out.clear()
        return f


def feed(client, *frames, now=0.0):
    client.on_frames(StreamParser().feed(b''.join(frames), now), now)


def identified(wire, **kw):
    """A MultiWii client through identification: its PID read is sent, not yet answered."""
    c = BoardClient(wire, dialect=m.MULTIWII, **kw)
    c.on_connect(0.0)
    c.tick(0.0)
    feed(c, m.reply(m.Ident()))
    c.tick(0.0)
    return c


def ready(wire, **kw):
    """A MultiWii client identified and holding the board's PID table; the wire emptied."""
    c = identified(wire, **kw)
    feed(c, m.reply(m.Pid(((33, 30, 23),) * 10)))
    wire.frames()
    return c


def test_multiwii_identification_then_pid_read():
    wire = Wire()
    c = BoardClient(wire, rates={m.RAW_IMU: 10})
    c.on_connect(0.0)
    assert c.state == IDENTIFYING
    c.tick(0.0)
    assert [f.cmd for f in wire.frames()] == [m.IDENT, m.API_VERSION, m.FC_VARIANT]
    feed(c, m.reply(m.Ident()), encode_v1(m.API_VERSION, b'', ERROR),
         encode_v1(m.FC_VARIANT, b'', ERROR))
    assert c.state == READY and c.dialect == m.MULTIWII
    c.tick(0.01)
    assert [f.cmd for f in wire.frames()] == [m.PID, m.RAW_IMU]
    assert c.n['error_replies'] == 0  # the refused BF requests of the handshake are expected
    feed(c, m.reply(m.Pid(((33, 30, 23),) * 10)))
    assert c.pid.axis('roll') == (33, 30, 23)


def test_a_lost_pid_reply_is_asked_again_until_the_table_is_read():
    wire = Wire()
    c = identified(wire)
    assert [f.cmd for f in wire.frames()] == [m.IDENT, m.PID]  # the PID reply is lost on the line
    asked = []
    t = 0.0
    while t < 2.5 * PID_RETRY:
        t += 0.02
        c.tick(t)
        if m.PID in [f.cmd for f in wire.frames()]:
            asked.append(t)
    assert len(asked) == 2 and asked[0] >= PID_RETRY, asked
    feed(c, m.reply(m.Pid(((33, 30, 23),) * 10)), now=t)
    assert c.pid.axis('roll') == (33, 30, 23) and c.n['pid_reads'] == 3
    for _ in range(100):
        t += 0.02
        c.tick(t)
        assert m.PID not in [f.cmd for f in wire.frames()]  # the table is known: never again


def test_betaflight_identification_asks_board_info_and_scales_by_it():
    wire = Wire()
    c = BoardClient(wire)
    c.on_connect(0.0)
    c.tick(0.0)
    wire.frames()
    feed(c, encode_v1(m.IDENT, b'', ERROR),
         m.reply(m.ApiVersion(0, 1, 46), m.BETAFLIGHT), m.reply(m.FcVariant('BTFL'),
                                                                 m.BETAFLIGHT))
    assert c.state == IDENTIFYING
    assert [f.cmd for f in wire.frames()] == [m.BOARD_INFO]
    feed(c, m.reply(m.BoardInfo('SITL', target='SITL'), m.BETAFLIGHT))
    assert c.state == READY and c.dialect == m.BETAFLIGHT
    assert c.info.describe() == 'BTFL API 1.46 on SITL'
    scale = units.imu_scale(c.dialect, c.info.api.version, board_id=c.info.board.identifier)
    assert (scale.acc_per_g, scale.source, scale.axes) == (256.0, 'board', units.FLU_AXES)
    assert c.poller.max_in_flight == 2  # Betaflight: one command per 10 ms task


def test_betaflight_without_board_info_assumes_and_says_so():
    c = BoardClient(Wire())
    c.on_connect(0.0)
    c.tick(0.0)
    feed(c, encode_v1(m.IDENT, b'', ERROR), m.reply(m.ApiVersion(0, 1, 46), m.BETAFLIGHT),
         m.reply(m.FcVariant('BTFL'), m.BETAFLIGHT), encode_v1(m.BOARD_INFO, b'', ERROR))
    assert c.state == READY and c.info.board is None
    scale = units.imu_scale(c.dialect, c.info.api.version)
    assert scale.acc_per_g == 2048.0 and scale.source == 'assumed' and '2048' in scale.reason
    assert units.imu_scale(m.BETAFLIGHT, (1, 45)).acc_per_g == 512.0


def test_handshake_is_retried_while_the_board_boots():
    wire = Wire()
    c = BoardClient(wire, handshake_timeout=0.5)
    c.on_connect(0.0)
    c.tick(0.0)
    c.tick(0.3)
    c.tick(0.6)
    assert [f.cmd for f in wire.frames()].count(m.IDENT) == 2


def test_refusal_timeout_and_disconnect():
    wire = Wire()
    c = ready(wire)
    refused = c.transact(150)
    late = c.transact(m.STATUS, timeout=0.1)
    c.tick(1.0)
    feed(c, encode_v1(150, b'', ERROR))
    with pytest.raises(MspRefused):
        refused.result(0)
    c.tick(1.2)
    with pytest.raises(MspTimeout):
        late.result(0)
    pending = c.transact(m.STATUS)
    c.on_disconnect(1.3)
    assert c.state == DISCONNECTED
    with pytest.raises(ConnectionError):
        pending.result(0)
    with pytest.raises(ConnectionError):
        c.transact(m.STATUS).result(0)


def test_rc_keep_alive_rate_and_no_override_when_cleared():
    wire = Wire()
    c = ready(wire, rc_hz=25.0)
    c.set_rc((1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000))
    t = 0.0
    while t < 1.0:
        c.tick(t)
        c.set_rc((1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000))  # same value each pass
        t += 0.001
    rc = [f for f in wire.frames() if f.cmd == m.SET_RAW_RC]
    assert 24 <= len(rc) <= 26
    assert m.SetRawRc.from_payload(rc[0].payload).channels[3] == 1000
    c.set_rc(None)
    c.tick(2.0)
    assert not [f for f in wire.frames() if f.cmd == m.SET_RAW_RC]


def test_late_and_unknown_replies_are_counted():
    wire = Wire()
    c = ready(wire)
    feed(c, m.reply(m.Attitude(1, 2, 3)))  # never asked for
    feed(c, encode_v1(m.SET_PID, b'', FROM_BOARD))  # an ack nobody waits for
    feed(c, encode_v1(m.ATTITUDE, b'\x01', FROM_BOARD))  # too short
    assert c.n['unsolicited'] == 2 and c.n['acks'] == 1 and c.n['decode_errors'] == 1


def test_rc_goes_first_and_its_gaps_are_measured():
    wire = Wire()
    c = ready(wire, rc_hz=25.0, rates={m.RAW_IMU: 100, m.ATTITUDE: 50})
    c.set_rc((1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000))
    c.tick(0.1)
    assert [f.cmd for f in wire.frames()][0] == m.SET_RAW_RC  # before the polls of this pass
    c.tick(0.14)  # 40 ms later: the next keep-alive
    c.tick(0.30)  # a 160 ms stall of the link thread
    rc = [f for f in wire.frames() if f.cmd == m.SET_RAW_RC]
    assert len(rc) == 2
    assert c.rc_gap_max == pytest.approx(0.16)
    assert c.take_rc_gap_window() == pytest.approx(0.16) and c.take_rc_gap_window() == 0.0


def test_polls_are_stamped_from_the_request_time_not_a_burst_arrival():
    wire = Wire()
    c = ready(wire, rates={m.RAW_IMU: 100})
    got = []

    class L:
        def on_message(self, msg, now, stamp):
            got.append((now, stamp))
    c.listener = L()
    # a quick round trip first: the link's shortest round trip is 4 ms
    c.tick(1.000)
    wire.frames()
    feed(c, m.reply(m.RawImu()), now=1.004)
    # then three polls 10 ms apart whose replies an adapter releases together at 1.055
    for t in (1.010, 1.020, 1.030):
        c.tick(t)
    assert [f.cmd for f in wire.frames()].count(m.RAW_IMU) == 3
    feed(c, m.reply(m.RawImu()) * 3, now=1.055)
    stamps = [s for _, s in got[1:]]
    assert stamps == pytest.approx([1.012, 1.022, 1.032])  # request + half the 4 ms round trip
    assert all(now == 1.055 for now, _ in got[1:])


def test_a_new_connection_forgets_the_previous_board():
    wire = Wire()
    c = ready(wire)
    assert c.pid is not None and len(c.pid.gains) == 10
    c.on_disconnect(1.0)
    assert c.pid is None
    c.on_connect(2.0)
    assert c.pid is None and c.info is None and c.timing.min_rtt is None


def test_parser_bound_follows_the_replies_awaited():
    wire = Wire()
    c = ready(wire, rates={m.RAW_IMU: 100, m.ATTITUDE: 50})
    assert c.payload_limit() == 30  # RAW_IMU 18, ATTITUDE 6 planned, PID 30 may come
    c.transact(m.RC)
    c.tick(1.0)
    assert c.payload_limit() == 30
    c.transact(123)  # a command of unknown reply size: the dialect's largest reply
    c.tick(1.01)
    assert c.payload_limit() == m.MAX_REPLY[m.MULTIWII]


def test_an_acknowledged_keep_alive_in_flight_keeps_the_parser_bound_tight():
    """Betaflight's RC acknowledgement is empty: awaiting one must not open the parser to the
    dialect's largest reply."""
    wire = Wire()
    c = BoardClient(wire, rates={m.RAW_IMU: 20, m.STATUS: 4})
    c.on_connect(0.0)
    c.tick(0.0)
    feed(c, encode_v1(m.IDENT, b'', ERROR), m.reply(m.ApiVersion(0, 1, 46), m.BETAFLIGHT),
         m.reply(m.FcVariant('BTFL'), m.BETAFLIGHT))
    feed(c, m.reply(m.BoardInfo('SITL', target='SITL'), m.BETAFLIGHT))
    c.set_rc((1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000))
    c.tick(0.01)
    assert m.SET_RAW_RC in [cmd for cmd, _, _ in c.poller.in_flight]
    assert c.payload_limit() == 24  # STATUS, the largest planned or awaited reply


class Listener:
    def __init__(self):
        self.unsupported = []

    def on_unsupported(self, cmd):
        self.unsupported.append(cmd)


def test_a_poll_answered_only_with_errors_leaves_the_plan_after_three():
    wire = Wire()
    heard = Listener()
    c = ready(wire, rates={m.SERVO: 50, m.RAW_IMU: 50}, listener=heard)
    t = 0.0
    errors = 0
    while t < 2.0:
        t += 0.005
        c.tick(t)
        for f in wire.frames():
            if f.cmd == m.SERVO:
                errors += 1
                feed(c, encode_v1(m.SERVO, b'', ERROR), now=t)
            elif f.cmd == m.RAW_IMU:
                feed(c, m.reply(m.RawImu()), now=t)
    assert errors == 3 and heard.unsupported == [m.SERVO]
    assert c.poller.unsupported == {m.SERVO} and m.SERVO not in c.poller.commands
    c.set_rates({m.SERVO: 50, m.RAW_IMU: 100})  # a new plan keeps it out for this board
    c.tick(t + 0.01)
    assert m.SERVO not in c.poller.commands and m.RAW_IMU in c.poller.commands
    c.on_connect(t)  # another board: asked again
    assert m.SERVO in c.poller.commands and not c.poller.unsupported


def test_an_answer_between_error_replies_starts_the_count_again():
    wire = Wire()
    heard = Listener()
    c = ready(wire, rates={m.SERVO: 50}, listener=heard)
    t = 0.0
    replies = [encode_v1(m.SERVO, b'', ERROR)] * 2 + [m.reply(m.Servo())] + \
        [encode_v1(m.SERVO, b'', ERROR)] * 2
    while replies:
        t += 0.005
        c.tick(t)
        if any(f.cmd == m.SERVO for f in wire.frames()):
            feed(c, replies.pop(0), now=t)
    assert heard.unsupported == [] and m.SERVO in c.poller.commands
