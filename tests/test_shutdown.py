"""Ctrl-C under ``ros2 launch`` ends every node of the graph with exit 0 and no error line.

``ros2 launch`` starts its nodes in the terminal's process group: Ctrl-C sends SIGINT to all of
them, and launch sends each its own SIGINT a moment later. Emulated here without ros2launch
(:func:`bicopter_testing.harness.interrupt_graph`): the test-bed profile's nodes in one process
group, interrupted once the loop runs. Three interrupts here; ``benchmarks/bench_shutdown.py``
runs the 20-interrupt bar.
"""

import pytest
from geometry_msgs.msg import Vector3Stamped

from bicopter_bringup.launcher import plan
from bicopter_testing.harness import interrupt_graph


@pytest.mark.timeout(1200)  # eight processes start slowly on a loaded machine
@pytest.mark.parametrize('clock, second_after', [('lockstep', None), ('lockstep', 0.0),
                                                  ('realtime', 0.25)],
                         ids=['one SIGINT', 'second SIGINT at once', 'second after 0.25 s'])
def test_ctrl_c_under_launch_ends_every_node_cleanly(tmp_path, clock, second_after):
    _, _, commands = plan('testbed', clock=clock, duration=1e6, cpus='all')

    def loop_closed(probe):
        probe.wait_messages(Vector3Stamped, 'attitude', timeout=900.0)

    clean, codes, problems = interrupt_graph(commands, tmp_path, second_after=second_after,
                                             timeout=60.0, ready=loop_closed)
    assert clean, '\n'.join(problems[:20])
    assert set(codes.values()) == {0}, codes


@pytest.mark.timeout(1200)
def test_ctrl_c_ends_the_serial_bridge_and_the_virtual_board_cleanly(tmp_path):
    """The bridge spins its own multi-threaded executor, the virtual board is a plain process:
    both take the interrupt as every node does."""
    from sensor_msgs.msg import Imu

    from bicopter_common.qos import SENSOR
    _, _, commands = plan('board', duration=1e6, cpus='all')

    def board_up(probe):
        probe.wait_messages(Imu, 'imu/data_raw', qos=SENSOR, timeout=900.0)

    clean, codes, problems = interrupt_graph(commands, tmp_path, second_after=0.25,
                                             timeout=60.0, ready=board_up)
    assert clean, '\n'.join(problems[:20])
    assert set(codes.values()) == {0}, codes
