"""Process-level test harness: real node processes on a private DDS domain, waits on conditions.

Every test that starts nodes gets its own ``ROS_DOMAIN_ID`` (leased with a lock file, so
concurrent test runs on one machine never share a domain) and discovery on loopback. Nodes run as
real processes (``python -m bicopter_common.run PKG EXE …``, the same path as ``ros2 run``) in
their own process group, and are always stopped by group: SIGINT, then SIGTERM, then SIGKILL. The
test talks to them through a :class:`GraphProbe`, an rclpy node on its own context that waits for
messages, parameters and services with deadlines instead of sleeps.
"""

import os
from pathlib import Path
import re
import signal
import subprocess
import time

from bicopter_common import services
# the launcher uses these two, so they live in bicopter_common; tests take them from here
from bicopter_common.domains import DomainLease
from bicopter_common.entry import spawn_blocked
from bicopter_common.env import ros_environment
from bicopter_common.run import node_command


def _spawn(popen, *args, **kwargs):
    return popen(*args, **kwargs)


class RosProcess:
    """A node (or any command) started in its own process group with the test's ROS env."""

    def __init__(self, argv, domain_id, log_path, extra_env=None, process_group=None):
        """``process_group``: join that process group (as the children of ``ros2 launch`` share
        the terminal's) instead of starting a new session."""
        env = ros_environment(domain_id=domain_id)
        env.update(extra_env or {})
        self.argv = list(argv)
        self.log_path = Path(log_path)
        self._log = open(self.log_path, 'wb')
        group = ({'start_new_session': True} if process_group is None
                 else {'process_group': process_group})
        # a node executable gets SIGINT blocked until its entry point takes it, as the
        # launcher starts them (bicopter_common.entry): a test's Ctrl-C is never lost nor fatal
        spawn = spawn_blocked if self.argv[1:3] == ['-m', 'bicopter_common.run'] else _spawn
        self.proc = spawn(subprocess.Popen, self.argv, env=env, stdout=self._log,
                          stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, **group)
        self.pid = self.proc.pid
        self.pgid = self.pid if process_group in (None, 0) else process_group

    def alive(self):
        return self.proc.poll() is None

    def output(self):
        """Everything the process printed so far (also after :meth:`stop`)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def signal(self, sig):
        """Send ``sig`` to the whole process group."""
        try:
            os.killpg(self.pgid, sig)
        except ProcessLookupError:
            pass

    def stop(self, timeout=10.0):
        """Stop the group (SIGINT, then SIGTERM, then SIGKILL) and return the exit status."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.proc.poll() is not None:
                break
            self.signal(sig)
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        self.signal(signal.SIGKILL)  # children left in the group
        self._log.close()
        return self.proc.returncode


def wait_until(predicate, timeout, spin=None, what='condition'):
    """Call ``spin()`` (or sleep briefly) until ``predicate()`` is true; raise on timeout."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout:.1f} s waiting for {what}')
        if spin is not None:
            spin()
        else:
            time.sleep(0.01)


class GraphProbe:
    """An rclpy node in the test process, on a private context in the test's domain."""

    def __init__(self, domain_id, name='test_probe'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        os.environ.update(ros_environment(domain_id=domain_id))
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds=0.02):
        self.executor.spin_once(timeout_sec=seconds)

    def wait_until(self, predicate, timeout=20.0, what='condition'):
        return wait_until(predicate, timeout, spin=self.spin, what=what)

    def collect(self, msg_type, topic, qos=None):
        """Subscribe and return the list that incoming messages are appended to."""
        from bicopter_common.qos import SENSOR
        box = []
        self.node.create_subscription(msg_type, topic, box.append, qos or SENSOR)
        return box

    def wait_messages(self, msg_type, topic, count=1, timeout=20.0, qos=None):
        """Collect ``count`` messages on ``topic`` or raise TimeoutError."""
        box = self.collect(msg_type, topic, qos)
        self.wait_until(lambda: len(box) >= count, timeout, what=f'{count} messages on {topic}')
        return box

    def call(self, srv_type, name, request, timeout=10.0):
        """Call a service and return its response."""
        client = self.node.create_client(srv_type, name)
        self.wait_until(client.service_is_ready, timeout, what=f'service {name}')
        try:
            response = services.call(client, request, self._spin_until, timeout)
        finally:
            self.node.destroy_client(client)
        if response is None:
            raise TimeoutError(f'timed out after {timeout:.1f} s waiting for response of {name}')
        return response

    def _spin_until(self, predicate, seconds):
        end = time.monotonic() + seconds
        while not predicate() and time.monotonic() < end:
            self.spin()

    def get_parameters(self, node_name, names, timeout=10.0):
        """``{name: python value}`` of parameters of a remote node."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        resp = self.call(GetParameters, f'{node_name}/get_parameters',
                         GetParameters.Request(names=list(names)), timeout)
        return {n: parameter_value_to_python(v) for n, v in zip(names, resp.values)}

    def set_parameters(self, node_name, values, timeout=10.0):
        """Set parameters of a remote node; return ``[(successful, reason)]``."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        req = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        resp = self.call(SetParameters, f'{node_name}/set_parameters', req, timeout)
        return [(r.successful, r.reason) for r in resp.results]

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class Graph:
    """What a process test holds: a domain, the processes it started, and a probe."""

    def __init__(self, log_dir):
        self.lease = DomainLease()
        self.domain_id = self.lease.domain_id
        self.log_dir = Path(log_dir)
        self.processes = []
        self._probe = None

    @property
    def probe(self):
        if self._probe is None:
            self._probe = GraphProbe(self.domain_id)
        return self._probe

    def start(self, package, executable, *args, extra_env=None):
        """Start a node as ``ros2 run package executable args…`` would."""
        return self.start_command(node_command(package, executable, *args), extra_env=extra_env,
                                  label=f'{package}_{executable}')

    def start_command(self, argv, extra_env=None, label='proc'):
        log = self.log_dir / f'{len(self.processes):02d}_{label}.log'
        proc = RosProcess(argv, self.domain_id, log, extra_env)
        self.processes.append(proc)
        return proc

    def close(self):
        # The probe's participant goes first, while its peers are alive: once they are stopped
        # (or killed, their leases left to expire) its own threads remove them, and a removal
        # racing our teardown is what Fast DDS 2.14's teardown deadlock waits on
        # (eProsima/Fast-DDS#6502, docs/launch.md).
        if self._probe is not None:
            self._probe.close()
        for proc in reversed(self.processes):
            proc.stop()
        self.lease.release()

    def logs(self):
        """All process output, for assertion messages."""
        return '\n'.join(f'--- {p.argv}\n{p.output()[-3000:]}' for p in self.processes)


#: What a clean shutdown never prints: rclpy's FATAL/ERROR log lines, Python tracebacks, a C++
#: exception escaping (``terminate called``), a signal's core dump.
SHUTDOWN_PROBLEM = re.compile(r'\[(FATAL|ERROR)\]|Traceback|terminate called|core dumped|'
                              r'KeyboardInterrupt')


def start_group(commands, domain_id, log_dir):
    """Start ``[(label, argv)]`` in one new process group, as ``ros2 launch`` starts its children
    in the terminal's; return ``{label: RosProcess}`` (the first is the group leader)."""
    procs, group = {}, 0
    for i, (label, argv) in enumerate(commands):
        proc = RosProcess(argv, domain_id, Path(log_dir) / f'{i:02d}_{label}.log',
                          process_group=group)
        group = proc.pgid
        procs[label] = proc
    return procs


def interrupt(procs, second_after=None):
    """Ctrl-C under ``ros2 launch``: SIGINT to the process group of ``procs`` (a
    :func:`start_group` result); with ``second_after`` (s), launch's own SIGINT to each process
    still running that long after."""
    first = next(iter(procs.values()))
    first.signal(signal.SIGINT)
    if second_after is not None:
        time.sleep(second_after)  # the emulated launch's reaction time, not a wait on the graph
        for proc in procs.values():
            if proc.alive():
                try:
                    os.kill(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass


def interrupt_graph(commands, log_dir, second_after=None, timeout=60.0, ready=None,
                    domain_id=None, on_hang=None):
    """Start ``commands`` as :func:`start_group`, wait for ``ready(probe)`` (a
    :class:`GraphProbe` on the graph's domain) to return, :func:`interrupt` the group and wait up
    to ``timeout`` s for every process to end; ``on_hang(label, proc)`` is called for each
    process still running then (e.g. to dump its stacks), before it is killed.

    Returns ``(clean, {label: exit code or None if killed}, [problem lines])``: clean when every
    process exited 0 and none printed a :data:`SHUTDOWN_PROBLEM` line.
    """
    lease = DomainLease() if domain_id is None else None
    domain = lease.domain_id if lease else domain_id
    procs, probe = {}, None
    try:
        procs = start_group(commands, domain, log_dir)
        if ready is not None:
            probe = GraphProbe(domain, name='interrupt_probe')
            ready(probe)
            probe.close()  # before its peers go: see Graph.close
            probe = None
        interrupt(procs, second_after)
        deadline = time.monotonic() + timeout
        for proc in procs.values():
            try:
                proc.proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        codes = {label: p.proc.poll() for label, p in procs.items()}
        for label, proc in procs.items():
            if codes[label] is None and on_hang is not None:
                on_hang(label, proc)
    finally:
        for proc in procs.values():
            proc.stop(timeout=3.0)
        if probe is not None:
            probe.close()
        if lease is not None:
            lease.release()
    problems = [f'{label}: exit {code}' for label, code in codes.items() if code != 0]
    for label, proc in procs.items():
        problems += [f'{label}: {line.strip()}' for line in proc.output().splitlines()
                     if SHUTDOWN_PROBLEM.search(line)]
    return not problems, codes, problems


#: What a Ctrl-C at a random moment of the start-up is tried on, in turn, and the seed of the
#: moments (tests/test_startup.py, benchmarks/bench_shutdown.py --startup)
STARTUP_NODES = (('bicopter_sim', 'plant'), ('bicopter_sim', 'imu'),
                 ('bicopter_estimation', 'attitude_estimator'), ('bicopter_control', 'pid'),
                 ('bicopter_control', 'mixer'))
STARTUP_SEED = 20261225


def interrupt_at(argv, at, domain_id, log_path, timeout=120.0):
    """Start ``argv`` (a :func:`node_command`), send it SIGINT ``at`` s after the start (a
    scripted moment, not a wait on the node) and wait up to ``timeout`` s for it to end.

    Returns ``(exit code or None if it had to be killed, s from the SIGINT to the exit, output)``.
    """
    proc = RosProcess(argv, domain_id, log_path)
    try:
        proc.proc.wait(at)
    except subprocess.TimeoutExpired:
        pass
    t0 = time.monotonic()
    proc.signal(signal.SIGINT)
    try:
        code = proc.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        code = None
    took = time.monotonic() - t0
    proc.stop(timeout=1.0)
    return code, took, proc.output()
