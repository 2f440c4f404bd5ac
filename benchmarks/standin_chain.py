"""Zero-work stand-ins for the loop's nodes: same processes, topics, message types and QoS, no
computation. ``bench_graph.py`` runs them as the floor of rclpy + Fast DDS.

    python benchmarks/standin_chain.py plant [--period 0.0028] [--substeps 4]
    python benchmarks/standin_chain.py imu | estimator | mixer | setpoint
    python benchmarks/standin_chain.py pid roll|pitch|yaw

plant: a wall-clock timer publishes ``substeps`` ``sim/imu_ideal`` (stamped now), ``sim/state``
and ``sim/actuators`` per period and subscribes ``actuators/command``; imu: relays the last
``sim/imu_ideal`` of a period as ``imu/data_raw``; estimator: ``imu/data_raw`` → ``imu/data`` +
``attitude``; pid: ``imu/data`` → ``control/<axis>`` + terms, also subscribing the setpoint
topics; mixer: the three outputs of one stamp → ``actuators/command``, also subscribing
``imu/data`` and ``setpoint/throttle``; setpoint: ``setpoint/attitude`` and ``setpoint/throttle``
(reliable) at 50 Hz. Stamps are copied, as in the real graph. Every node runs on
:func:`bicopter_common.executors.make_executor`, as the real nodes do, and passes rclpy message
objects, as a plain rclpy node would; the real graph sends its hot topics as CDR bytes
(:mod:`bicopter_common.cdr`), which is part of what the comparison measures.
"""

import argparse
import sys

import rclpy
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from bicopter_common.executors import make_executor, spin
from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_common.stamps import to_ns


def plant(node, args):
    pubs = (node.create_publisher(Imu, 'sim/imu_ideal', SENSOR),
            node.create_publisher(Odometry, 'sim/state', SENSOR),
            node.create_publisher(JointState, 'sim/actuators', SENSOR))
    node.create_subscription(JointState, 'actuators/command', lambda m: None, SENSOR)
    imu, state, act = Imu(), Odometry(), JointState()
    act.name = ['servo_left', 'servo_right', 'motor_left', 'motor_right']

    def tick():
        stamp = node.get_clock().now().to_msg()
        for _ in range(args.substeps):
            imu.header.stamp = stamp
            pubs[0].publish(imu)
        state.header.stamp = act.header.stamp = stamp
        pubs[1].publish(state)
        pubs[2].publish(act)
    node.create_timer(args.period, tick)


def imu(node, args):
    pub = node.create_publisher(Imu, 'imu/data_raw', SENSOR)
    last = [None]

    def on(msg):
        s = to_ns(msg.header.stamp)
        if s != last[0]:  # one sample per period: the first of the tick's substep messages
            last[0] = s
            pub.publish(msg)
    node.create_subscription(Imu, 'sim/imu_ideal', on, SENSOR)


def estimator(node, args):
    pub = node.create_publisher(Imu, 'imu/data', SENSOR)
    pub_att = node.create_publisher(Vector3Stamped, 'attitude', SENSOR)
    att = Vector3Stamped()

    def on(msg):
        pub.publish(msg)
        att.header = msg.header
        pub_att.publish(att)
    node.create_subscription(Imu, 'imu/data_raw', on, SENSOR)


def pid(node, args):
    pub = node.create_publisher(JointState, f'control/{args.axis}', SENSOR)
    pub_terms = node.create_publisher(Vector3Stamped, f'control/{args.axis}/terms', SENSOR)
    out, terms = JointState(), Vector3Stamped()
    out.name = [args.axis]
    out.position = [0.0]
    out.effort = [0.0]

    def on(msg):
        out.header = terms.header = msg.header
        pub.publish(out)
        pub_terms.publish(terms)
    node.create_subscription(Imu, 'imu/data', on, SENSOR)
    node.create_subscription(Vector3Stamped, 'setpoint/attitude', lambda m: None, RELIABLE)
    node.create_subscription(Float64, 'setpoint/throttle', lambda m: None, RELIABLE)


def mixer(node, args):
    pub = node.create_publisher(JointState, 'actuators/command', SENSOR)
    pending = {}
    out = JointState()
    out.name = ['motor_left', 'motor_right', 'servo_left', 'servo_right']
    out.effort = [1000.0, 1000.0, 1500.0, 1500.0]

    def on(axis, msg):
        s = to_ns(msg.header.stamp)
        got = pending.setdefault(s, set())
        got.add(axis)
        if len(got) == 3:
            for k in [k for k in pending if k <= s]:
                del pending[k]
            out.header = msg.header
            pub.publish(out)
        elif len(pending) > 32:
            del pending[min(pending)]
    for axis in ('roll', 'pitch', 'yaw'):
        node.create_subscription(JointState, f'control/{axis}',
                                 lambda m, a=axis: on(a, m), SENSOR)
    node.create_subscription(Imu, 'imu/data', lambda m: None, SENSOR)
    node.create_subscription(Float64, 'setpoint/throttle', lambda m: None, RELIABLE)


def setpoint(node, args):
    pub_att = node.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    pub_thr = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
    att, thr = Vector3Stamped(), Float64()

    def tick():
        att.header.stamp = node.get_clock().now().to_msg()
        pub_att.publish(att)
        pub_thr.publish(thr)
    node.create_timer(0.02, tick)


ROLES = {'plant': plant, 'imu': imu, 'estimator': estimator, 'pid': pid, 'mixer': mixer,
         'setpoint': setpoint}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('role', choices=sorted(ROLES))
    p.add_argument('axis', nargs='?', default='roll', choices=('roll', 'pitch', 'yaw'))
    p.add_argument('--period', type=float, default=0.0028)
    p.add_argument('--substeps', type=int, default=4)
    args = p.parse_args(argv)
    rclpy.init()
    name = f'pid_{args.axis}' if args.role == 'pid' else args.role
    node = Node(f'standin_{name}')
    ROLES[args.role](node, args)
    ex = make_executor()
    ex.add_node(node)
    try:
        spin(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
