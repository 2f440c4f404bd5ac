"""The mixer as a process: a second publisher on a loop topic (upstream, or its own output) is an
ERROR naming the topic and both publishers, and the armed mixer fails safe; arming is refused
until each topic has one publisher again."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_testing.harness import GraphProbe

AXES = ('roll', 'pitch', 'yaw')
FAILSAFE = [1000.0, 1000.0, 1500.0, 1500.0]


def _status(diags, name):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name == name:
                return st.level, st.message
    return None, ''


def _feed(probe, period=0.01):
    """Plays IMU, estimator and PIDs: imu/data_raw (a publisher, like the IMU's), imu/data and
    control/* of one stamp per tick, and the throttle."""
    node = probe.node
    clock = node.get_clock()
    node.create_publisher(Imu, 'imu/data_raw', SENSOR)
    imu = node.create_publisher(Imu, 'imu/data', SENSOR)
    pids = {a: node.create_publisher(JointState, f'control/{a}', SENSOR) for a in AXES}
    throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)

    def tick():
        stamp = clock.now().to_msg()
        m = Imu()
        m.header.stamp = stamp
        m.orientation.w = 1.0
        m.orientation_covariance = [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-2]
        imu.publish(m)
        for axis in AXES:
            out = JointState(name=[axis], effort=[10.0])
            out.header.stamp = stamp
            pids[axis].publish(out)
        throttle.publish(Float64(data=1500.0))
    node.create_timer(period, tick)


def _arm(probe):
    # a generous bound: a loaded machine starts a node slowly
    return probe.call(SetBool, 'mixer/arm', SetBool.Request(data=True), timeout=120)


def test_a_second_publisher_on_a_loop_topic_fails_the_mixer_safe(ros_graph):
    ros_graph.start('bicopter_control', 'mixer', '--ros-args', '-p', 'max_arm_throttle:=2000.0')
    probe = ros_graph.probe
    commands = probe.collect(JointState, 'actuators/command', SENSOR)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    _feed(probe)
    probe.wait_until(lambda: _arm(probe).success, 120, 'arming')
    probe.wait_until(lambda: commands and commands[-1].effort[0] == 1510.0, 30, 'armed')
    probe.wait_until(lambda: _status(diags, 'mixer: input publishers')[0] is not None, 30,
                     'the publisher check on /diagnostics')
    assert _status(diags, 'mixer: input publishers')[0] == DiagnosticStatus.OK

    # a second vehicle's IMU upstream: the estimator's input, not even the mixer's own
    stray = GraphProbe(ros_graph.domain_id, 'stray')
    try:
        pub = stray.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        probe.wait_until(lambda: list(commands[-1].effort) == FAILSAFE, 30, 'the failsafe')
        probe.wait_until(lambda: '/stray (gid ' in _status(diags, 'mixer: input publishers')[1],
                         30, 'the ERROR naming the stray node')
        level, message = _status(diags, 'mixer: input publishers')
        assert level == DiagnosticStatus.ERROR, message
        assert message.startswith('imu/data_raw has 2 publishers (') and '/test_probe' in message
        level, message = _status(diags, 'mixer: arming')
        assert level == DiagnosticStatus.ERROR, message
        assert message.startswith('failsafe: imu/data_raw has 2 publishers'), message
        reply = _arm(probe)
        assert not reply.success and 'imu/data_raw has 2 publishers' in reply.message, reply

        # gone again: the failsafe stays latched until a new arm, which now succeeds
        stray.node.destroy_publisher(pub)
        probe.wait_until(lambda: _arm(probe).success, 30, 're-arming')
        probe.wait_until(lambda: commands[-1].effort[0] == 1510.0, 30, 'armed again')

        # a second mixer commanding the same motors
        stray.node.create_publisher(JointState, 'actuators/command', SENSOR)
        probe.wait_until(lambda: list(commands[-1].effort) == FAILSAFE, 30, 'the failsafe')
        probe.wait_until(lambda: _status(diags, 'mixer: arming')[1].startswith(
            'failsafe: actuators/command has 2 publishers'), 30, 'the cause')
    finally:
        stray.close()
