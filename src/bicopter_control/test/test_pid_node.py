"""A PID node as a process, fed by the test: inputs outside their physical range are clamped
and counted, never passed on and never the end of the node."""

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from bicopter_common.qos import RELIABLE, SENSOR
MAX_ANGLE = math.radians(50.0)  # MultiWii angle mode: constrain(2·rcCommand, ±500) in 0.1°


def _values(diags, name):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name == name:
                return {kv.key: kv.value for kv in st.values}
    return {}


def test_setpoint_throttle_and_gyro_outside_their_range_are_clamped(ros_graph):
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_roll',
                    '-p', 'axis:=roll')
    probe = ros_graph.probe
    node = probe.node
    out = probe.collect(JointState, 'control/roll', SENSOR)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    imu = node.create_publisher(Imu, 'imu/data', SENSOR)
    setpoint = node.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
    inputs = {'roll': 1e9, 'gyro': 0.0, 'throttle': 1e308}

    def feed():
        sp = Vector3Stamped()
        sp.vector.x = inputs['roll']
        setpoint.publish(sp)
        throttle.publish(Float64(data=inputs['throttle']))
        m = Imu()
        m.header.stamp = node.get_clock().now().to_msg()
        m.orientation.w = 1.0
        m.angular_velocity.x = inputs['gyro']
        imu.publish(m)
        return out

    # a setpoint of 1e9 rad is MultiWii's largest angle command, 50°: error = 0 − 50°
    probe.wait_until(lambda: feed() and math.isclose(out[-1].position[0], -MAX_ANGLE), 60,
                     'the error of a 50° setpoint')
    # a gyro of 1e308 rad/s is the sensor's full scale, not an overflow
    inputs['gyro'] = 1e308
    n = len(out)
    probe.wait_until(lambda: feed() and len(out) > n + 5, 30, 'outputs after a 1e308 gyro')
    assert all(math.isfinite(m.effort[0]) and abs(m.effort[0]) <= 500.0 for m in out)
    probe.wait_until(lambda: feed() and
                     int(_values(diags, 'pid_roll: loop').get('clamped_inputs', 0)) >= 3, 30,
                     'the clamps counted')
    assert _values(diags, 'pid_roll: loop')['bad'] == '0'


def test_lockstep_sample_waits_until_the_setpoint_stream_reaches_its_stamp(ros_graph):
    """A lockstep run repeats only if each sample gets the setpoint of its stamp whatever the
    load: a sample that comes before the setpoint stream has reached its stamp waits, and goes
    with the setpoint stamped at or before it once a later one has come (it went on with an
    older one before: seen as 1.148° vs 1.088° roll RMSE of two identical runs under load)."""
    from bicopter_common.stamps import from_ns, to_ns
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_roll',
                    '-p', 'axis:=roll', '-p', 'lockstep:=true')
    probe = ros_graph.probe
    node = probe.node
    out = probe.collect(JointState, 'control/roll', RELIABLE)
    imu = node.create_publisher(Imu, 'imu/data', RELIABLE)
    setpoint = node.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
    probe.wait_until(lambda: imu.get_subscription_count() and setpoint.get_subscription_count()
                     and throttle.get_subscription_count(), 60, 'the PID to subscribe')

    def send_setpoint(ms, roll):
        sp = Vector3Stamped()
        sp.header.stamp = from_ns(ms * 1_000_000)
        sp.vector.x = roll
        setpoint.publish(sp)

    def sample(ms):
        m = Imu()
        m.header.stamp = from_ns(ms * 1_000_000)
        m.orientation.w = 1.0
        imu.publish(m)

    def outputs_at(ms):
        return [m.position[0] for m in out if to_ns(m.header.stamp) == ms * 1_000_000]

    throttle.publish(Float64(data=1500.0))
    send_setpoint(0, 0.0)
    # re-sent until answered, as the lockstep plant does (topics are not ordered among each
    # other: the sample may come before the throttle)
    probe.wait_until(lambda: sample(0) or outputs_at(0), 60, 'the output of the sample at 0 ms')
    assert outputs_at(0)[0] == 0.0  # error = measured 0 − setpoint 0
    sample(100)  # the stream has only reached 0 ms: the setpoint for 100 ms may still come
    send_setpoint(50, 0.2)  # applies from 50 ms on; the stream has still not reached 100 ms
    send_setpoint(200, 0.5)  # now it has: the value at 100 ms is final, 0.2
    probe.wait_until(lambda: outputs_at(100), 60, 'the output of the sample at 100 ms')
    assert math.isclose(outputs_at(100)[0], -0.2), [m.position[0] for m in out]
