"""serial_bridge against the virtual board over a pty: real processes, a private ROS domain."""

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import UInt8MultiArray
from std_srvs.srv import SetBool

from bicopter_msp.parser import StreamParser

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE, SENSOR

pytestmark = pytest.mark.process


def start_board(graph, path):
    proc = graph.start('bicopter_virtual_board', 'virtual_board', '--pty', str(path))
    graph.probe.wait_until(lambda: path.exists() or not proc.alive(), 120.0,
                           'the pty symlink')  # start-up can take over 30 s on a loaded host
    assert proc.alive(), graph.logs()
    return proc


def start_bridge(graph, path, *params):
    args = ['--ros-args', '-p', f'port:={path}']
    for p in params:
        args += ['-p', p]
    return graph.start('bicopter_bridge', 'serial_bridge', *args)


def status(diags, task):
    for arr in reversed(diags):
        for s in arr.status:
            if s.name == f'serial_bridge: {task}':
                return s
    return None


def level(diags, task):
    s = status(diags, task)
    return None if s is None else s.level


def test_telemetry_gains_and_arming(ros_graph, tmp_path):  # noqa: F811
    path = tmp_path / 'board'
    start_board(ros_graph, path)
    # start-up gains that differ from the board's are replaced by what the board holds
    start_bridge(ros_graph, path, 'roll.kp:=5.0', 'pitch.kd:=30.0')
    probe = ros_graph.probe
    imu = probe.collect(Imu, 'imu/data_raw', SENSOR)
    att = probe.collect(Vector3Stamped, 'board/attitude', SENSOR)
    act = probe.collect(JointState, 'board/actuators', SENSOR)
    bat = probe.collect(BatteryState, 'board/battery', RELIABLE)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    raw = probe.collect(UInt8MultiArray, 'board/raw', RELIABLE)
    probe.wait_until(lambda: len(imu) >= 100 and att and act and bat, 60.0,
                     'board telemetry on every topic')
    m = imu[-1]
    assert m.header.frame_id == 'imu_link' and m.orientation_covariance[0] == -1.0
    assert 9.0 < m.linear_acceleration.z < 10.6, m.linear_acceleration  # +g on z at rest
    assert m.angular_velocity_covariance[0] > 0
    assert list(act[-1].name) == ['motor_left', 'motor_right', 'servo_left', 'servo_right']
    assert act[-1].effort[0] == 1000.0  # disarmed: MINCOMMAND
    assert 10.0 < bat[-1].voltage < 12.5
    # the raw bytes re-decode into the same kind of frames, none corrupt
    parser = StreamParser(timeout=None)
    frames = parser.feed(b''.join(bytes(r.data) for r in raw[1:]), 0.0)
    assert sum(f.cmd == 102 for f in frames) >= 50
    assert parser.counts()['bad_checksum'] == 0

    # gains in the GUI's units: mirrored from the board, written with SET_PID and read back
    probe.wait_until(lambda: probe.get_parameters('serial_bridge', ['roll.kp', 'pitch.kd']) ==
                     {'roll.kp': pytest.approx(3.3), 'pitch.kd': pytest.approx(23.0)}, 30.0,
                     'the board gains mirrored into the parameters')
    assert probe.set_parameters('serial_bridge', {'roll.kp': 4.0, 'yaw.ki': 0.05}) == [
        (True, ''), (True, '')]
    got = probe.get_parameters('serial_bridge', ['roll.kp', 'yaw.ki'])
    assert got == {'roll.kp': pytest.approx(4.0), 'yaw.ki': pytest.approx(0.05)}
    [(ok, reason)] = probe.set_parameters('serial_bridge', {'roll.kp': 3.33})
    assert not ok and 'step' in reason
    [(ok, reason)] = probe.set_parameters('serial_bridge', {'roll.kp': 25.5})
    assert not ok and 'roll.kp: 25.5 is above the limit: 0…20 (MultiWiiConf' in reason, reason
    # the RC tuning: mirrored (the board's 1.00 / 0), written with SET_RC_TUNING and read back
    probe.wait_until(lambda: probe.get_parameters('serial_bridge', ['rates.rc_rate']) ==
                     {'rates.rc_rate': pytest.approx(1.0)}, 30.0, 'the board rates mirrored')
    assert probe.set_parameters('serial_bridge', {'rates.roll_pitch_rate': 0.5}) == [(True, '')]
    [(ok, reason)] = probe.set_parameters('serial_bridge', {'rates.rc_expo': 1.2})
    assert not ok and 'above its maximum 1' in reason and 'RC EXPO' in reason, reason

    # arming through RC sticks, as the MultiWii GUI's user would with a transmitter; the board
    # refuses while it calibrates its gyro after power-up, so ask until it arms
    answers = []

    def arm():
        resp = probe.call(SetBool, 'serial_bridge/arm', SetBool.Request(data=True), timeout=30.0)
        answers.append(resp.message)
        return resp.success

    probe.wait_until(arm, 60.0, 'the board to arm')
    assert 'armed' in answers[-1]
    n = len(act)
    probe.wait_until(lambda: len(act) > n + 5 and act[-1].effort[0] >= 1150, 30.0,
                     'armed motors at MINTHROTTLE')
    resp = probe.call(SetBool, 'serial_bridge/arm', SetBool.Request(data=False), timeout=30.0)
    assert resp.success, resp.message
    rates = {kv.key: kv.value for kv in status(diags, 'telemetry').values}
    print('telemetry rates:', {k: v for k, v in rates.items() if k.endswith('_hz')})


def test_board_vanishes_and_bridge_reconnects(ros_graph, tmp_path):  # noqa: F811
    path = tmp_path / 'board'
    board = start_board(ros_graph, path)
    start_bridge(ros_graph, path)
    probe = ros_graph.probe
    imu = probe.collect(Imu, 'imu/data_raw', SENSOR)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    probe.wait_until(lambda: len(imu) >= 20, 60.0, 'first telemetry')
    board.stop()
    probe.wait_until(lambda: level(diags, 'link') == DiagnosticStatus.ERROR,
                     30.0,
                     'link error on /diagnostics')
    n = len(imu)
    start_board(ros_graph, path)
    t_back = time.monotonic()  # the device path exists again
    probe.wait_until(lambda: len(imu) > n, 60.0, 'telemetry after the board came back')
    print(f'telemetry back {time.monotonic() - t_back:.2f} s after the device reappeared')
    probe.wait_until(lambda: level(diags, 'link') == DiagnosticStatus.OK,
                     30.0,
                     'link OK again')
    values = {kv.key: kv.value for kv in status(diags, 'link').values}
    assert int(values['opens']) == 2 and int(values['disconnects']) == 1
    print('disconnect to reopen (includes the board process restart):',
          values['last_reconnect_s'], 's')


def test_link_thread_priority_or_its_one_line_notice(ros_graph, tmp_path):  # noqa: F811
    """Where the OS permits it the link thread runs at SCHED_FIFO and ``link`` on /diagnostics
    says so; without the permission (CAP_SYS_NICE dropped, or a plain user without an rtprio
    limit) one warning line says why and how to allow it, and telemetry flows all the same."""
    import os
    import shutil
    import threading
    from bicopter_bridge.realtime import make_realtime
    from bicopter_testing.harness import node_command
    got = []
    probe_thread = threading.Thread(target=lambda: got.append(make_realtime(20)))
    probe_thread.start()
    probe_thread.join()
    path = tmp_path / 'board'
    start_board(ros_graph, path)
    probe = ros_graph.probe
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    imu = probe.collect(Imu, 'imu/data_raw', SENSOR)
    args = ['--ros-args', '-p', f'port:={path}', '-p', 'rt_priority:=20']
    if got[0][0]:
        bridge = start_bridge(ros_graph, path, 'rt_priority:=20')
        probe.wait_until(lambda: status(diags, 'link') is not None, 60.0, 'link diagnostics')
        values = {kv.key: kv.value for kv in status(diags, 'link').values}
        assert values['scheduling'] == 'SCHED_FIFO priority 20'
        assert bridge.output().count('link thread: SCHED_FIFO priority 20') == 1
        bridge.stop()
        if os.geteuid() != 0 or shutil.which('setpriv') is None:
            return  # permitted without root's capability: the refusal cannot be staged here
        argv = ['setpriv', '--bounding-set', '-sys_nice'] + node_command(
            'bicopter_bridge', 'serial_bridge', *args)
    else:
        argv = node_command('bicopter_bridge', 'serial_bridge', *args)
    bridge = ros_graph.start_command(argv, label='serial_bridge_no_rt')
    n = len(imu)
    probe.wait_until(lambda: len(imu) >= n + 20, 60.0, 'telemetry from the bridge without RT')
    lines = [x for x in bridge.output().splitlines() if 'link thread:' in x]
    assert len(lines) == 1 and '[WARN]' in lines[0], lines
    assert 'rt_priority 20 not applied (' in lines[0] and 'CAP_SYS_NICE' in lines[0]


def free_port():
    """A TCP port on 127.0.0.1 nobody listens on now (picked by the kernel)."""
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Caller:
    """A service client kept for many calls (a new client per call waits for discovery)."""

    def __init__(self, probe, srv_type, name):
        self.probe = probe
        self.client = probe.node.create_client(srv_type, name)
        probe.wait_until(self.client.service_is_ready, 30.0, f'service {name}')

    def __call__(self, request, timeout=30.0):
        from bicopter_common import services

        def spin_until(predicate, seconds):
            end = time.monotonic() + seconds
            while not predicate() and time.monotonic() < end:
                self.probe.spin()
        resp = services.call(self.client, request, spin_until, timeout)
        assert resp is not None, 'no answer from the bridge'
        return resp


class RestartChain:
    """One dialect's board and bridge (in their own namespace) through ten rounds of: RC from
    the bridge after the (re)start and no arming asked for, a fresh arm request, the board
    armed, the board killed (SIGKILL) and started again with the other arming method."""

    ROUNDS = 10

    def __init__(self, graph, dialect):
        from rcl_interfaces.srv import SetParameters
        self.graph, self.dialect, self.port = graph, dialect, free_port()
        self.ns = f'/{dialect}'
        self.round, self.phase, self.answers = 0, 'wait', []
        self.board = self._start_board()
        graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-r', f'__ns:={self.ns}',
                    '-p', f'port:=socket://127.0.0.1:{self.port}', '-p', 'arm_method:=sticks',
                    '-p', 'setpoint_timeout:=2.0', '-p', 'backoff_max:=0.2')
        self.arm = Caller(graph.probe, SetBool, f'{self.ns}/serial_bridge/arm')
        self.params = Caller(graph.probe, SetParameters,
                             f'{self.ns}/serial_bridge/set_parameters')

    @property
    def method(self):
        return ('sticks', 'aux')[self.round % 2]

    def _start_board(self):
        return self.graph.start('bicopter_virtual_board', 'virtual_board', '--tcp', str(self.port),
                                '--dialect', self.dialect, '--arm-aux',
                                '1' if self.method == 'aux' else '0')

    def step(self):
        """Advance when the next condition holds; True once all rounds are done."""
        import signal
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        log = self.board.output()
        if self.phase == 'wait':
            assert self.board.alive(), self.graph.logs()
            if '10 RC frames from the host' in log and 'gyro calibrated' in log:
                assert 'host RC asks to arm' not in log and 'virtual_board: armed' not in log, (
                    f'{self.dialect} round {self.round}: the bridge asked to arm by itself\n{log}')
                self.phase = 'arm'
        elif self.phase == 'arm':
            self.answers.append(self.arm(SetBool.Request(data=True)).message)
            if self.answers[-1].startswith('board armed'):
                assert self.method in self.answers[-1]
                self.phase = 'armed'
        elif self.phase == 'armed' and 'virtual_board: armed' in log:
            self.board.signal(signal.SIGKILL)
            self.board.proc.wait(10)
            self.round += 1
            if self.round == self.ROUNDS:
                self.phase = 'done'
                return True
            resp = self.params(SetParameters.Request(parameters=[
                Parameter('arm_method', value=self.method).to_parameter_msg()]))
            assert resp.results[0].successful
            self.board = self._start_board()
            self.phase = 'wait'
        return self.phase == 'done'


def test_arming_never_comes_back_after_board_restarts(ros_graph):  # noqa: F811
    """Both dialects side by side, stick and AUX arming in turn: armed through the bridge, the
    board killed and started again, ten times each; after every restart the bridge sends no
    arming state until asked again, and the board never reports armed (its own log says what it
    received)."""
    chains = [RestartChain(ros_graph, d) for d in ('multiwii', 'betaflight')]
    ros_graph.probe.wait_until(lambda: all([c.step() for c in chains]), 600.0,
                               'ten arm-kill-restart rounds of both dialects')
    for c in chains:
        print(f'{c.dialect}: {len(c.answers)} arm calls for {c.ROUNDS} arms')


def test_a_board_without_servos_leaves_them_out_and_telemetry_stays_ok(ros_graph):  # noqa: F811
    """A Betaflight build without servos answers SERVO with ``$M!``: after three such replies the
    bridge stops asking, says so once in its log, and ``telemetry`` is OK (not WARN "below plan:
    servo") with the item named."""
    port = free_port()
    ros_graph.start('bicopter_virtual_board', 'virtual_board', '--tcp', str(port), '--dialect',
                    'betaflight', '--arm-aux', '1', '--no-servos')
    bridge = ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p',
                             f'port:=socket://127.0.0.1:{port}')
    probe = ros_graph.probe
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)

    def telemetry_ok():
        s = status(diags, 'telemetry')
        return s is not None and s.level == DiagnosticStatus.OK and 'servo' in s.message
    probe.wait_until(telemetry_ok, 120.0, 'telemetry OK with servo left out')
    s = status(diags, 'telemetry')
    values = {kv.key: kv.value for kv in s.values}
    assert values['unsupported'] == 'servo' and 'servo_planned_hz' not in values, values
    assert s.message == 'at plan; not answered by this board, left out: servo'
    n = len(diags)
    probe.wait_until(lambda: len(diags) >= n + 3, 60.0, 'three more diagnostics')
    assert level(diags, 'telemetry') == DiagnosticStatus.OK
    assert bridge.output().count('board does not answer SERVO') == 1, bridge.output()
