"""A teardown stuck in the middleware, holding the GIL as Fast DDS 2.14's deadlock does
(eProsima/Fast-DDS#6502), no longer keeps a stopped node's process alive: it ends with the status
of a clean stop and one line that says what was cut short."""

import sys

from std_msgs.msg import String

from bicopter_common.qos import RELIABLE

# destroy_node blocks in C with the GIL held (a PyDLL call does not release it), as rclpy's
# destroy calls do inside the deadlock; close(), the node's own shutdown, has run before
STUCK = '''
import ctypes
from rclpy.node import Node
from std_msgs.msg import String
from bicopter_common.node_main import run_node
from bicopter_common.qos import RELIABLE


class Stuck(Node):
    def __init__(self):
        super().__init__("stuck")
        pub = self.create_publisher(String, "chatter", RELIABLE)
        self.create_timer(0.05, lambda: pub.publish(String(data="hi")))

    def close(self):
        print("closed", flush=True)

    def destroy_node(self):
        ctypes.PyDLL(None).sleep(600)


run_node(Stuck)
'''


def test_a_teardown_stuck_holding_the_gil_ends_with_status_0_and_one_line(ros_graph):
    proc = ros_graph.start_command([sys.executable, '-c', STUCK], label='stuck')
    ros_graph.probe.wait_messages(String, 'chatter', qos=RELIABLE)
    assert proc.stop(timeout=60.0) == 0, proc.output()
    out = proc.output()
    assert out.index('closed') < out.index('[WARN] [stuck]: rclpy teardown not done 3 s after '
                                           'the node stopped'), out
    assert 'exiting with status 0 without it' in out
