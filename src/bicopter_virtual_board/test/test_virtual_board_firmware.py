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


def bf_board(arm_aux=1, acc_1g=2048, servos=True, **kw):
    from bicopter_virtual_board.board_msp import BetaflightResponder
    return BetaflightResponder(board(arm_aux=arm_aux, **kw), acc_1g, servos)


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


def test_rc_tuning_over_msp_rates_at_once_curves_at_the_eeprom_write():
    fw = board()
    r = MspResponder(fw)
    [tuning] = ask(r, m.request(m.RC_TUNING))
    assert m.RcTuning.from_payload(tuning.payload) == m.RcTuning(100, 0, 0, 0, 0, 50, 0)
    new = m.SetRcTuning(90, 65, 50, 40, 60, 50, 0)
    [ack, back] = ask(r, m.command(new) + m.request(m.RC_TUNING))
    assert ack.cmd == m.SET_RC_TUNING and ack.payload == b''
    assert m.RcTuning.from_payload(back.payload).values() == new.values()
    # rollPitchRate, yawRate and dynThrPID reach the PID at once (the firmware reads conf) …
    roll, yaw = fw.pids['roll'].gains, fw.pids['yaw'].gains
    assert (roll.roll_pitch_rate, roll.dyn_thr_pid, yaw.yaw_rate) == (50, 60, 40)
    # … the stick curve only with readEEPROM, after EEPROM_WRITE (writeParams)
    assert fw.loop.roll_pitch_curve == [0, 128, 256, 384, 512]  # rcRate8 100, rcExpo8 0
    ask(r, m.request(m.EEPROM_WRITE))
    assert fw.loop.roll_pitch_curve == [0, 46, 122, 257, 480]  # 90/65: LoadDefaults' table


def test_mode_boxes_switch_angle_horizon_and_acro_like_the_rc_block():
    fw = board(flight_mode='acro')
    r = MspResponder(fw)
    [names, ids, boxes] = ask(r, m.request(m.BOXNAMES) + m.request(m.BOXIDS) + m.request(m.BOX))
    assert m.BoxNames.from_payload(names.payload).names == ('ARM', 'ANGLE', 'HORIZON', 'MAG')
    assert m.BoxIds.from_payload(ids.payload).ids == (0, 1, 2, 5)
    assert m.Box.from_payload(boxes.payload).activate == (0, 0, 0, 0)
    run(fw, 16)
    assert fw.loop.mode == 'acro' and fw.mode_flags() == 0
    # ANGLE on AUX1 high, HORIZON on AUX1 mid (bits 3i+2, 3i+1 of AUX i+1)
    ask(r, m.command(m.SetBox((0, 0b100, 0b010, 0))))
    aux_high = (1500, 1500, 1500, 1000, 1900, 1000, 1000, 1000)
    roll = fw.pids['roll']
    run(fw, 16, aux_high)
    assert fw.loop.mode == 'angle' and fw.mode_flags() == 1 << 1
    roll.error_angle_i, roll.error_gyro_i = 777, 555
    run(fw, 16, aux_high[:4] + (1500,) + aux_high[5:])  # AUX1 mid: horizon
    assert fw.loop.mode == 'horizon' and fw.mode_flags() == 1 << 2
    assert roll.error_gyro_i != 555  # leaving angle zeroed errorGyroI (then it integrated again)
    assert fw.pids['roll'].mode == fw.pids['pitch'].mode == 'horizon'
    run(fw, 16, aux_high[:4] + (1000,) + aux_high[5:])  # AUX1 low: acro
    assert fw.loop.mode == 'acro'
    [boxes] = ask(r, m.request(m.BOX))
    assert m.Box.from_payload(boxes.payload).activate == (0, 0b100, 0b010, 0)


def test_both_boxes_on_zero_the_angle_integrator_every_rc_cycle():
    fw = board()
    loop = fw.loop
    roll = loop.pids['roll']
    loop.set_boxes(True, True)
    assert loop.mode == 'horizon'
    roll.error_angle_i = 500
    loop.set_boxes(True, True)  # angle entered (errorAngleI = 0), then left for horizon
    assert roll.error_angle_i == 0 and loop.mode == 'horizon'


def test_eeprom_keeps_rc_tuning_and_boxes_across_restart(tmp_path):
    path = tmp_path / 'eeprom.json'
    fw = board(eeprom=path)
    r = MspResponder(fw)
    ask(r, m.command(m.SetRcTuning(120, 30, 80, 40, 0, 50, 0)) +
        m.command(m.SetBox((0, 0, 0b111, 0))) + m.request(m.EEPROM_WRITE))
    again = board(eeprom=path, rc_rate8=100)  # what the EEPROM holds wins
    assert again.rc_tuning == [120, 30, 80, 40, 0, 50, 0]
    assert again.loop.roll_pitch_curve == [0, 111, 240, 406, 626]
    assert again.boxes() == [0, 0, 0b111, 0] and again.loop.mode == 'horizon'


def test_thr_mid_zero_is_kept_out_of_the_throttle_curve():
    fw = board()
    r = MspResponder(fw)
    before = list(fw.loop.throttle_curve)
    ask(r, m.command(m.SetRcTuning(100, 0, 0, 0, 0, 0, 0)) + m.request(m.EEPROM_WRITE))
    assert fw.loop.throttle_curve == before and 'divides by zero' in fw.eeprom_error


def test_betaflight_build_without_servos_answers_servo_with_an_error():
    [reply] = bf_run(bf_board(servos=False), 10, ask=m.request(m.SERVO))
    assert reply.cmd == m.SERVO and reply.is_error
    [reply] = bf_run(bf_board(), 10, ask=m.request(m.SERVO))
    assert not reply.is_error and len(reply.payload) == 16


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
