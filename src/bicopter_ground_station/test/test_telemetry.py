"""Core of the page's data: buffers, rates, conversions, per-client frames (no ROS graph)."""

import math

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import BatteryState, Imu, JointState
from std_msgs.msg import Float64

from bicopter_ground_station import telemetry
from bicopter_ground_station.telemetry import Telemetry, TopicBuffer, default_streams


def make_telemetry():
    types = {'geometry_msgs/msg/Vector3Stamped': Vector3Stamped,
             'nav_msgs/msg/Odometry': Odometry, 'sensor_msgs/msg/Imu': Imu,
             'sensor_msgs/msg/JointState': JointState, 'std_msgs/msg/Float64': Float64,
             'sensor_msgs/msg/BatteryState': BatteryState}
    return Telemetry(default_streams(), lambda cls, data: deserialize_message(data, cls), types)


def attitude(sec, roll, pitch, yaw):
    m = Vector3Stamped()
    m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(round((sec % 1) * 1e9))
    m.vector.x, m.vector.y, m.vector.z = roll, pitch, yaw
    return m


def test_rate_counts_receipts_in_the_window():
    buf = TopicBuffer('attitude', Vector3Stamped)
    for k in range(101):
        buf.put(b'x', now=10.0 + k * 0.01)
    assert math.isclose(buf.rate(now=11.0), 100.0, rel_tol=0.02)
    assert buf.rate(now=20.0) == 0.0  # silent for longer than the window


def test_frame_sends_each_sample_once_in_degrees():
    tel = make_telemetry()
    tel.buffers['attitude'].put(serialize_message(attitude(3.5, math.radians(10), 0.0, -0.5)))
    seen = {}
    first = tel.frame(seen)
    t, roll, pitch, yaw = first['series']['attitude']
    assert t == 3.5 and math.isclose(roll, 10.0) and pitch == 0.0
    assert math.isclose(yaw, math.degrees(-0.5), abs_tol=1e-3)
    assert 'attitude' not in tel.frame(seen)['series']  # nothing new for this client
    assert 'attitude' in tel.frame({})['series']  # a second client gets its own copy


def test_one_topic_feeds_several_plots():
    tel = make_telemetry()
    imu = Imu()
    imu.angular_velocity.x = math.radians(30.0)
    imu.linear_acceleration.z = 9.81
    tel.buffers['imu/data_raw'].put(serialize_message(imu))
    series = tel.frame({})['series']
    assert math.isclose(series['gyro'][1], 30.0)
    assert math.isclose(series['accel'][3], 9.81)


def test_ground_truth_quaternion_becomes_roll_pitch_yaw():
    o = Odometry()
    half = math.radians(20.0) / 2
    o.pose.pose.orientation.w, o.pose.pose.orientation.y = math.cos(half), math.sin(half)
    _, roll, pitch, yaw = telemetry.odometry_points(o)
    assert math.isclose(pitch, 20.0, abs_tol=1e-6) and abs(roll) < 1e-6 and abs(yaw) < 1e-6


def test_actuator_names_are_looked_up_not_assumed_in_order():
    j = JointState(name=['servo_left', 'motor_right', 'motor_left'],
                   effort=[1510.0, 1300.0, 1200.0])
    assert telemetry.joint_efforts(j, telemetry.MOTORS)[1:] == [1200.0, 1300.0]
    assert telemetry.joint_efforts(j, telemetry.SERVOS)[1:] == [1510.0, None]


def test_undecodable_sample_is_counted_not_raised():
    tel = make_telemetry()
    tel.buffers['attitude'].put(b'\x00\x01garbage')
    frame = tel.frame({})
    assert 'attitude' not in frame['series']
    assert tel.bad_samples == 1
    assert frame['rates']['attitude'] >= 0.0


def test_rate_counts_published_messages_between_sparse_takes():
    buf = TopicBuffer('imu/data_raw', Imu)
    # taken 30 times a second from a depth-1 subscription of a 357 Hz topic
    for k in range(31):
        buf.put(b'x', now=5.0 + k / 30.0, sequence=1000 + round(k * 357 / 30))
    assert math.isclose(buf.rate(now=6.0), 357.0, rel_tol=0.01)
    buf.put(b'x', now=6.01, sequence=3)  # the publisher restarted: start over
    buf.put(b'x', now=6.51, sequence=3 + 178)
    assert math.isclose(buf.rate(now=6.51), 356.0, rel_tol=0.01)


def test_aircraft_signs_mirror_pitch_and_yaw_only():
    tel = make_telemetry()
    tel.buffers['attitude'].put(serialize_message(attitude(1.0, 0.1, 0.2, 0.3)))
    flu = tel.frame({})['series']['attitude']
    aircraft = tel.frame({}, signs='aircraft')['series']['attitude']
    assert aircraft[:2] == flu[:2]
    assert aircraft[2:] == [-flu[2], -flu[3]]
