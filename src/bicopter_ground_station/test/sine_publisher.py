"""A stand-in for the vehicle in page tests: attitude, IMU, truth, PID outputs, actuators as sines.

``python sine_publisher.py [--ros-args -p rate:=357.0]`` publishes at ``rate`` Hz (default 100) on
the interface table's topics (sensor QoS) until SIGINT; values move so a plot that receives them
visibly moves.
"""

import math

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from bicopter_common.node_main import run_node
from bicopter_common.qos import SENSOR
from rclpy.node import Node


class SinePublisher(Node):
    def __init__(self):
        super().__init__('sine_publisher')
        self.att = self.create_publisher(Vector3Stamped, 'attitude', SENSOR)
        self.imu = self.create_publisher(Imu, 'imu/data_raw', SENSOR)
        self.state = self.create_publisher(Odometry, 'sim/state', SENSOR)
        self.act = self.create_publisher(JointState, 'actuators/command', SENSOR)
        self.control = {axis: self.create_publisher(JointState, f'control/{axis}', SENSOR)
                        for axis in ('roll', 'pitch', 'yaw')}
        rate = self.declare_parameter('rate', 100.0).value
        self.create_timer(1.0 / rate, self.tick)

    def tick(self):
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        stamp = now.to_msg()
        roll, pitch = 0.1 * math.sin(2.0 * t), 0.05 * math.cos(1.3 * t)
        a = Vector3Stamped()
        a.header.stamp = stamp
        a.vector.x, a.vector.y, a.vector.z = roll, pitch, 0.02 * t % 1.0
        self.att.publish(a)
        imu = Imu()
        imu.header.stamp, imu.header.frame_id = stamp, 'imu_link'
        imu.orientation_covariance[0] = -1.0
        imu.angular_velocity.x = 0.2 * math.cos(2.0 * t)
        imu.linear_acceleration.z = 9.81 + 0.1 * math.sin(5.0 * t)
        self.imu.publish(imu)
        o = Odometry()
        o.header.stamp, o.header.frame_id = stamp, 'world'
        o.pose.pose.orientation.w = math.cos(roll / 2)
        o.pose.pose.orientation.x = math.sin(roll / 2)
        self.state.publish(o)
        j = JointState()
        j.header.stamp = stamp
        j.name = ['motor_left', 'motor_right', 'servo_left', 'servo_right']
        j.effort = [1400 + 50 * math.sin(t), 1400 - 50 * math.sin(t), 1500.0, 1500.0]
        self.act.publish(j)
        for k, (axis, pub) in enumerate(self.control.items()):
            c = JointState(name=[axis], position=[0.01 * k], effort=[100.0 * math.sin(t + k)])
            c.header.stamp = stamp
            pub.publish(c)


def main():
    run_node(SinePublisher)


if __name__ == '__main__':
    main()
