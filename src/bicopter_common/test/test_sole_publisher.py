"""The sole-publisher check in one process: a node watching a loop topic sees a second publisher
(another node, even one of the same name), names both, tells its owner at once, and says so
after it has gone."""

from types import SimpleNamespace

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import Imu

from bicopter_common.diagnostics import ERROR, OK, WARN, Diagnostics
from bicopter_common.qos import SENSOR
from bicopter_common.sole_publisher import (
    TASK, SolePublisherCheck, crowded_reason, endpoint_text, gid_text)
from bicopter_testing.harness import GraphProbe


def test_texts():
    assert gid_text(bytes([1, 15, 0xab, 0])) == '01.0f.ab.00'
    info = SimpleNamespace(node_name='imu', node_namespace='/', endpoint_gid=[1, 2])
    assert endpoint_text(info) == '/imu (gid 01.02)'
    info.node_namespace = '/uav2'
    assert endpoint_text(info) == '/uav2/imu (gid 01.02)'
    info.node_name = '_NODE_NAME_UNKNOWN_'
    assert endpoint_text(info) == 'a node not known yet (gid 01.02)'
    line = crowded_reason('imu/data_raw', 2, ['/imu (gid 01)', '/imu (gid 02)'], 41)
    assert line == ("imu/data_raw has 2 publishers (/imu (gid 01), /imu (gid 02)); a loop topic "
                    "has one, the graph's own: a second vehicle or a stray node on "
                    "ROS_DOMAIN_ID 41?")


def test_a_second_publisher_is_seen_named_and_remembered(ros_graph):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_graph.domain_id)
    node = Node('estimator', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    sub = node.create_subscription(Imu, 'imu/data_raw', lambda msg: None, SENSOR)
    changes = []
    diagnostics = Diagnostics(node)
    check = SolePublisherCheck(node, diagnostics, (), {'imu/data_raw': sub},
                               on_change=changes.append)
    ours, theirs = GraphProbe(ros_graph.domain_id, 'imu'), GraphProbe(ros_graph.domain_id, 'imu')

    def until(condition, what):
        ours.wait_until(lambda: executor.spin_once(timeout_sec=0.01) or condition(), 30, what)
    try:
        assert check.topics == ('imu/data_raw',)
        ours.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        until(lambda: node.count_publishers('imu/data_raw') == 1, 'the first publisher')
        check.check()
        assert check.status()[:2] == (OK, 'at most one publisher on imu/data_raw')
        assert changes == []

        pub = theirs.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        until(lambda: check.crowded and check.reason().count('/imu (gid ') == 2,
              'the second publisher, named')
        level, message, values = check.status()
        assert level == ERROR and message.startswith('imu/data_raw has 2 publishers (/imu (gid ')
        assert values == {'imu/data_raw': 2}
        assert changes and changes[0].startswith('imu/data_raw has 2 publishers')

        theirs.node.destroy_publisher(pub)
        until(lambda: not check.crowded, 'the second publisher gone')
        assert changes[-1] == ''
        level, message, _ = check.status()
        assert level == WARN and message.startswith(
            'one publisher on each again; earlier more than one on imu/data_raw: '), message
        assert [s.name for s in diagnostics.statuses()][0] == f'estimator: {TASK}'
    finally:
        theirs.close()
        ours.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
