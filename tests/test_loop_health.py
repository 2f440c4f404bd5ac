"""Loop health through ``bicopter launch`` beside busy loops (``python3 -c 'while True: pass'``,
started once the graph runs: how long a loaded start-up takes is not the matter here).

* real time beside two busy loops: the mixer's ``loop health`` agrees with what the plant itself
  received (issue 24: the mixer sent 111–255 of its 357 commands/s and said OK, "armed"), and the
  summary and ``--strict`` follow it. How degraded the loop gets is the machine's matter; the
  test asserts that the report tells it, either way.
* lockstep with a plan the loop cannot meet (``mixer.loop_period`` half the IMU period: half the
  samples it expects never come): the summary marks the run degraded with its figures and
  ``--strict`` exits 1, however loaded the machine (lockstep judges by the stamps).
"""

import contextlib
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE

BUSY = [sys.executable, '-c', 'while True: pass']


@contextlib.contextmanager
def busy_loops(n):
    procs = [subprocess.Popen(BUSY) for _ in range(n)]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def _launch(graph, label, *args):
    argv = [sys.executable, '-m', 'bicopter_cli.main', 'launch', 'testbed', '--strict',
            '--set', 'attitude_estimator.calibration_time=0.5', '--log-dir',
            str(graph.log_dir / label), *args]
    return graph.start_command(argv, label=label)


def _wait_end(graph, proc, busy, timeout=400):
    """Wait for the graph to run, then for the run to end with ``busy`` busy loops beside it."""
    probe = graph.probe
    try:
        probe.wait_until(lambda: 'graph running' in proc.output() or not proc.alive(), timeout,
                         'the graph running')
        with busy_loops(busy):
            probe.wait_until(lambda: not proc.alive(), timeout, 'the launcher to end the run')
    except TimeoutError:
        proc.signal(2)
        raise
    return proc.output()


def test_a_real_time_run_beside_busy_loops_reports_its_loop(ros_graph):  # noqa: F811
    latest = {}

    def on_diag(msg):
        for st in msg.status:
            latest[st.name] = {kv.key: kv.value for kv in st.values}
    ros_graph.probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, RELIABLE)
    proc = _launch(ros_graph, 'realtime', '--clock', 'realtime', '--duration', '8')
    out = _wait_end(ros_graph, proc, busy=2)
    health = latest.get('mixer: loop health')
    plant = latest.get('plant: actuator commands')
    stepping = latest.get('plant: stepping')
    assert health and plant and stepping, (sorted(latest), out)
    print(f'mixer loop health: {health}\nplant: {plant}, {stepping}')
    summary = [line for line in out.splitlines() if line.startswith('loop degraded')]
    # the plant's own count of the commands it received, per period it stepped (held
    # re-sends included: they only flatter the loop)
    received = int(plant['commands']) / max(1, int(stepping['steps']))
    if received < 0.8:  # a fifth of the periods without a command: that is not "in plan"
        assert health['worst'] != 'OK' and summary, (received, health, out)
    if summary:  # what the launcher saw last, the probe saw too (or a later report)
        assert health['worst'] != 'OK', (health, out)
    assert proc.proc.returncode == (1 if summary else 0), out
    if summary:
        assert summary[0].startswith(f'loop degraded (mixer: loop health, worst '
                                     f'{health["worst"]}): out of plan '), out
        assert 'error: --strict: the loop ran out of plan' in out
    assert 'Traceback' not in out


def test_strict_ends_a_degraded_lockstep_run_non_zero(ros_graph):  # noqa: F811
    proc = _launch(ros_graph, 'lockstep', '--duration', '4', '--set', 'mixer.loop_period=0.0014')
    out = _wait_end(ros_graph, proc, busy=2)
    assert proc.proc.returncode == 1, out
    summary = [line for line in out.splitlines() if line.startswith('loop degraded')]
    assert len(summary) == 1, out
    assert ' % of 714.3 Hz, missed 50.0 %, saturated 0.0 %' in summary[0], out
    assert 'latency' not in summary[0]  # lockstep: the clock is the stamps
    assert '(ended: duration)' in out and 'error: --strict: the loop ran out of plan' in out
    assert 'Traceback' not in out
