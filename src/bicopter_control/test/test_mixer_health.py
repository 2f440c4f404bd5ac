"""The mixer as a process, fed a degraded loop: half the samples, each PID set saturating the
motors. The mixer reports it on /diagnostics (``loop health``) with its figures, where it used to
say OK, "armed"."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool

from bicopter_common.qos import RELIABLE, SENSOR

AXES = ('roll', 'pitch', 'yaw')
PLAN = 0.01  # s: the mixer's loop_period here (100 Hz)


def _status(diags, name):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name == name:
                return st.level, st.message, {kv.key: kv.value for kv in st.values}
    return None, '', {}


def test_a_loop_at_half_rate_and_saturated_is_reported(ros_graph):
    ros_graph.start('bicopter_control', 'mixer', '--ros-args', '-p', f'loop_period:={PLAN}',
                    '-p', 'max_arm_throttle:=2000.0')
    probe = ros_graph.probe
    node = probe.node
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    imu = node.create_publisher(Imu, 'imu/data', SENSOR)
    pids = {a: node.create_publisher(JointState, f'control/{a}', SENSOR) for a in AXES}
    throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
    roll_us = [10.0]
    clock = node.get_clock()

    def tick():  # every other IMU period of the plan: half the samples get no PID set
        stamp = clock.now().to_msg()
        m = Imu()
        m.header.stamp = stamp
        m.orientation.w = 1.0
        m.orientation_covariance = [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-2]
        imu.publish(m)
        for axis in AXES:
            out = JointState(name=[axis], effort=[roll_us[0] if axis == 'roll' else 0.0])
            out.header.stamp = stamp
            pids[axis].publish(out)
        throttle.publish(Float64(data=1500.0))
    node.create_timer(2 * PLAN, tick)
    probe.wait_until(lambda: probe.call(SetBool, 'mixer/arm', SetBool.Request(data=True),
                                        timeout=120).success, 120, 'arming')
    roll_us[0] = 900.0  # 1500 ± 900 µs: both motors past their limits, every command

    def reported():
        level, message, values = _status(diags, 'mixer: loop health')
        return level == DiagnosticStatus.ERROR and 'saturated ERROR' in message
    probe.wait_until(reported, 60, 'the loop health at ERROR')
    level, message, values = _status(diags, 'mixer: loop health')
    assert message.startswith('out of plan for 1 s or more: rate '), message
    assert 'missed' in message and 'of 100 Hz' in message, message
    assert float(values['rate_pct']) <= 60.0 and float(values['saturated_pct']) > 75.0, values
    assert float(values['missed_pct']) >= 40.0, values
    assert values['worst'] == 'ERROR' and float(values['error_s']) > 0.0, values
    assert _status(diags, 'mixer: arming')[1] == 'armed'  # the failsafe has nothing to judge
