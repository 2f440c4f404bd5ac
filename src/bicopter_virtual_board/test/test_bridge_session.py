"""The bridge's link-thread session against the virtual board's firmware and MSP answers, wired
in process with simulated time (one firmware loop per step; no port, no ROS, no threads)."""

from concurrent.futures import Future

import pytest

from bicopter_bridge.arming import ARMED, DISARMED
from bicopter_bridge.session import BridgeSession, Config
from bicopter_msp import gains as gains_mod
from bicopter_msp import payloads as m
from bicopter_msp import rates as rates_mod
from bicopter_msp.parser import StreamParser
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_virtual_board.board_firmware import DEFAULT_PID, MultiWiiFirmware
from bicopter_virtual_board.board_msp import responder

LOOP = 0.0028


class Sink:
    def __init__(self):
        self.imus = []
        self.logs = []

    def imu(self, acc, gyro, stamp):
        self.imus.append((acc, gyro, stamp))

    def attitude(self, roll, pitch, yaw, stamp):
        pass

    def actuators(self, motors, servos, stamp):
        pass

    def battery(self, volts, amps, stamp):
        pass

    def log(self, level, text):
        self.logs.append((level, text))


class Bench:
    """A session wired to a simulated board; :meth:`reboot` swaps in a fresh board."""

    def __init__(self, dialect=m.MULTIWII, arm_aux=0, acc_1g=2048, seed=1, servos=True, **cfg):
        self.dialect, self.arm_aux, self.acc_1g, self.seed = dialect, arm_aux, acc_1g, seed
        self.servos = servos
        self.parser = StreamParser()
        self.out = Sink()
        self.sent = []
        self.t = 0.0
        self.session = BridgeSession(Config(**cfg), self.out, self.parser, send=self._send)
        self._new_board()

    def _new_board(self):
        self.fw = MultiWiiFirmware(SimulatedBicopter(mode='testbed', seed=self.seed),
                                   arm_aux=self.arm_aux)
        self.board = responder(self.fw, self.dialect, self.acc_1g, self.servos)
        self.session.on_connect(self.t)

    def _send(self, data):
        self.sent.append((self.t, data))
        self.board.receive(data, self.t)

    def step(self):
        self.t += LOOP
        self.fw.step()
        frames = self.parser.feed(self.board.service(), self.t)
        if frames:
            self.session.on_frames(frames, self.t)
        self.session.tick(self.t)

    def run(self, seconds=None, until=None, limit=30.0):
        end = self.t + (seconds if seconds is not None else limit)
        while self.t < end:
            self.step()
            if until is not None and until():
                return True
        assert until is None, f'not reached within {limit} s of board time'
        return False

    def ask(self, kind, *args):
        fut = Future()
        if kind == 'arm':
            self.session.submit('arm', args[0], fut, True)
        else:
            self.session.submit(kind, *args, fut)
        self.run(until=fut.done)
        return fut.result()

    def arm(self, tries=10):
        for _ in range(tries):
            ok, msg = self.ask('arm', True)
            if ok:
                return msg
            self.run(0.5)
        raise AssertionError(f'did not arm: {msg}')

    def reboot(self):
        self.session.on_disconnect(self.t)
        self.run(0.1)  # the board process starting again
        self._new_board()


COMBOS = [(m.MULTIWII, 'sticks', 0), (m.MULTIWII, 'aux', 1), (m.BETAFLIGHT, 'sticks', 0),
          (m.BETAFLIGHT, 'aux', 1)]


@pytest.mark.parametrize('dialect,method,aux', COMBOS)
def test_board_restarts_never_bring_arming_back(dialect, method, aux):
    b = Bench(dialect, arm_aux=aux, arm_method=method, setpoint_timeout=60.0)
    b.run(until=lambda: b.session.snapshot['ready'])
    assert b.session.snapshot['dialect'] == dialect
    assert f'armed ({method})' in b.arm() and b.fw.armed
    for _ in range(2):
        b.reboot()
        b.run(2.0)  # calibrated, RC flowing, STATUS read: the bridge would have re-armed now
        assert not b.fw.armed
        events = b.board.take_events()
        assert 'host RC asks to arm' not in events and '10 RC frames from the host' in events
        assert b.session.arming.state == DISARMED
    b.arm()  # a fresh request arms the fresh board
    assert b.fw.armed
    ok, msg = b.ask('arm', False)
    assert ok and msg == 'board disarmed' and not b.fw.armed


def test_one_arm_request_arms_a_multiwii_board_that_was_still_calibrating():
    b = Bench(m.MULTIWII, setpoint_timeout=60.0)
    b.run(until=lambda: b.session.snapshot['ready'] and b.session.status is not None)
    assert b.fw.calibrating  # its first 0.72 s: the first gesture ends while it calibrates
    ok, msg = b.ask('arm', True)
    assert ok and msg == 'board armed (sticks)', msg
    assert b.fw.armed and b.fw.arm_refusals == 1  # the first gesture was refused, the second not
    assert b.session.arming.n['arm_gestures'] == 2


def test_arm_refused_names_betaflights_flags():
    b = Bench(m.BETAFLIGHT, arm_aux=1)
    b.run(until=lambda: b.session.snapshot['ready'] and b.session.status is not None)
    ok, msg = b.ask('arm', True)  # right after boot: gyro calibrating, RX just recovering
    assert not ok and 'CALIB' in msg and 'arming-disable flags' in msg
    assert not any('asks to arm' in e for e in b.board.take_events())


def test_gain_write_holds_the_polls_and_reports_the_board(capsys):
    b = Bench(m.BETAFLIGHT, arm_aux=1)
    b.run(until=lambda: b.session.board_gains is not None)
    values = dict(b.session.board_gains[1], **{'roll.kp': 50.0})
    fut = Future()
    b.session.submit('gains', values, fut)
    start = len(b.sent)
    b.run(until=fut.done)
    ok, msg = fut.result()
    assert ok and 'board holds the new gains' in msg, msg
    cmds = [StreamParser().feed(d, 0.0)[0].cmd for _, d in b.sent[start:]]
    i_set = cmds.index(m.SET_PID)
    between = cmds[i_set:cmds.index(m.PID, i_set) + 1]
    polls = {m.RAW_IMU, m.ATTITUDE, m.MOTOR, m.SERVO, m.ANALOG, m.STATUS}
    assert not polls & set(between), between  # only RC keep-alives may pass
    assert b.fw.pid[0][0] == 50
    b.run(until=lambda: b.session.board_gains[1]['roll.kp'] == 50.0, limit=2.0)
    refused = dict(values, **{'roll.kp': 3.3})  # not an integer step of Betaflight
    fut = Future()
    b.session.submit('gains', refused, fut)
    b.run(until=fut.done)
    assert fut.result() == (False, 'roll.kp: 3.3 is not a step of the board (kp steps of 1; '
                                   'nearest 3)')


def test_a_gain_change_made_as_the_port_opens_waits_for_the_boards_table():
    b = Bench(m.MULTIWII)
    assert not b.session.snapshot['ready']
    values = dict(gains_mod.values_of(m.Pid(DEFAULT_PID), m.MULTIWII), **{'roll.kp': 4.0})
    ok, msg = b.ask('gains', values)  # submitted before the board is identified
    assert ok and 'board holds the new gains' in msg, msg
    assert b.fw.pid[0][0] == 40


def test_push_gains_uses_the_new_boards_table():
    gains = {'roll.kp': 40, 'roll.ki': 30, 'roll.kd': 20, 'pitch.kp': 40, 'pitch.ki': 30,
             'pitch.kd': 20, 'yaw.kp': 60, 'yaw.ki': 40, 'yaw.kd': 0, 'level.kp': 50,
             'level.ki': 50, 'level.kd': 75}
    b = Bench(m.MULTIWII, push_gains_on_connect=True, gains=dict(
        gains, **{'roll.kp': 4.0, 'roll.ki': 0.03, 'pitch.kp': 4.0, 'pitch.ki': 0.03,
                  'yaw.kp': 6.0, 'yaw.ki': 0.04, 'level.kp': 5.0, 'level.ki': 0.05}))
    b.run(until=lambda: any('gains written' in t for _, t in b.out.logs))
    assert b.fw.pid[0] == [40, 30, 20]
    b.dialect = m.BETAFLIGHT  # the port now leads to a Betaflight board (5 PID rows)
    b.session.cfg.gains = gains
    b.reboot()
    n = len(b.out.logs)
    b.run(until=lambda: any('gains' in t for _, t in b.out.logs[n:]))
    assert [t for _, t in b.out.logs[n:] if 'gains' in t][0].startswith('gains written')
    assert b.fw.pid[0] == [40, 30, 20] and b.fw.pid[7] == [50, 50, 75]


@pytest.mark.parametrize('dialect', [m.MULTIWII, m.BETAFLIGHT])
def test_save_eeprom_is_acknowledged_by_both(dialect):
    b = Bench(dialect, arm_aux=1)
    b.run(until=lambda: b.session.snapshot['ready'])
    ok, msg = b.ask('save')
    assert ok and msg.startswith('EEPROM_WRITE acknowledged after')


def test_wrong_accelerometer_scale_is_named():
    b = Bench(m.BETAFLIGHT, arm_aux=1, acc_1g=256, plan='imu_fast')  # 256 per g, read as 2048
    b.run(until=lambda: b.session.snapshot['imu_scale_ok'] is not None)
    snap = b.session.snapshot
    assert snap['imu_scale_ok'] is False
    assert 'looks like 256 per g' in snap['imu_scale_check'], snap['imu_scale_check']
    assert 'assumed' in snap['imu_scale']
    good = Bench(m.BETAFLIGHT, arm_aux=1, acc_1g=256, acc_per_g=256.0, plan='imu_fast')
    good.run(until=lambda: good.session.snapshot['imu_scale_ok'] is not None)
    assert good.session.snapshot['imu_scale_ok'] is True


def test_telemetry_fits_betaflights_pace():
    b = Bench(m.BETAFLIGHT, arm_aux=1)
    b.run(until=lambda: b.session.snapshot['ready'])
    b.run(3.0)
    snap = b.session.snapshot
    assert snap['poll_timeouts'] == 0
    for item, hz in snap['planned'].items():
        assert snap['rates'].get(item, 0.0) == pytest.approx(hz, rel=0.2), item
    assert snap['rc_gap_max_s'] < 0.05  # 25 Hz, first in every pass
    # as the board sees them: behind at most two queued polls, far from its 100 ms RX loss
    assert b.board.n['rx_losses'] == 0 and b.board.n['rc_gap_max_ms'] < 80


def test_stale_setpoints_disarm_and_stay_disarmed():
    b = Bench(m.MULTIWII, arm_aux=1, arm_method='aux', setpoint_timeout=0.5)
    b.run(until=lambda: b.session.snapshot['ready'])
    b.arm()
    assert b.session.arming.state == ARMED
    b.run(1.5)
    assert not b.fw.armed and b.session.arming.state == DISARMED
    assert 'setpoints stale' in b.session.arming.reason
    assert not any('asks to arm' in e for e in b.board.take_events()[1:])


def test_requests_are_answered_while_the_link_is_down():
    b = Bench(m.MULTIWII)
    b.run(until=lambda: b.session.snapshot['ready'])
    b.session.on_disconnect(b.t)
    assert not b.session.snapshot['ready']  # shown at once, not at the next tick
    fut = Future()
    b.session.submit('arm', True, fut, True)
    b.session.tick(b.t + 0.2)  # the link calls tick once per reopen attempt
    assert fut.result(0) == (False, 'board not connected')
    fut = Future()
    b.session.submit('gains', dict(b.session.cfg.gains), fut)
    b.session.tick(b.t + 0.4)
    assert fut.result(0)[0] is False and 'not connected' in fut.result(0)[1]


def _gains(b):
    return dict(b.session.board_gains[1])


def test_gain_writes_are_held_to_each_dialects_own_limits():
    bf = Bench(m.BETAFLIGHT, arm_aux=1)
    bf.run(until=lambda: bf.session.board_gains is not None)
    ok, msg = bf.ask('gains', dict(_gains(bf), **{'roll.kp': 255}))
    assert not ok and msg == ("roll.kp: 255 is above the limit: 0…250 (Betaflight's p_roll, "
                              "PID_GAIN_MAX)")
    ok, msg = bf.ask('gains', dict(_gains(bf), **{'level.kd': 5}))
    assert not ok and '10…200' in msg and 'horizon_limit_sticks' in msg
    ok, msg = bf.ask('gains', dict(_gains(bf), **{'roll.kp': 250}))
    assert ok and bf.fw.pid[0][0] == 250
    mw = Bench(m.MULTIWII)
    mw.run(until=lambda: mw.session.board_gains is not None)
    ok, msg = mw.ask('gains', dict(_gains(mw), **{'roll.kp': 25.5}))
    assert not ok and msg.startswith('roll.kp: 25.5 is above the limit: 0…20 (MultiWiiConf')
    mw.fw.set_pid([[255, 30, 23]] + mw.fw.pid[1:])  # a board holding more than its GUI sets
    mw.session.client.transact(m.PID)
    mw.run(until=lambda: _gains(mw)['roll.kp'] == 25.5, limit=2.0)
    ok, msg = mw.ask('gains', dict(_gains(mw), **{'pitch.kp': 4.0}))
    assert ok and mw.fw.pid[0][0] == 255 and mw.fw.pid[1][0] == 40  # what it holds passes


def test_rate_writes_take_multiwiis_rc_tuning_within_the_configurators_ranges():
    b = Bench(m.MULTIWII)
    b.run(until=lambda: b.session.board_rates is not None)
    rates = dict(b.session.board_rates[1])
    assert rates['rates.rc_rate'] == 1.0 and rates['rates.thr_mid'] == 0.5
    ok, msg = b.ask('rates', dict(rates, **{'rates.roll_pitch_rate': 0.5,
                                            'rates.dyn_thr_pid': 0.6}))
    assert ok and 'board holds the new settings' in msg, msg
    assert b.fw.rc_tuning == [100, 0, 50, 0, 60, 50, 0]
    assert b.fw.pids['roll'].gains.dyn_thr_pid == 60
    for name, value, words in (('rates.rc_expo', 1.2, 'outside 0…1 (MultiWiiConf\'s RC EXPO'),
                               ('rates.thr_mid', 0.0, 'outside 0.01…1'),
                               ('rates.rc_rate', 0.905, 'not a step')):
        ok, msg = b.ask('rates', dict(rates, **{name: value}))
        assert not ok and msg.startswith(f'{name}: ') and words in msg, msg
    assert b.fw.rc_tuning == [100, 0, 50, 0, 60, 50, 0]
    bf = Bench(m.BETAFLIGHT, arm_aux=1)
    bf.run(until=lambda: bf.session.snapshot['ready'])
    ok, msg = bf.ask('rates', {n: 0.5 for n in rates_mod.names()})
    assert not ok and 'Betaflight' in msg


def test_a_command_the_board_lacks_leaves_the_plan_once_and_frees_its_share():
    b = Bench(m.BETAFLIGHT, arm_aux=1, servos=False)
    b.run(until=lambda: b.session.snapshot['ready'])
    b.run(6.0)
    snap = b.session.snapshot
    assert snap['unsupported'] == ['servo'] and 'servo' not in snap['planned']
    warned = [t for _, t in b.out.logs if 'does not answer SERVO' in t]
    assert len(warned) == 1 and 'left out of the poll plan' in warned[0]
    assert b.session.client.poller.sent[m.SERVO] == 3  # three error replies, then never again
    for item, hz in snap['planned'].items():
        assert snap['rates'].get(item, 0.0) == pytest.approx(hz, rel=0.2), item
    b.reboot()  # another board on the port may have servos: asked again
    b.run(until=lambda: b.session.snapshot['ready'])
    assert b.session.snapshot['unsupported'] == [] and m.SERVO in b.session.client.poller.commands
