"""The host session core driven frame by frame (no port): identification of both dialects,
transactions, refusals, timeouts, RC keep-alive."""

import pytest

from bicopter_bridge.msp import messages as m
from bicopter_bridge.msp.client import (DISCONNECTED, IDENTIFYING, READY, BoardClient,
                                        MspRefused, MspTimeout)
from bicopter_bridge.msp.codec import ERROR, FROM_BOARD, encode_v1
from bicopter_bridge.msp.parser import StreamParser
from bicopter_bridge.msp import units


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


def test_betaflight_identification_and_acc_scale():
    wire = Wire()
    c = BoardClient(wire)
    c.on_connect(0.0)
    c.tick(0.0)
    feed(c, encode_v1(m.IDENT, b'', ERROR),
         m.reply(m.ApiVersion(0, 1, 46), m.BETAFLIGHT), m.reply(m.FcVariant('BTFL'),
                                                                 m.BETAFLIGHT))
    assert c.state == READY and c.dialect == m.BETAFLIGHT
    assert c.info.describe() == 'BTFL API 1.46'
    assert units.imu_scale(c.dialect, c.info.api.version).acc_per_g == 2048.0


def test_handshake_is_retried_while_the_board_boots():
    wire = Wire()
    c = BoardClient(wire, handshake_timeout=0.5)
    c.on_connect(0.0)
    c.tick(0.0)
    c.tick(0.3)
    c.tick(0.6)
    assert [f.cmd for f in wire.frames()].count(m.IDENT) == 2


def ready(wire, **kw):
    c = BoardClient(wire, dialect=m.MULTIWII, **kw)
    c.on_connect(0.0)
    c.tick(0.0)
    feed(c, m.reply(m.Ident()))
    c.tick(0.0)
    feed(c, m.reply(m.Pid(((33, 30, 23),) * 10)))
    wire.frames()
    return c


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
