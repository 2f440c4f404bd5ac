"""serial_bridge against the virtual board over a pty: real processes, a private ROS domain."""

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import UInt8MultiArray
from std_srvs.srv import SetBool

from bicopter_bridge.msp.parser import StreamParser

from bicopter_common.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE, SENSOR

pytestmark = pytest.mark.process


def start_board(graph, path):
    proc = graph.start('bicopter_bridge', 'virtual_board', '--pty', str(path))
    graph.probe.wait_until(lambda: path.exists() or not proc.alive(), 30.0, 'the pty symlink')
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


@pytest.mark.parametrize('dialect', ['multiwii', 'betaflight'])
def test_arming_never_comes_back_after_board_restarts(ros_graph, dialect):  # noqa: F811
    """Arm through the bridge, kill the board (SIGKILL), start it again, ten times, stick and
    AUX arming in turn: after every restart the bridge sends no arming state until asked
    again, and the board never reports armed. The board's own log says what it received."""
    import signal
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    probe = ros_graph.probe
    port = free_port()

    def start(aux):
        args = ['--tcp', str(port), '--dialect', dialect, '--arm-aux', str(aux)]
        proc = ros_graph.start('bicopter_bridge', 'virtual_board', *args)
        probe.wait_until(lambda: 'virtual_board:' in proc.output() or not proc.alive(), 30.0,
                         'the board listening')
        assert proc.alive(), ros_graph.logs()
        return proc

    board = start(0)
    ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p',
                    f'port:=socket://127.0.0.1:{port}', '-p', 'arm_method:=sticks',
                    '-p', 'setpoint_timeout:=60.0', '-p', 'backoff_max:=0.2')
    arm = Caller(probe, SetBool, 'serial_bridge/arm')
    params = Caller(probe, SetParameters, 'serial_bridge/set_parameters')
    answers = []

    def armed():
        answers.append(arm(SetBool.Request(data=True)).message)
        return answers[-1].startswith('board armed')

    for i in range(10):
        method = ('sticks', 'aux')[i % 2]
        probe.wait_until(lambda: '10 RC frames from the host' in board.output(), 60.0,
                         'RC from the bridge after the (re)start')
        probe.wait_until(lambda: 'gyro calibrated' in board.output(), 30.0, 'calibration')
        log = board.output()
        assert 'host RC asks to arm' not in log and 'virtual_board: armed' not in log, (
            f'restart {i}: the bridge asked to arm by itself\n{log}')
        probe.wait_until(armed, 60.0, f'a fresh {method} arm request to be taken')
        assert method in answers[-1]
        probe.wait_until(lambda: 'virtual_board: armed' in board.output(), 30.0, 'board armed')
        board.signal(signal.SIGKILL)
        board.proc.wait(10)
        nxt = ('sticks', 'aux')[(i + 1) % 2]
        resp = params(SetParameters.Request(parameters=[
            Parameter('arm_method', value=nxt).to_parameter_msg()]))
        assert resp.results[0].successful
        board = start(1 if nxt == 'aux' else 0)
    print(f'{dialect}: arm answers {len(answers)} for 10 arms: {sorted(set(answers))}')
