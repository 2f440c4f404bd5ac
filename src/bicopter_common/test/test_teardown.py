"""The teardown bound (:mod:`bicopter_common.teardown`): a step stuck in the middleware holding the
GIL, as in Fast DDS 2.14's deadlock (eProsima/Fast-DDS#6502), ends the process with the status of
a clean stop and one true line, also on a busy machine; a teardown that is slow but moving is
never cut."""

import subprocess
import sys

from std_msgs.msg import String

from bicopter_common.node_main import TEARDOWN_CUT
from bicopter_common.qos import RELIABLE

# a step blocks in C with the GIL held (a PyDLL call does not release it), as rclpy's destroy
# calls do inside the deadlock; close(), the node's own shutdown, has run before
NODE = '''
import ctypes, sys
from rclpy.node import Node
from std_msgs.msg import String
from bicopter_common.node_main import run_node
from bicopter_common.qos import RELIABLE

HOLD_S = float(sys.argv[1])  # each publisher's destruction holds the GIL this long
STUCK = sys.argv[2] == "stuck"  # and the node's own destruction for good


class Slow(Node):
    def __init__(self):
        super().__init__("slow")
        self.pubs = [self.create_publisher(String, f"chatter{i}", RELIABLE) for i in range(4)]
        self.create_timer(0.05, lambda: self.pubs[0].publish(String(data="hi")))

    def close(self):
        print("closed", flush=True)

    def destroy_publisher(self, pub):
        ctypes.PyDLL(None).usleep(int(HOLD_S * 1e6))
        return super().destroy_publisher(pub)

    def destroy_node(self):
        if STUCK:
            ctypes.PyDLL(None).sleep(600)
        super().destroy_node()


run_node(Slow)
'''


def _run(ros_graph, hold_s, stuck):
    proc = ros_graph.start_command([sys.executable, '-c', NODE, str(hold_s),
                                    'stuck' if stuck else 'moving'], label='slow')
    ros_graph.probe.wait_messages(String, 'chatter0', qos=RELIABLE)
    return proc.stop(timeout=120.0), proc.output()


def test_a_step_stuck_holding_the_gil_ends_the_process_with_status_0_and_one_true_line(
        ros_graph):
    status, out = _run(ros_graph, 0.0, stuck=True)
    assert status == 0, out
    line = next(x for x in out.splitlines() if TEARDOWN_CUT in x)
    assert out.index('closed') < out.index(line)
    assert line.startswith('[WARN] [slow]: teardown step "slow: destroy the node" not done '
                           'after '), line
    assert 'stuck' in line and 'starved of CPU' in line and 'exiting with status 0' in line


def test_a_teardown_slow_but_moving_is_not_cut(ros_graph):
    # 4 publishers × 1.5 s: 6 s in all, longer than one step's bound, but each step ends
    status, out = _run(ros_graph, 1.5, stuck=False)
    assert status == 0, out
    assert 'closed' in out and TEARDOWN_CUT not in out, out


def test_the_bound_holds_beside_busy_loops(ros_graph):
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(4)]
    try:
        status, out = _run(ros_graph, 0.0, stuck=True)
    finally:
        for p in busy:
            p.kill()
            p.wait()
    assert status == 0, out
    assert '[WARN] [slow]: teardown step "slow: destroy the node" not done' in out, out
