"""A lockstep ``bicopter launch`` with a stray publisher on a loop topic ends with an error that
names it, instead of as a success measured on the stray's samples (issue 24: a burst of 10 000
stray ``imu/data_raw`` samples ended ``30.0 s sim … (ended: duration)`` with exit 0 while
``/clock`` stood at 8.18 s)."""

import sys

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from bicopter_common import cdr
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import LOCKSTEP, RELIABLE
from bicopter_common.stamps import to_ns
from bicopter_testing.harness import GraphProbe

PERIOD_NS = 2_800_000


def test_a_lockstep_run_with_a_stray_publisher_ends_with_an_error(ros_graph):  # noqa: F811
    argv = [sys.executable, '-m', 'bicopter_cli.main', 'launch', 'testbed',
            '--duration', '30', '--set', 'attitude_estimator.calibration_time=0.5',
            '--log-dir', str(ros_graph.log_dir / 'run')]
    proc = ros_graph.start_command(argv, label='launch')
    probe = ros_graph.probe
    clocks = probe.collect(Clock, '/clock', RELIABLE)
    stray = GraphProbe(ros_graph.domain_id, 'stray_imu')
    try:
        probe.wait_until(lambda: clocks and to_ns(clocks[-1].clock) >= 1e9, 180,
                         'the run at 1 s of sim time')
        pub = stray.node.create_publisher(Imu, 'imu/data_raw', LOCKSTEP)
        start = to_ns(clocks[-1].clock)
        for k in range(10_000):  # stamped ahead of the plant, as a second vehicle's might be
            if not proc.alive():
                break
            pub.publish(cdr.encode_imu(
                start + (k + 100) * PERIOD_NS, 'imu_link', cdr.IDENTITY_XYZW,
                cdr.ORIENTATION_NOT_PROVIDED, (0.0, 0.0, 0.0), cdr.UNKNOWN_COVARIANCE,
                (0.0, 0.0, 9.81), cdr.UNKNOWN_COVARIANCE))
        probe.wait_until(lambda: not proc.alive(), 120, 'the launcher to end the run')
    except TimeoutError:
        proc.signal(2)
        raise
    finally:
        stray.close()
    out = proc.output()
    assert proc.proc.returncode == 1, out
    errors = [line for line in out.splitlines() if line.startswith('error: ')]
    assert len(errors) == 1, out
    assert errors[0].startswith('error: stray publisher on imu/data_raw: /stray_imu (gid '), out
    assert "is not a node of this run (each loop topic has one publisher, the graph's own)" \
        in errors[0], out
    assert '(ended: stray publisher)' in out and '30.0 s sim' not in out, out
    assert 'Traceback' not in out
