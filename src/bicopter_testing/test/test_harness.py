"""The process harness itself: a private domain, messages across processes, clean stops."""

import sys

from std_msgs.msg import String

from bicopter_common.qos import RELIABLE

# a talker as every node of the project runs: through run_node, whose signal handling ends it
# with 0 on SIGINT at any moment (a plain rclpy.spin script exits 1 when the SIGINT comes while
# rclpy is shutting down, seen once at load 13)
TALKER = '''
from rclpy.node import Node
from std_msgs.msg import String
from bicopter_common.node_main import run_node
from bicopter_common.qos import RELIABLE


def talker():
    n = Node("talker")
    pub = n.create_publisher(String, "chatter", RELIABLE)
    n.create_timer(0.05, lambda: pub.publish(String(data="hi")))
    return n


run_node(talker)
'''


def test_messages_cross_processes_and_stop_is_clean(ros_graph):
    proc = ros_graph.start_command([sys.executable, '-c', TALKER], label='talker')
    msgs = ros_graph.probe.wait_messages(String, 'chatter', count=3, qos=RELIABLE)
    assert msgs[0].data == 'hi'
    assert proc.stop() == 0
    assert not proc.alive()


def test_domains_are_private(ros_graph, tmp_path):
    from bicopter_testing.harness import DomainLease
    other = DomainLease()
    try:
        assert other.domain_id != ros_graph.domain_id
    finally:
        other.release()
