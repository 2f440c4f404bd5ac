"""Executor choice by BICOPTER_EXECUTOR, and node processes that spin idle, deliver and stop."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from std_msgs.msg import String

from bicopter_common import executors
from bicopter_common.env import ros_environment
from bicopter_common.qos import RELIABLE
from bicopter_testing.harness import DomainLease, GraphProbe

KINDS = ['events', 'single']

# --- executor_kind / make_executor ------------------------------------------------------------


def test_kind_defaults_to_events(monkeypatch):
    """Unset or empty BICOPTER_EXECUTOR means the EventsExecutor (present in this rclpy)."""
    from rclpy.experimental import EventsExecutor  # noqa: F401  this rclpy has it
    monkeypatch.delenv(executors.ENV, raising=False)
    assert executors.executor_kind() == 'events'
    monkeypatch.setenv(executors.ENV, '')
    assert executors.executor_kind() == 'events'


@pytest.mark.parametrize('value, kind', [('events', 'events'), ('single', 'single'),
                                         (' Single ', 'single'), ('EVENTS\n', 'events')])
def test_kind_follows_the_variable(monkeypatch, value, kind):
    """The variable picks the kind, case and surrounding blanks ignored."""
    monkeypatch.setenv(executors.ENV, value)
    assert executors.executor_kind() == kind


@pytest.mark.parametrize('value', ['multi', 'event', 'singlethreaded', '1'])
def test_bad_kind_is_value_error_naming_the_variable(monkeypatch, value):
    """An unknown value raises ValueError that names BICOPTER_EXECUTOR and the choices."""
    monkeypatch.setenv(executors.ENV, value)
    with pytest.raises(ValueError, match=executors.ENV) as info:
        executors.executor_kind()
    assert 'events' in str(info.value) and 'single' in str(info.value)


@pytest.fixture
def lease():
    held = DomainLease()
    try:
        yield held
    finally:
        held.release()


@pytest.fixture
def context(lease, monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('kind', KINDS)
def test_make_executor_builds_the_kind_and_spin_ends_with_the_context(monkeypatch, context, kind):
    """make_executor gives the C++ EventsExecutor or SingleThreadedExecutor per kind; spin() ends
    (returning or raising ExternalShutdownException, as node_main expects) once the context shuts.
    """
    from rclpy._rclpy_pybind11 import EventsExecutor  # rclpy.experimental's is a factory
    monkeypatch.setenv(executors.ENV, kind)
    executor = executors.make_executor(context=context)
    assert isinstance(executor, EventsExecutor if kind == 'events' else SingleThreadedExecutor)
    errors = []

    def run():
        try:
            executors.spin(executor, context=context)
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # noqa: B036  report anything to the test thread
            errors.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        assert thread.is_alive()
        context.shutdown()
        thread.join(60.0)  # spin re-checks the context at least once a second
        assert not thread.is_alive(), 'spin() did not return after the context shut down'
        assert not errors, errors
    finally:
        executor.shutdown()


# --- a real node process ---------------------------------------------------------------------

NODE_SCRIPT = '''
from rclpy.node import Node
from std_msgs.msg import String

from bicopter_common.node_main import run_node
from bicopter_common.qos import RELIABLE


class Ticker(Node):
    def __init__(self):
        super().__init__('ticker')
        self.ticks = 0
        self.pub = self.create_publisher(String, 'ticks', RELIABLE)
        self.create_timer(0.01, self.tick)  # 100 Hz

    def tick(self):
        self.ticks += 1
        self.pub.publish(String(data=str(self.ticks)))


run_node(Ticker)
'''

CLK_TCK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """utime + stime of ``pid`` from /proc/<pid>/stat, in seconds."""
    stat = Path(f'/proc/{pid}/stat').read_text()
    fields = stat[stat.rindex(')') + 2:].split()  # after "pid (comm) "; field 3 is fields[0]
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('kind', KINDS)
def test_node_process_delivers_idles_and_stops_cleanly(tmp_path, lease, monkeypatch, kind, sig):
    """A run_node process on each executor publishes at 100 Hz, uses < 50 % of a core (no
    busy-wait) and exits 0 after SIGINT/SIGTERM without a traceback."""
    script = tmp_path / 'ticker.py'
    script.write_text(NODE_SCRIPT)
    env = ros_environment(domain_id=lease.domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env[executors.ENV] = kind
    # The probe sets these in os.environ; monkeypatch puts the originals back afterwards.
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.domain_id))
    out_path, err_path = tmp_path / 'stdout.log', tmp_path / 'stderr.log'
    probe = None
    with open(out_path, 'wb') as out, open(err_path, 'wb') as err:
        proc = subprocess.Popen([sys.executable, str(script)], env=env, stdout=out, stderr=err,
                                stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        def logs():
            return (f'stdout:\n{out_path.read_text(errors="replace")[-2000:]}\n'
                    f'stderr:\n{err_path.read_text(errors="replace")[-2000:]}')

        probe = GraphProbe(lease.domain_id)
        box = probe.collect(String, 'ticks', RELIABLE)
        try:
            probe.wait_until(lambda: len(box) >= 5 or proc.poll() is not None, timeout=20.0,
                             what='5 messages on ticks')
        except TimeoutError:
            pytest.fail(f'no messages from the {kind} node\n{logs()}')
        assert proc.poll() is None, f'node exited with {proc.returncode}\n{logs()}'
        ticks = [int(m.data) for m in box]
        assert ticks == sorted(ticks) and ticks[0] >= 1, ticks

        # CPU while 100 more messages arrive (1 s at 100 Hz; longer on a loaded machine, where
        # the share only gets smaller): a busy-waiting executor would take a whole core.
        want = len(box) + 100
        cpu0, t0 = cpu_seconds(proc.pid), time.monotonic()
        probe.wait_until(lambda: len(box) >= want, timeout=120.0, what='100 more messages')
        cpu1, t1 = cpu_seconds(proc.pid), time.monotonic()
        share = (cpu1 - cpu0) / (t1 - t0)
        assert share < 0.5, f'{kind} node used {share:.0%} of a core while idle-ish\n{logs()}'

        proc.send_signal(sig)
        try:
            code = proc.wait(timeout=60.0)
        except subprocess.TimeoutExpired:
            pytest.fail(f'{kind} node still running 60 s after {sig.name}\n{logs()}')
        assert code == 0, f'{kind} node exited with {code} after {sig.name}\n{logs()}'
        stderr = err_path.read_text(errors='replace')
        assert 'Traceback' not in stderr and 'Exception in' not in stderr, stderr
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(timeout=5.0)
        if probe is not None:
            probe.close()


class _RaisingExecutor:
    """Stands in for an executor whose dispatch fails with pybind11's RuntimeError; optionally
    shuts the context down first, as a signal does."""

    def __init__(self, context, shut_down_first):
        self.context, self.shut_down_first, self.calls = context, shut_down_first, 0

    def spin_until_future_complete(self, future, timeout_sec=None):
        self.calls += 1
        if self.shut_down_first:
            rclpy.try_shutdown(context=self.context)
        raise RuntimeError("Unable to convert call argument '0' to Python object")


@pytest.mark.parametrize('shut_down_first', [True, False])
def test_spin_ends_quietly_on_a_dispatch_error_only_during_shutdown(shut_down_first):
    context = Context()
    rclpy.init(context=context)
    executor = _RaisingExecutor(context, shut_down_first)
    try:
        if shut_down_first:
            executors.spin(executor, context)  # returns: the error was the shutdown
        else:
            with pytest.raises(RuntimeError, match='Unable to convert'):
                executors.spin(executor, context)  # a real error while running is not hidden
        assert executor.calls == 1
    finally:
        rclpy.try_shutdown(context=context)
