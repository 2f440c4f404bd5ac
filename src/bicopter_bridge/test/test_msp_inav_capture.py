"""An iNav board, as a real iNav 9.1.0 SITL answered: every frame of its capture decoded with our
codec, what identification finds, and why the bridge refuses it at connect instead of reading it
as Betaflight.

The capture (``data/inav_9.1.0_sitl``, its README) holds the frames exchanged with the
simulator on fresh defaults and with no sensor data fed: identification, five rounds of the
telemetry the bridge polls plus iNav's own MSPv2 status and analog, an unknown command and a bad
checksum. What iNav's own source says of the replies (``src/main/fc/fc_msp.c``: MSP_RAW_IMU
writes ``accADCf·512`` and ``gyroRateDps``; MSP2_INAV_STATUS carries the 32-bit arming flags and a
64-bit box mask) is checked against the bytes here where the capture can show it.
"""

import json
from pathlib import Path
import struct

import pytest

from bicopter_msp import payloads as m
from bicopter_msp.client import UNSUPPORTED, BoardClient
from bicopter_msp.codec import FROM_BOARD, TO_BOARD, V2
from bicopter_msp.parser import StreamParser
from bicopter_bridge.session import BridgeSession, Config

DATA = Path(__file__).parent / 'data' / 'inav_9.1.0_sitl'
MSP2_INAV_STATUS = 0x2000
MSP2_INAV_ANALOG = 0x2002


@pytest.fixture(scope='module')
def capture():
    frames = []
    for line in (DATA / 'frames.jsonl').read_text().splitlines():
        rec = json.loads(line)
        parsed = StreamParser(max_payload=65535, timeout=None).feed(bytes.fromhex(rec['hex']),
                                                                    0.0)
        frames.append((rec, parsed[0] if parsed else None))
    return frames


def replies(capture, cmd, phase=None):
    return [(rec, f) for rec, f in capture if rec['dir'] == 'from_board' and rec['cmd'] == cmd
            and (phase is None or rec['phase'] == phase)]


def identify(capture, client):
    """Feed the capture's identification replies to ``client`` in their order."""
    client.on_connect(0.0)
    client.tick(0.0)
    for rec, f in capture:
        if rec['phase'] == 'identify' and rec['dir'] == 'from_board':
            client.on_frames([f], rec['t'])


def test_every_frame_parses_and_only_the_planted_bad_checksum_fails(capture):
    bad = [rec for rec, f in capture if f is None]
    assert len(capture) == 137
    assert [(r['dir'], r['phase'], r['hex']) for r in bad] == [
        ('to_board', 'errors', '244d3c0001fe')]
    assert {f.version for _, f in capture if f} == {1, 2}
    assert all(f.direction in (TO_BOARD, FROM_BOARD) or f.is_error for _, f in capture if f)
    [(_, unknown)] = replies(capture, 199)
    assert unknown.is_error and unknown.payload == b''


def test_identification_finds_inav_9_1_api_2_5(capture):
    one = {cmd: f for cmd in (m.API_VERSION, m.FC_VARIANT, m.FC_VERSION, m.IDENT)
           for _, f in replies(capture, cmd, 'identify')}
    assert m.ApiVersion.from_payload(one[m.API_VERSION].payload).version == (2, 5)
    assert m.FcVariant.from_payload(one[m.FC_VARIANT].payload).identifier == 'INAV'
    assert m.FcVersion.from_payload(one[m.FC_VERSION].payload) == m.FcVersion(9, 1, 0)
    assert one[m.IDENT].is_error  # no MultiWii IDENT either
    [(_, info)] = replies(capture, m.BOARD_INFO)
    assert len(info.payload) == 13 and info.payload[:4] == b'SITL'
    with pytest.raises(m.PayloadError):  # iNav's 13 bytes are not Betaflight's BOARD_INFO
        m.BoardInfo.from_payload(info.payload)


def test_the_bridge_refuses_it_at_connect_in_one_line(capture):
    sent = []
    client = BoardClient(sent.append)
    identify(capture, client)
    assert client.state == UNSUPPORTED
    assert client.info.describe() == 'INAV API 2.5 (unsupported)'
    refusal = client.refusal
    assert "FC_VARIANT 'INAV'" in refusal and 'API 2.5' in refusal
    assert 'MultiWii 2.4' in refusal and 'Betaflight (FC_VARIANT BTFL)' in refusal
    asked = [f.cmd for f in StreamParser().feed(b''.join(sent), 0.0)]
    assert asked == [m.IDENT, m.API_VERSION, m.FC_VARIANT]  # no BOARD_INFO, no poll, no RC
    for t in (0.5, 1.0, 5.0):
        client.tick(t)
    assert sent[3:] == [] and client.state == UNSUPPORTED  # and nothing more, ever

    class Sink:
        def __init__(self):
            self.logs = []

        def log(self, level, text):
            self.logs.append((level, text))

    sink = Sink()
    session = BridgeSession(Config(), sink, StreamParser(), send=lambda data: None)
    identify(capture, session.client)
    for t in (0.2, 0.4, 10.0):
        session.tick(t)
    assert sink.logs == [('warning', refusal)]
    snap = session.snapshot
    assert snap['refusal'] == refusal and not snap['ready'] and snap['state'] == UNSUPPORTED


def test_read_as_betaflight_its_replies_would_be_misread(capture):
    # STATUS is MultiWii's 11 bytes: no arming-disable flags where Betaflight's 4.5 has them
    for rec, f in replies(capture, m.STATUS):
        st = m.Status.from_payload(f.payload, m.BETAFLIGHT)
        assert len(f.payload) == 11 and st.betaflight() is None and st.cycle_time in range(
            500, 530)
    # the PID table the gain parameters mirror is refused: iNav 9 answers only MSP2_PID
    assert [f.is_error for _, f in replies(capture, m.PID)] == [True] * 5
    # no channels: RC is empty (an MSP receiver is not configured on fresh defaults)
    assert {f.payload for _, f in replies(capture, m.RC)} == {b''}
    # RAW_IMU (its source: acc × 512 per g, gyro in °/s) reads all zero, not even gravity: the
    # simulator was fed nothing, so neither the scale nor the axes can be checked against it
    imu = {m.RawImu.from_payload(f.payload).acc + m.RawImu.from_payload(f.payload).gyro
           for _, f in replies(capture, m.RAW_IMU)}
    assert imu == {(0, 0, 0, 0, 0, 0)}


def test_inavs_own_status_carries_its_arming_flags(capture):
    rows = replies(capture, MSP2_INAV_STATUS)
    assert len(rows) == 5 and all(f.version == V2 for _, f in rows)
    for _, f in rows:
        # fc_msp.c: u16 cycle time, u16 I2C errors, u16 sensors, u16 load, u8 profiles,
        # u32 arming flags, the 64-bit box mask, u8 mixer profile: 22 bytes
        cycle, i2c, sensors, load, profiles, arming = struct.unpack_from('<HHHHBI', f.payload)
        assert len(f.payload) == 22 and i2c == 0 and sensors == 0x0087
        # bits 9, 13, 18: calibrating, accelerometer not calibrated, no RC link
        assert arming == 0x00042200
    [(_, analog)] = replies(capture, MSP2_INAV_ANALOG)[:1]
    assert len(analog.payload) == 24 and (analog.payload[0] >> 2) & 3 == 3  # battery absent
