"""The ``publishers`` task: each node says how many subscriptions its publishers have matched
(the writer's own count), and says it as soon as it changes, also while its sim clock stands
still (a held lockstep graph, where the period timer never fires)."""

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from bicopter_common.diagnostics import Diagnostics
from bicopter_common.qos import RELIABLE
from bicopter_testing.harness import GraphProbe


def test_matched_subscriptions_are_reported_at_once_while_sim_time_stands_still(ros_graph):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_graph.domain_id)
    # sim time and no /clock: the node's clock reads 0 and its period timer never fires
    talker = Node('talker', context=ctx,
                  parameter_overrides=[Parameter('use_sim_time', value=True)])
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(talker)
    diagnostics = Diagnostics(talker, period=1.0)
    talker.create_publisher(String, '/chatter_matched', RELIABLE)
    probe = GraphProbe(ros_graph.domain_id)
    reports = []

    def on_diagnostics(msg):
        for s in msg.status:
            if s.name == 'talker: publishers':
                reports.append({kv.key: kv.value for kv in s.values})

    probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, RELIABLE)

    def spin():
        executor.spin_once(timeout_sec=0.01)
        probe.spin(0.01)
    try:
        probe.wait_until(lambda: spin() or any(r.get('/diagnostics') == '1' for r in reports),
                         what='the talker to report its /diagnostics matched to the probe')
        assert reports[-1].get('/chatter_matched') == '0'
        probe.node.create_subscription(String, '/chatter_matched', lambda msg: None, RELIABLE)
        probe.wait_until(lambda: spin() or reports[-1].get('/chatter_matched') == '1',
                         what='the talker to report its new subscription')
        assert diagnostics.matched()['/chatter_matched'] == 1
        assert talker.get_clock().now().nanoseconds == 0  # it was not the period timer
    finally:
        probe.close()
        executor.shutdown()
        talker.destroy_node()
        rclpy.try_shutdown(context=ctx)
