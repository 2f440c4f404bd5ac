"""The virtual board's firmware loop and its MSP answers, in process (no ports, no ROS)."""

import math

import pytest

from bicopter_estimation.multiwii import si_to_driver
from bicopter_msp import payloads as m, units
from bicopter_msp.codec import encode_v1
from bicopter_msp.parser import StreamParser
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_virtual_board.board_firmware import MultiWiiFirmware
from bicopter_virtual_board.board_msp import MspResponder

ARM = (1500, 1500, 2000, 1000, 1000, 1000, 1000, 1000)
DISARM = (1500, 1500, 1000, 1000, 1000, 1000, 1000, 1000)


def board(**kw):
    return MultiWiiFirmware(SimulatedBicopter(mode='testbed', seed=1), **kw)


def run(fw, loops, rc=None):
    for i in range(loops):
        if rc is not None and i % 7 == 0:  # refresh every 19.6 ms, like a 50 Hz sender
            fw.set_raw_rc(rc)
        fw.step()


def ask(responder, data):
    responder.receive(data, 0.0)
    out = b''
    while responder.backlog:
        out += responder.service()
    return StreamParser().feed(out, 0.0)


def test_stick_arming_waits_for_gyro_calibration_then_arms_and_disarms():
    fw = board()
    run(fw, 200, ARM)  # 0.56 s, still calibrating the gyro (512 loops)
    assert not fw.armed and fw.arm_refusals >= 1
    run(fw, 400)
    run(fw, 250, ARM)
    assert fw.armed
    assert fw.motor[0] >= 1150 and fw.motor[1] >= 1150  # MINTHROTTLE while armed
    run(fw, 250, DISARM)
    assert not fw.armed and fw.motor[:2] == [1000, 1000]


def test_rc_override_lapses_without_refresh():
    fw = board()
    fw.set_raw_rc((1600, 1500, 1500, 1300, 1000, 1000, 1000, 1000))
    run(fw, 8)  # one RC cycle
    assert fw.rc_data[0] == 1600
    run(fw, 8 * 7)  # MultiWii counts rcSerialCount 50 down by 8 per RC cycle (8 loops): ~0.16 s
    assert fw.rc_data[0] == 1500 and fw.rc_data[3] == 1000


def test_msp_answers_like_multiwii():
    fw = board()
    run(fw, 10)
    r = MspResponder(fw)
    frames = ask(r, m.request(m.IDENT) + m.request(m.API_VERSION) + m.request(m.PID))
    assert m.Ident.from_payload(frames[0].payload) == m.Ident(240, 4, 0, 0)
    assert frames[1].is_error and frames[1].cmd == m.API_VERSION
    assert m.Pid.from_payload(frames[2].payload).axis('roll') == (33, 30, 23)
    # SET_PID is acknowledged (empty reply) and read back
    table = m.Pid.from_payload(frames[2].payload).with_axis('roll', (40, 30, 23))
    frames = ask(r, m.command(m.SetPid(table.gains)) + m.request(m.PID))
    assert frames[0].cmd == m.SET_PID and frames[0].payload == b''
    assert m.Pid.from_payload(frames[1].payload).axis('roll') == (40, 30, 23)
    assert fw.pids['roll'].gains.p8 == 40
    # SET_RAW_RC has no reply; SET_MOTOR is unknown without DYNBALANCE
    frames = ask(r, m.command(m.SetRawRc(ARM)) + m.command(m.SetMotor((1200,) * 8)))
    assert len(frames) == 1 and frames[0].is_error and frames[0].cmd == m.SET_MOTOR


def test_one_frame_per_loop_and_bad_frames_dropped_silently():
    r = MspResponder(board())
    bad = bytearray(m.request(m.STATUS))
    bad[-1] ^= 0xFF
    r.receive(bytes(bad) + m.request(m.STATUS) * 3 + encode_v1(m.RC, bytes(65)), 0.0)
    assert r.backlog == 3  # the bad checksum and the 65-byte payload are gone
    assert StreamParser().feed(r.service(), 0.0)[0].cmd == m.STATUS
    assert r.backlog == 2


def test_dynbalance_build_takes_set_motor(tmp_path):
    fw = board(dynbalance=True, eeprom=tmp_path / 'eeprom.json')
    r = MspResponder(fw)
    frames = ask(r, m.command(m.SetMotor((1300, 1250) + (1000,) * 6)) +
                 m.command(m.EepromWrite()))
    assert [f.payload for f in frames] == [b'', b'']
    run(fw, 3)
    assert fw.pwm()[:2] == (1300, 1250)
    assert (tmp_path / 'eeprom.json').exists()


def test_eeprom_keeps_gains_across_restart(tmp_path):
    path = tmp_path / 'eeprom.json'
    fw = board(eeprom=path)
    fw.set_pid([[50, 30, 23]] + [list(r) for r in fw.pid[1:]])
    fw.eeprom_write()
    assert board(eeprom=path).pid[0] == [50, 30, 23]
    path.write_text('not json')
    assert board(eeprom=path).pid[0] == [33, 30, 23]


def test_closed_loop_levels_the_testbed_after_a_disturbance():
    fw = MultiWiiFirmware(SimulatedBicopter(mode='testbed', seed=2, initial={'rpy': (0.2, 0, 0)}))
    run(fw, 600)
    run(fw, 250, ARM)
    assert fw.armed
    run(fw, 1500, (1500, 1500, 1500, 1600, 1000, 1000, 1000, 1000))
    roll = fw.sample.rpy[0]
    assert abs(roll) < 0.2 * 0.5, f'roll {roll:.3f} rad did not come back towards level'
    assert fw.angle[0] == pytest.approx(roll * 1800 / 3.14159, abs=40)


def test_board_attitude_through_the_bridge_units_matches_the_plant():
    """Sign chain: plant truth → MPU6050 → MultiWii estimator → ATTITUDE → FLU radians."""
    import math
    fw = MultiWiiFirmware(SimulatedBicopter(mode='testbed', seed=3,
                                            initial={'rpy': (0.15, -0.1, 0.0)}))
    run(fw, 4000)  # 11 s: the gravity filter's 2.9 s time constant has settled
    roll, pitch, _ = units.attitude_to_flu(m.Attitude(*fw.angle))
    true_roll, true_pitch, _ = fw.sample.rpy
    assert abs(true_roll) > math.radians(3) and abs(true_pitch) > math.radians(3)
    assert roll == pytest.approx(true_roll, abs=math.radians(1.5))
    assert pitch == pytest.approx(true_pitch, abs=math.radians(1.5))


# --- MultiWii.cpp's RC block, annexCode and computeIMU ----------------------------------------

def test_rc_block_runs_every_8_loops():
    """``(int16_t)(t − rcTime) > 0`` then ``rcTime = t + 20000``: at 2 800 µs per loop the RC
    block runs in loops 0, 8, 16, … (22.4 ms apart), not every 20 ms."""
    fw = board()
    seen = []
    for i in range(40):
        fw.set_raw_rc((1000 + 10 * i, 1500, 1500, 1000, 1000, 1000, 1000, 1000))
        fw.step()
        if fw.rc_data[0] == 1000 + 10 * i:
            seen.append(i)
    assert seen == [0, 8, 16, 24, 32]


def test_throttle_curve_and_yaw_command_follow_annexcode():
    """rcCommand[THROTTLE] interpolates lookupThrottleRC (11 points, 1150…1850 µs) on a 0…2559
    scale with /256: 1109 → 9·2559/900 = 25 → 1150 + 25·70/256 = 1156 (a linear map: 1157);
    2000 → 2559 → 1780 + 255·70/256 = 1849. rcCommand[YAW] = ±min(|yaw − 1500|, 500)."""
    fw = board()
    for rc, want in (((1500, 1500, 2100, 1109), (0, 0, 500, 1156)),
                     ((1500, 1500, 950, 2000), (0, 0, -500, 1849)),
                     ((1500, 1500, 1400, 1100), (0, 0, -100, 1150))):
        fw.set_raw_rc(rc + (1000, 1000, 1000, 1000))
        run(fw, 8)
        assert tuple(fw.rc_command) == want


def _read(fw):
    """The gyro read of the last sample, as GYRO_Common leaves it (calibration done, no glitch
    limit reached)."""
    _, (gx, gy, gz) = fw._driver_units(fw.sample)
    return [g - z for g, z in zip((gx, gy, gz), fw.gyro_zero)]


def test_pid_gets_computeimu_average_and_estimator_the_previous_read():
    """computeIMU: the PID reads gyroData = (r1 + r2 + prev) / 3 with prev = (r1 + r2) >> 1 of
    the last loop; getEstimatedAttitude reads gyroADC, the previous loop's read. The simulator
    has one reading per loop (r1 = r2 = r), so gyroData = (2·rₖ + rₖ₋₁) / 3 in C arithmetic."""
    from bicopter_estimation.multiwii import MultiWiiIMU
    fw = MultiWiiFirmware(SimulatedBicopter(mode='testbed', seed=4,
                                            initial={'rpy': (0.3, -0.2, 0.0)}))
    run(fw, 300)  # gyro calibrated (512 reads, two per loop)
    imu = MultiWiiIMU()
    imu.lpf_acc, imu.est_g, imu.est_m = (list(v) for v in (fw.imu.lpf_acc, fw.imu.est_g,
                                                           fw.imu.est_m))
    prev = _read(fw)
    averaged = 0
    for _ in range(200):
        fw.set_raw_rc((1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000))
        fw.step()
        r = _read(fw)
        want = [int((2 * a + b) / 3) for a, b in zip(r, prev)]  # |values| ≪ 2⁵³: exact
        assert fw.gyro_data == want
        averaged += want != r
        acc, _ = fw._driver_units(fw.sample)
        assert imu.update(acc, prev, 2800) == fw.angle
        prev = r
    assert averaged > 50  # the average differs from the last read most of the time

# --- the Betaflight personality --------------------------------------------------------------

BF_IDLE = (1500, 1500, 1000, 1500, 1000, 1000, 1000, 1000)  # AETR, throttle low, AUX1 low
BF_ARM = (1500, 1500, 1000, 1500, 1900, 1000, 1000, 1000)  # AUX1 high


def bf_board(arm_aux=1, acc_1g=2048, **kw):
    from bicopter_virtual_board.board_msp import BetaflightResponder
    return BetaflightResponder(board(arm_aux=arm_aux, **kw), acc_1g)


def bf_run(r, loops, rc=None, every=9, ask=b''):
    """``loops`` firmware loops, an RC frame every ``every`` loops (25 ms), ``ask`` sent once;
    the frames answered."""
    r.receive(ask, 0.0)
    out = b''
    for i in range(loops):
        if rc is not None and i % every == 0:
            r.receive(m.command(m.SetRawRc(rc)), 0.0)
        r.fw.step()
        out += r.service()
    return StreamParser().feed(out, 0.0)


def bf_status(r):
    [f] = [f for f in bf_run(r, 4, ask=m.request(m.STATUS)) if f.cmd == m.STATUS]
    st = m.Status.from_payload(f.payload, m.BETAFLIGHT)
    from bicopter_msp import flags
    bf = st.betaflight()
    return st.armed(), flags.names(bf.arming_disable_flags, bf.arming_flag_count, (1, 46))


def test_betaflight_answers_one_command_per_10ms_task():
    r = bf_board()
    frames = bf_run(r, 36, ask=m.request(m.STATUS) * 12)  # 36 loops × 2.8 ms = 100.8 ms
    assert len(frames) == 11  # tasks at 0, 10, …, 100 ms
    assert all(len(f.payload) == 24 for f in frames)


def test_betaflight_raw_imu_native_units_and_body_axes():
    import math
    from bicopter_virtual_board.board_msp import BetaflightResponder
    r = BetaflightResponder(MultiWiiFirmware(SimulatedBicopter(
        mode='testbed', seed=1, initial={'rpy': (0.2, 0.0, 0.0)}), arm_aux=1), 2048)
    bf_run(r, 700)  # the low-passed accelerometer settles
    [f] = [f for f in bf_run(r, 4, ask=m.request(m.RAW_IMU)) if f.cmd == m.RAW_IMU]
    raw = m.RawImu.from_payload(f.payload)
    assert raw.acc[2] == pytest.approx(2048 * math.cos(r.fw.sample.rpy[0]), abs=80)
    assert raw.acc[1] > 200  # right side down: gravity's reaction along +y (left) in FLU
    mw_acc, _ = units.imu_to_flu(m.RawImu(tuple(r.fw.acc_smooth), tuple(r.fw.gyro_data)),
                                 units.imu_scale(m.MULTIWII))
    bf_acc, _ = units.imu_to_flu(raw, units.imu_scale(m.BETAFLIGHT, (1, 46)))
    assert bf_acc == pytest.approx(mw_acc, abs=0.05)
    sitl = bf_board(acc_1g=256)
    bf_run(sitl, 300)
    [f] = [f for f in bf_run(sitl, 4, ask=m.request(m.RAW_IMU)) if f.cmd == m.RAW_IMU]
    assert m.RawImu.from_payload(f.payload).acc[2] == pytest.approx(256, abs=8)


def test_betaflight_flags_rx_loss_calibration_and_recovery():
    r = bf_board()
    armed, names = bf_status(r)
    assert not armed and names == ['RXLOSS', 'CALIB']
    bf_run(r, 600, BF_IDLE)  # 1.7 s of RC: calibrated, RX recovered
    assert bf_status(r) == (False, [])
    bf_run(r, 40)  # 112 ms without an RC frame
    assert bf_status(r)[1] == ['RXLOSS']
    assert r.n['rx_losses'] == 1


def test_betaflight_arm_switch_must_be_cycled_after_boot():
    r = bf_board()
    bf_run(r, 900, BF_ARM)  # the AUX high from the first frame: latched, never arms
    armed, names = bf_status(r)
    assert not armed and names == ['ARMSWITCH']
    assert r.take_events()[:2] == ['host RC asks to arm', '10 RC frames from the host']
    bf_run(r, 40, BF_IDLE)
    assert bf_status(r) == (False, [])
    bf_run(r, 40, BF_ARM)
    assert bf_status(r)[0]
    assert 'armed' in r.take_events()
    bf_run(r, 40, BF_IDLE)
    assert not bf_status(r)[0]


def test_imu_units_invert_the_virtual_boards_conversion():
    f = (0.7, -1.3, 9.5)
    w = (0.2, -0.4, 0.6)
    acc, gyro = si_to_driver(*w, *f)
    scale = units.imu_scale(m.MULTIWII)
    f2, w2 = units.imu_to_flu(m.RawImu(acc, gyro, (0, 0, 0)), scale)
    assert f2 == pytest.approx(f, abs=units.G / 512)
    assert w2 == pytest.approx(w, abs=math.radians(1 / 4.1))
    # the board's integers survive a round trip through SI
    bf = units.imu_scale(m.BETAFLIGHT, (1, 46))
    f, w = units.imu_to_flu(m.RawImu((100, -200, 2048), (164, -328, 16)), bf)
    acc, gyro = si_to_driver(*w, *f)
    assert units.flu_to_imu(*units.imu_to_flu(m.RawImu(acc, gyro), scale), scale) == (acc, gyro)
