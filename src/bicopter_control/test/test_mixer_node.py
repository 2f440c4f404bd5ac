"""The mixer as a process, fed by the test: limits it refuses, inputs it clamps, and the failsafe
naming the input that stopped."""

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_common.stamps import to_ns

AXES = ('roll', 'pitch', 'yaw')


def _status(diags, name):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name == name:
                return st.message, {kv.key: kv.value for kv in st.values}
    return None, {}


class _Feed:
    """Plays estimator and PIDs: imu/data (level, calibrated) and control/* with one stamp per
    tick, on the probe's timer; ``axes`` are the PID outputs still sent."""

    def __init__(self, probe, period=0.01):
        node = probe.node
        self.clock = node.get_clock()
        self.imu = node.create_publisher(Imu, 'imu/data', SENSOR)
        self.pids = {a: node.create_publisher(JointState, f'control/{a}', SENSOR) for a in AXES}
        self.throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
        self.axes = set(AXES)
        self.throttle_us = 1000.0
        node.create_timer(period, self.tick)

    def tick(self):
        stamp = self.clock.now().to_msg()
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w = 1.0
        imu.orientation_covariance = [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-2]
        self.imu.publish(imu)
        for axis in self.axes:
            m = JointState(name=[axis], effort=[10.0])
            m.header.stamp = stamp
            self.pids[axis].publish(m)
        self.throttle.publish(Float64(data=self.throttle_us))


def test_limits_clamps_and_the_failsafe_cause(ros_graph):
    ros_graph.start('bicopter_control', 'mixer')
    probe = ros_graph.probe
    commands = probe.collect(JointState, 'actuators/command', SENSOR)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)

    probe.get_parameters('mixer', ['min_command'], timeout=120.0)  # the node is up
    # limits: bounded by what the hardware accepts, the reason in the refusal
    refusals = {'failsafe_throttle': (2200.0, 'ESC'), 'min_throttle': (800.0, 'ESC'),
                'max_throttle': (2200.0, 'ESC'), 'servo_min': (500.0, 'MG90S'),
                'servo_middle_left': (2400.0, 'MG90S')}
    for name, (value, why) in refusals.items():
        [(ok, reason)] = probe.set_parameters('mixer', {name: value})
        assert not ok and why in reason, (name, reason)
    # the failsafe output never exceeds the disarmed command
    [(ok, reason)] = probe.set_parameters('mixer', {'min_command': 950.0})
    assert not ok and 'failsafe_throttle 1000 µs must not exceed min_command 950 µs' in reason, \
        reason

    feed = _Feed(probe)
    probe.wait_until(lambda: probe.call(SetBool, 'mixer/arm', SetBool.Request(data=True)).success,
                     60, 'arming')
    feed.throttle_us = 1500.0
    probe.wait_until(lambda: commands and commands[-1].effort[0] == 1510.0, 30, 'armed at 1500')
    [(ok, reason)] = probe.set_parameters('mixer', {'dir_pitch_left': -1})
    assert not ok and 'while armed' in reason, reason

    # a throttle of 1e308 is an RC pulse at its top, 2000 µs: MAXTHROTTLE (the roll difference
    # kept), not the 1150 µs that float cancellation made of it
    feed.throttle_us = 1e308
    probe.wait_until(lambda: list(commands[-1].effort[:2]) == [1850.0, 1830.0], 30,
                     'MAXTHROTTLE, roll kept')
    probe.wait_until(lambda: int(_status(diags, 'mixer: arming')[1].get('clamped_inputs', 0)) > 0,
                     30, 'the clamp counted')
    feed.throttle_us = 1500.0
    probe.wait_until(lambda: commands[-1].effort[0] == 1510.0, 30, 'back at 1500')

    # pid_pitch stops: the last command is held (as a board's PWM timer repeats the last pulse)
    # until the failsafe cuts, and says which input stopped
    feed.axes.discard('pitch')
    probe.wait_until(lambda: list(commands[-1].effort) == [1000.0, 1000.0, 1500.0, 1500.0], 30,
                     'the failsafe command')
    last = to_ns(commands[-1].header.stamp)  # the failsafe goes out with the last set's stamp
    held = [m for m in commands[:-1] if to_ns(m.header.stamp) == last]
    assert len(held) >= 2 and all(m.effort[0] == 1510.0 for m in held), held
    probe.wait_until(lambda: 'failsafe' in (_status(diags, 'mixer: arming')[0] or ''), 30,
                     'the failsafe on /diagnostics')
    message, values = _status(diags, 'mixer: arming')
    assert 'control/pitch stopped (pid_pitch)' in message, message
    assert values['failsafe_count'] == '1' and values['last_trip'] == message
    assert float(values['worst_set_gap_ms']) > 0.0
