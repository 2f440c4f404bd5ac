"""Conformance with real Betaflight: every reply of a Betaflight 4.5.2 SITL capture decoded with
our codec and messages, its units and axes checked against what was fed in each phase.

The capture (``data/betaflight_4.5.2_sitl``, its README) holds the frames exchanged with the
firmware's simulator while known sensor values were fed in: at rest, tilted ±10° in roll and
pitch, turning at 20 °/s in yaw and 10 °/s in roll and pitch, then a SET_PID with its read-back,
a bad checksum and an unknown command. What was fed is given in Betaflight's body frame
(``fed_bf_frame``: x forward, y left, z up; acc in g, gyro in °/s).
"""

import json
import math
from pathlib import Path

import pytest

from bicopter_bridge.gain_write import GainWrite
from bicopter_msp import flags, payloads as m, units
from bicopter_msp.client import READY, BoardClient
from bicopter_msp.codec import FROM_BOARD, TO_BOARD
from bicopter_msp.parser import StreamParser
from bicopter_msp.plan import REPLY_PAYLOAD

DATA = Path(__file__).parent / 'data' / 'betaflight_4.5.2_sitl'
BF = m.BETAFLIGHT
DEG = math.degrees(1.0)


@pytest.fixture(scope='module')
def capture():
    lines = (DATA / 'frames.jsonl').read_text().splitlines()
    frames = []
    for line in lines:
        rec = json.loads(line)
        parsed = StreamParser(max_payload=65535, timeout=None).feed(bytes.fromhex(rec['hex']),
                                                                    0.0)
        frames.append((rec, parsed[0] if parsed else None))
    phases = {p['name']: p for p in json.loads((DATA / 'phases.json').read_text())['phases']}
    return frames, phases


def replies(capture, cmd, phase=None):
    frames, _ = capture
    return [(rec, f) for rec, f in frames if rec['dir'] == 'from_board' and rec['cmd'] == cmd
            and (phase is None or rec['phase'] == phase)]


def the_scale(capture):
    """What the bridge would conclude from the identification replies, as the client does."""
    sent = []
    c = BoardClient(sent.append)
    c.on_connect(0.0)
    c.tick(0.0)
    for cmd in (m.IDENT, m.API_VERSION, m.FC_VARIANT, m.BOARD_INFO):
        [(rec, f)] = replies(capture, cmd, 'identify')
        c.on_frames([f], rec['t'])
    assert c.state == READY and c.dialect == BF
    info = c.info
    return info, units.imu_scale(BF, info.api.version, board_id=info.board.identifier)


def test_every_frame_parses_and_only_the_planted_bad_checksum_fails(capture):
    frames, _ = capture
    bad = [rec for rec, f in frames if f is None]
    assert len(frames) == 1267
    assert [(r['dir'], r['phase']) for r in bad] == [('to_board', 'i_bad_checksum')]
    assert all(f.direction in (TO_BOARD, FROM_BOARD) or f.is_error for _, f in frames if f)


def test_every_reply_decodes_and_has_the_size_of_the_plan_table(capture):
    frames, _ = capture
    sizes = {}
    for rec, f in frames:
        if f is None or rec['dir'] != 'from_board' or f.is_error:
            continue
        sizes.setdefault(f.cmd, set()).add(len(f.payload))
        m.decode(f, BF)  # raises PayloadError on a payload too short for its message
    for cmd, size in REPLY_PAYLOAD[BF].items():
        assert sizes[cmd] == {size}, m.NAMES[cmd]
    assert sizes[m.STATUS] == {24} and sizes[m.ALTITUDE] == {6} and sizes[m.SET_PID] == {0}
    [(_, err)] = replies(capture, 170)
    assert err.is_error and err.payload == b''
    [(_, ident)] = replies(capture, m.IDENT)
    assert ident.is_error  # Betaflight does not implement IDENT


def test_identification_gives_the_simulators_accelerometer_scale(capture):
    info, scale = the_scale(capture)
    assert info.describe() == 'BTFL API 1.46 on SITL'
    assert info.board.target == 'SITL' and info.board.gyro_rate == 8000
    assert info.board.problems == 2  # motor protocol disabled (a fresh SITL configuration)
    [(_, fv)] = replies(capture, m.FC_VERSION)
    assert m.FcVersion.from_payload(fv.payload) == m.FcVersion(4, 5, 2)
    assert (scale.acc_per_g, scale.source, scale.axes) == (256.0, 'board', units.FLU_AXES)
    assert scale.gyro_per_dps == pytest.approx(16.384)


def test_status_carries_the_arming_disable_flags_of_4_5(capture):
    for cmd in (m.STATUS, m.STATUS_EX):
        [(_, f)] = replies(capture, cmd)
        st = m.decode(f, BF)
        bf = st.betaflight()
        assert not st.armed() and st.sensors & 1 and st.sensors & 32  # acc and gyro
        assert bf.arming_flag_count == 26 and bf.cpu_temp == 0
        # no RC frame yet, within the boot grace time, motor protocol off in the simulator
        assert flags.names(bf.arming_disable_flags, 26, (1, 46)) == [
            'RXLOSS', 'BOOTGRACE', 'MOTOR_PROTO']


def _phase_imu(capture, name, scale, last=1.0):
    _, phases = capture
    p = phases[name]
    out = []
    for rec, f in replies(capture, m.RAW_IMU, name):
        if rec['t'] >= p['t_end'] - last:
            out.append(units.imu_to_flu(m.decode(f, BF), scale))
    assert len(out) >= 5
    return p, out


@pytest.mark.parametrize('name', ['a_rest', 'b_roll_p10', 'c_pitch_p10', 'd_yawrate_p20',
                                  'e_rollrate_p10', 'f_pitchrate_p10'])
def test_raw_imu_units_and_axes_match_what_was_fed(capture, name):
    _, scale = the_scale(capture)
    p, samples = _phase_imu(capture, name, scale)
    fed_acc = [g * units.G for g in p['fed_bf_frame']['acc_g']]
    fed_gyro = p['fed_bf_frame']['gyro_dps']
    for acc, gyro in samples:
        # SITL truncates the fed values to its 256-per-g counts; 2 counts of slack
        assert acc == pytest.approx(fed_acc, abs=2 * units.G / 256)
        # SITL writes 16.4 counts per °/s, Betaflight reads 16.384: 0.1 % plus a count
        for w, want in zip(gyro, fed_gyro):
            assert w * DEG == pytest.approx(want, rel=2e-3, abs=1.5 / 16.384)
        assert math.hypot(*acc) == pytest.approx(units.G, abs=0.1)


def test_board_attitude_and_imu_agree_in_flu(capture):
    """The bug this guards: a tilt Betaflight read as pitch +9.9° came out of imu/data_raw as
    roll −9.9°, and a yaw rate of +20 °/s as −327 °/s."""
    _, scale = the_scale(capture)
    for name, axis in (('b_roll_p10', 0), ('c_pitch_p10', 1)):
        _, samples = _phase_imu(capture, name, scale)
        ax, ay, az = samples[-1][0]
        from_acc = (math.atan2(ay, az), math.atan2(-ax, math.hypot(ay, az)))
        [(_, f)] = replies(capture, m.ATTITUDE, name)[-1:]
        att = units.attitude_to_flu(m.decode(f, BF))
        assert att[axis] == pytest.approx(math.radians(10), abs=math.radians(0.3))
        assert att[axis] == pytest.approx(from_acc[axis], abs=math.radians(0.5))
        assert att[1 - axis] == pytest.approx(0.0, abs=math.radians(0.2))
    # yaw: the gyro's z and the heading's change agree (FLU yaw = −heading)
    _, samples = _phase_imu(capture, 'd_yawrate_p20', scale)
    assert samples[-1][1][2] * DEG == pytest.approx(20.0, abs=0.2)
    atts = [(rec['t'], units.attitude_to_flu(m.decode(f, BF))[2])
            for rec, f in replies(capture, m.ATTITUDE, 'd_yawrate_p20')]
    yaw = [atts[0][1]]
    for (_, a0), (_, a1) in zip(atts, atts[1:]):
        yaw.append(yaw[-1] + math.remainder(a1 - a0, 2 * math.pi))
    rate = (yaw[-1] - yaw[0]) / (atts[-1][0] - atts[0][0]) * DEG
    assert rate == pytest.approx(20.0, abs=1.0)


def test_the_old_multiwii_mapping_would_fail_here(capture):
    """The same replies read with MultiWii's axes and a °/s gyro (the bridge before this
    conformance) are far off: the check can fail."""
    wrong = units.ImuScale(2048.0, 1.0, units.MULTIWII_AXES)
    _, samples = _phase_imu(capture, 'b_roll_p10', wrong)
    acc, _ = samples[-1]
    assert abs(math.hypot(*acc) - units.G) > 5.0  # 1.23 m/s² at rest
    _, samples = _phase_imu(capture, 'd_yawrate_p20', wrong)
    assert samples[-1][1][2] * DEG == pytest.approx(-327, abs=1)


def test_set_pid_write_as_the_gain_core_sees_it(capture):
    frames, _ = capture
    h = [(rec, f) for rec, f in frames if rec['phase'] == 'h_set_pid']
    [(r_set, f_set)] = [(r, f) for r, f in h if r['dir'] == 'to_board' and f.cmd == m.SET_PID]
    [(r_ack, f_ack)] = [(r, f) for r, f in h if r['dir'] == 'from_board' and f.cmd == m.SET_PID]
    [(r_back, f_back)] = [(r, f) for r, f in h if r['dir'] == 'from_board' and f.cmd == m.PID
                          and r['t'] > r_set['t']]
    assert m.decode(f_ack, BF) is None and f_ack.payload == b''  # an empty acknowledgement
    table = m.Pid.from_payload(f_set.payload, BF)
    g = GainWrite(table, r_set['t'], 0.5)
    g.on_ack(r_ack['t'])
    g.on_readback(m.Pid.from_payload(f_back.payload, BF), r_back['t'])
    assert g.ok and table.axis('roll', BF)[0] == 50
    assert 35 <= 1e3 * g.ack_latency <= 45  # the capture's 40 ms


def test_reply_pace_of_the_capture(capture):
    """One command per serial task: the back-to-back phase never beats 100 replies/s."""
    burst = replies(capture, m.RAW_IMU, 'g_rate_burst') + replies(capture, m.ATTITUDE,
                                                                  'g_rate_burst')
    t = sorted(rec['t'] for rec, _ in burst)
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert rate < 100.0
    print(f'capture: {rate:.1f} replies/s back to back (README: 29.0)')
