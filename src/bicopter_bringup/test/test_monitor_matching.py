"""A held lockstep plant is released only once every launched publisher has matched every
subscription the launcher sees, by the publishers' own counts: a subscription in the launcher's
graph may not be matched by the writer yet, and a message published before that never reaches it
(issue 13: under load the recorder missed the first ``/imu/data_raw`` sample)."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

from bicopter_bringup.launcher import _Monitor
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import LOCKSTEP
from bicopter_testing.harness import GraphProbe, wait_until


def report(monitor, node, counts):
    monitor._on_diagnostics(DiagnosticArray(status=[DiagnosticStatus(
        name=f'{node}: publishers',
        values=[KeyValue(key=k, value=str(v)) for k, v in counts.items()])]))


def test_the_plant_is_held_until_the_writers_report_every_reader_matched(ros_graph):  # noqa: F811
    monitor = _Monitor(ros_graph.domain_id, 'lockstep')  # subscribes to attitude and sim/state
    plant = GraphProbe(ros_graph.domain_id, 'plant')
    plant.node.create_publisher(Vector3Stamped, 'attitude', LOCKSTEP)
    plant.node.create_publisher(Odometry, 'sim/state', LOCKSTEP)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    plant.node.create_publisher(Vector3Stamped, 'attitude_fast', best_effort)
    reader = GraphProbe(ros_graph.domain_id, 'reader')
    reader.node.create_subscription(Vector3Stamped, 'attitude', lambda msg: None, LOCKSTEP)
    # a reliable reader cannot match a best-effort writer: it is not waited for
    reader.node.create_subscription(Vector3Stamped, 'attitude_fast', lambda msg: None, LOCKSTEP)
    n = monitor.node

    def seen():
        monitor.spin(0.01)
        return ('plant' in n.get_node_names()
                and len(n.get_subscriptions_info_by_topic('/attitude')) == 2
                and n.get_subscriptions_info_by_topic('/attitude_fast')
                and n.count_publishers('/attitude_fast') and n.count_publishers('/sim/state'))
    try:
        wait_until(seen, 30.0, what="the monitor's graph to hold both ends")
        assert monitor.not_ready({'plant'}, recording=False).startswith(
            'no publishers report on /diagnostics yet from plant')
        # the monitor sees the reader; the writer has matched only the monitor so far
        report(monitor, 'plant', {'/attitude': 1, '/sim/state': 1, '/attitude_fast': 0})
        assert monitor.not_ready({'plant'}, recording=False) == (
            'publishers not matched to every subscription yet: plant /attitude (1 of 2)')
        report(monitor, 'plant', {'/attitude': 2, '/sim/state': 1, '/attitude_fast': 0})
        assert monitor.not_ready({'plant'}, recording=False) == ''
    finally:
        reader.close()
        plant.close()
        monitor.close()
