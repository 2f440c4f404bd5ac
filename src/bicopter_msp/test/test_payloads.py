"""Typed messages of both dialects, units, gains, RC mapping and poll-plan budgets."""

import math

import pytest

from bicopter_msp import gains, payloads as m, units
from bicopter_msp.codec import FROM_BOARD, Frame, V1
from bicopter_msp.plan import PLANS, Poller, budget
from bicopter_msp.rc import RcMapper, check_order

SAMPLES = [
    m.Ident(240, 4, 0, 4), m.ApiVersion(0, 1, 46), m.FcVariant('BTFL'),
    m.Status(2800, 1, 1, 3, 0), m.RawImu((1, -2, 512), (3, -4, 5), (0, 0, 0)),
    m.Servo((1500,) * 8), m.Motor((1150, 1200) + (1000,) * 6), m.Rc((1500,) * 8),
    m.Attitude(-12, 34, 270), m.Altitude(-150, 12),
    m.Pid(tuple((i, i + 1, i + 2) for i in range(10))), m.SetRawRc((1500,) * 8),
    m.SetMotor((1000,) * 8), m.EepromWrite(),
]


@pytest.mark.parametrize('msg', SAMPLES, ids=lambda x: type(x).__name__)
def test_roundtrip_multiwii(msg):
    assert type(msg).from_payload(msg.to_payload(m.MULTIWII), m.MULTIWII) == msg


def test_raw_imu_payload_by_hand():
    # little-endian i16: 1 → 01 00, -2 → fe ff, 512 → 00 02
    assert m.RawImu((1, -2, 512), (0, 0, 0), (0, 0, 0)).to_payload()[:6] == bytes.fromhex(
        '0100feff0002')


def test_analog_dialects():
    mw = m.Analog(111, 5, 0, 250)
    assert len(mw.to_payload(m.MULTIWII)) == 7
    assert units.battery_volts(m.Analog.from_payload(mw.to_payload()), m.MULTIWII) == \
        pytest.approx(11.1)
    bf = m.Analog(111, 320, 0, -150, 1112)
    back = m.Analog.from_payload(bf.to_payload(m.BETAFLIGHT), m.BETAFLIGHT)
    assert back == bf
    assert units.battery_volts(back, m.BETAFLIGHT) == pytest.approx(11.12)
    assert units.battery_amps(back) == pytest.approx(-1.5)


def test_pid_rows_per_dialect():
    mw = m.Pid.from_payload(bytes(range(30)), m.MULTIWII)
    assert len(mw.gains) == 10 and mw.axis('level') == (21, 22, 23)
    bf = m.Pid.from_payload(bytes(range(15)), m.BETAFLIGHT)
    assert len(bf.gains) == 5 and bf.axis('level', m.BETAFLIGHT) == (9, 10, 11)
    assert mw.with_axis('roll', (40, 30, 23)).axis('roll') == (40, 30, 23)


def test_short_payload_raises_payload_error():
    with pytest.raises(m.PayloadError):
        m.RawImu.from_payload(b'\x00' * 17)
    with pytest.raises(m.PayloadError):
        m.decode(Frame(V1, FROM_BOARD, m.ATTITUDE, b'\x00'))


def test_decode_treats_set_replies_as_acks():
    assert m.decode(Frame(V1, FROM_BOARD, m.SET_PID, b'')) is None
    assert m.decode(Frame(V1, FROM_BOARD, m.ATTITUDE, bytes(6))) == m.Attitude(0, 0, 0)


def test_imu_scale_by_dialect_version_and_board():
    mw = units.imu_scale(m.MULTIWII)
    assert (mw.acc_per_g, mw.gyro_per_dps, mw.axes) == (512.0, 4.1, units.MULTIWII_AXES)
    assert units.imu_scale(m.BETAFLIGHT, (1, 45)).acc_per_g == 512.0
    bf = units.imu_scale(m.BETAFLIGHT, (1, 46))
    assert (bf.acc_per_g, bf.source, bf.axes) == (2048.0, 'assumed', units.FLU_AXES)
    assert units.imu_scale(m.BETAFLIGHT, (1, 46), board_id='SITL').acc_per_g == 256.0
    user = units.imu_scale(m.BETAFLIGHT, (1, 46), acc_per_g=4096, board_id='SITL')
    assert (user.acc_per_g, user.source) == (4096, 'parameter')
    assert units.imu_scale(m.BETAFLIGHT).gyro_per_dps == pytest.approx(16.384)  # raw counts


def test_betaflight_axes_are_the_identity_and_invert():
    scale = units.imu_scale(m.BETAFLIGHT, (1, 46))
    f, w = units.imu_to_flu(m.RawImu((100, -200, 2048), (164, -328, 16)), scale)
    assert f == pytest.approx((100 / 2048 * units.G, -200 / 2048 * units.G, units.G))
    assert w == pytest.approx(tuple(math.radians(v / 16.384) for v in (164, -328, 16)))
    assert units.flu_to_imu(f, w, scale) == ((100, -200, 2048), (164, -328, 16))


def test_rest_check_names_the_likely_scale():
    scale = units.imu_scale(m.BETAFLIGHT, (1, 46))
    check = units.AccRestCheck(window=10)
    assert check.verdict(scale)[0] is None
    for _ in range(10):  # a 256-per-g board read as 2048: 1.23 m/s² at rest
        check.add((0.0, 0.0, 256 / 2048 * units.G), (0.0, 0.0, 0.0), armed=False)
    ok, text = check.verdict(scale)
    assert ok is False and '1.23 m/s²' in text and '256 per g' in text
    check.reset()
    for _ in range(10):
        check.add((0.0, 0.0, 30.0), (0.0, 0.0, 0.0), armed=True)  # armed: not at rest
        check.add((0.0, 0.0, 30.0), (0.0, 0.0, 1.0), armed=False)  # turning: not at rest
    assert check.verdict(scale)[0] is None
    for _ in range(10):
        check.add((0.1, 0.0, 9.8), (0.0, 0.01, 0.0), armed=False)
    assert check.verdict(scale)[0] is True


def test_betaflight_status_fields_and_flag_names():
    from bicopter_msp import flags
    bf = m.BetaflightStatus(123, 26, (1 << 2) | (1 << 12) | (1 << 25), 1, 41)
    st = m.Status.betaflight_reply(312, 33, 1, bf)
    payload = st.to_payload(m.BETAFLIGHT)
    assert len(payload) == 24
    back = m.Status.from_payload(payload, m.BETAFLIGHT)
    assert back.armed() and back.betaflight() == bf
    assert flags.names(bf.arming_disable_flags, 26, (1, 46)) == ['RXLOSS', 'CALIB', 'ARMSWITCH']
    assert flags.names(1 << 3, 26, (1, 45)) == ['BADRX']
    assert flags.names(1 << 28, 29) == ['ARM_SWITCH']
    assert flags.names(1 << 29 | 1 << 26, 30) == ['FLAG26', 'ARMSWITCH']
    assert m.Status(2800, 0, 1, 1, 0).betaflight() is None  # MultiWii's 11 bytes


def test_board_info_layout():
    info = m.BoardInfo('VBRD', target='BICOPTER_VIRTUAL', gyro_rate=357, problems=2)
    back = m.BoardInfo.from_payload(info.to_payload())
    assert back == info
    with pytest.raises(m.PayloadError):
        m.BoardInfo.from_payload(info.to_payload()[:12])


def test_attitude_to_flu():
    r, p, y = units.attitude_to_flu(m.Attitude(100, -50, 90))
    assert (r, p, y) == pytest.approx((math.radians(10), math.radians(-5), math.radians(-90)))


def test_gains_gui_units():
    assert gains.to_board(3.3, 'kp', m.MULTIWII) == (33, None)
    assert gains.to_board(0.03, 'ki', m.MULTIWII) == (30, None)
    assert gains.to_board(23, 'kd', m.MULTIWII) == (23, None)
    n, reason = gains.to_board(3.33, 'kp', m.MULTIWII)
    assert n is None and 'step' in reason
    n, reason = gains.to_board(30.0, 'kp', m.MULTIWII)
    assert n is None and 'range' in reason
    assert gains.to_board(45, 'kp', m.BETAFLIGHT) == (45, None)
    assert gains.from_board(68, 'kp', m.MULTIWII) == pytest.approx(6.8)


def test_rc_mapping():
    mw = RcMapper(m.MULTIWII)
    # 10° roll at 0.2°/µs → +50 µs; MultiWii order roll, pitch, yaw, throttle
    assert mw.setpoint(math.radians(10), 0.0, 1400) == (1550, 1500, 1500, 1400, 1000, 1000,
                                                        1000, 1000)
    bf = RcMapper(m.BETAFLIGHT)
    assert bf.setpoint(0.0, 0.0, 1400)[:4] == (1500, 1500, 1400, 1500)
    assert mw.arm_sticks()[:4] == (1500, 1500, 2000, 1000)
    assert check_order('AERT1234') is None and check_order('AAAT1234')
    assert mw.setpoint(10.0, 0.0, 5000)[:4] == (2000, 1500, 1500, 2000)  # pulses clamped


def test_budget_of_the_default_plan_by_hand():
    # replies: RAW_IMU 24 B ×100, ATTITUDE 12×50, MOTOR 22×20, SERVO 22×20, ANALOG 13×5,
    # STATUS 17×5 = 2400+600+440+440+65+85 = 4030 B/s; requests 6 B × 200/s = 1200 B/s,
    # SET_RAW_RC 22 B × 25/s = 550 B/s
    b = budget(PLANS[m.MULTIWII]['default'], m.MULTIWII, 115200, rc_hz=25)
    assert b['down'] == pytest.approx(4030)
    assert b['up'] == pytest.approx(1750)
    assert b['capacity'] == pytest.approx(11520)
    assert b['frames'] == pytest.approx(225)


def test_betaflight_default_plan_fits_its_pace_with_margin():
    b = budget(PLANS[m.BETAFLIGHT]['default'], m.BETAFLIGHT, 115200, rc_hz=25)
    assert b['frames'] == pytest.approx(60) and b['frame_load'] <= 0.6
    # STATUS is 24 bytes on 4.5, ALTITUDE 6, and every RC frame is acknowledged (6 bytes down)
    assert budget({'status': 1}, m.BETAFLIGHT)['down'] == 30
    assert budget({'altitude': 1}, m.BETAFLIGHT)['down'] == 12
    assert budget({}, m.BETAFLIGHT, rc_hz=10)['down'] == 60


def test_poller_spreads_requests_and_counts_timeouts():
    p = Poller({m.RAW_IMU: 100, m.ATTITUDE: 10}, max_in_flight=1, reply_timeout=0.05)
    sent = []
    t = 0.0
    while t < 1.0:
        p.expire(t)
        for c in p.take(t):
            sent.append(c)
            p.on_reply(c)
        t += 0.001
    assert 95 <= sent.count(m.RAW_IMU) <= 101
    assert 9 <= sent.count(m.ATTITUDE) <= 11
    assert p.take(2.0) and p.take(2.0) == []  # window of one
    p.expire(2.1)
    assert sum(p.timeouts.values()) == 1


def test_plans_that_do_not_fit_the_link_are_refused():
    from bicopter_msp.plan import plan_refusal
    for dialect, plans in PLANS.items():
        for rates in plans.values():
            assert plan_refusal(rates, dialect, 115200, rc_hz=25) is None
    mw = m.MULTIWII
    assert 'B/s' in plan_refusal({'raw_imu': 450}, mw, 115200, rc_hz=25)  # 10 800 B/s > 90 %
    assert 'frames/s' in plan_refusal({'raw_imu': 300, 'attitude': 50}, mw, 115200, rc_hz=25)
    assert plan_refusal({'raw_imu': 100}, mw, 9600) is not None  # 2400 B/s > 960 B/s
    # MultiWii's default plan is far beyond Betaflight's one command per 10 ms task
    reason = plan_refusal(PLANS[mw]['default'], m.BETAFLIGHT, 115200, rc_hz=25)
    assert '225 frames/s' in reason and '10 ms' in reason
