"""The launcher: start a profile's nodes, each its own process, watch the run, stop them all.

Python API (``bicopter launch`` and ``bicopter experiment`` call it)::

    from bicopter_bringup.launcher import launch
    result = launch('testbed', wind_knots=8, duration=30, seed=1, clock='lockstep')
    print(result.rmse_deg['estimate_vs_setpoint'])   # {'roll': …, 'pitch': …}

Every node runs as ``python -m bicopter_common.run PKG EXE --ros-args …`` in its own process
group with :func:`bicopter_common.env.ros_environment` (discovery on loopback, a domain id).
The run ends when ``duration`` seconds have passed (sim time from 0 in lockstep, by the plant's
``/clock``; wall time since the first attitude sample in real time), on Ctrl-C / SIGTERM, when a
node exits early, in lockstep when the run has stalled (the plant reports ERROR on
``/diagnostics`` after its ``stall_timeout_s`` without a step; or no attitude sample comes for
:data:`STALL_BACKSTOP` times that, the plant itself silent), or when a topic the run measures or
the loop runs on has a publisher that is not the graph's own (a second vehicle or a stray node on
the domain: :func:`stray_publishers`): then ``result.error`` says why in one line and the CLI
exits non-zero. All groups are stopped with SIGINT, then SIGTERM, then SIGKILL. A monitor node in
this process records ``attitude`` (the estimate), ``sim/state`` (ground truth) and
``setpoint/attitude`` and computes the roll and pitch RMSE over the run, leaving out the first
``rmse_skip`` seconds (arming, spin-up); in lockstep it counts only the estimates stamped on the
plant's own timeline (the stamps of its ``sim/state``). It also keeps the mixer's ``loop health``
report: a run whose loop was out of plan says so in its summary, with the figures
(``result.degraded``; ``bicopter launch --strict`` then exits non-zero).
"""

from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import signal
import subprocess
import tempfile
import threading
import time

import numpy as np

from bicopter_common import affinity, cdr
from bicopter_common.diagnostics import PUBLISHERS_TASK
from bicopter_common.entry import spawn_blocked
from bicopter_common.env import ros_environment
from bicopter_common.params import ConfigError
from bicopter_common.sole_publisher import LOOP_TOPICS, TASK as PUBLISHERS_CHECK_TASK, \
    UNKNOWN_NODE, crowded_reason, endpoint_text
from bicopter_common.stamps import to_ns
from bicopter_common.run import node_command
from bicopter_control.setpoints import Schedule
from bicopter_common.rotations import quat_to_rpy

from .kernels import ensure_compiled
from .profiles import CLOCKS, load_profile, node_arguments


@dataclass
class RunResult:
    """What a run measured. Angles in degrees; ``samples`` = attitude samples in the window."""

    profile: str
    clock: str
    wind_knots: float
    seed: int
    duration: float
    rmse_deg: dict = field(default_factory=dict)
    samples: int = 0
    sim_time: float = 0.0
    wall_time: float = 0.0
    sim_per_wall: float = 0.0  # simulated s per wall s from the first to the last sample
    exit_codes: dict = field(default_factory=dict)
    stopped_by: str = ''
    log_dir: str = ''
    failed_node: str = ''
    error: str = ''  # why the run failed although no node exited (a stall, a stray publisher)
    series: dict = field(default_factory=dict)
    cpus: str = ''  # BICOPTER_CPUS of the loop processes ('' = unpinned)
    health: dict = field(default_factory=dict)  # the mixer's last 'loop health' values
    off_timeline: int = 0  # lockstep: estimates stamped where the plant has no step (left out)
    window_s: tuple = ()   # (start, end) of the RMSE, s after the first attitude sample

    @property
    def ok(self):
        return not self.failed_node and not self.error and self.samples > 0

    @property
    def degraded(self):
        """'' if the loop held its plan all run (or reports no health), else one line with the
        run's figures from the mixer's ``loop health`` (docs/control.md)."""
        return degraded_line(self.health)

    def summary(self):
        """Human-readable lines: RMSE table and how the run ended."""
        lines = [f'profile {self.profile}, {self.clock}, wind {self.wind_knots:g} kn, seed '
                 f'{self.seed}: {self.sim_time:.1f} s sim in {self.wall_time:.1f} s wall, '
                 f'{self.samples} attitude samples (ended: {self.stopped_by})']
        labels = {'estimate_vs_setpoint': 'estimate vs setpoint (paper\'s metric)',
                  'truth_vs_setpoint': 'ground truth vs setpoint',
                  'estimate_vs_truth': 'estimate vs ground truth'}
        if self.rmse_deg:
            start, end = self.window_s
            lines.append(f'RMSE over {start:g}–{end:g} s after the first attitude sample (the '
                         f'same window: bicopter analyze BAG --start {start:g} --end {end:g})')
            lines.append(f'{"RMSE [deg]":40s} {"roll":>8s} {"pitch":>8s}')
            for key, label in labels.items():
                r = self.rmse_deg.get(key)
                if r:
                    lines.append(f'{label:40s} {r["roll"]:8.4f} {r["pitch"]:8.4f}')
        if self.off_timeline:
            lines.append(f'{self.off_timeline} estimate(s) stamped off the plant\'s timeline '
                         'left out of the RMSE')
        if self.degraded:
            lines.append(self.degraded)
        if self.error:
            lines.append(f'error: {self.error}; logs in {self.log_dir}')
        elif self.failed_node:
            lines.append(f'node {self.failed_node} exited early; logs in {self.log_dir}')
        else:
            lines.append(f'logs: {self.log_dir}')
        return '\n'.join(lines)


HEALTH_TASK = 'loop health'  # the mixer's diagnostics task (bicopter_control.loop_health)


def degraded_line(health):
    """One line from a ``loop health`` report (``{'name', 'values'}``) whose loop was out of plan
    at some time of the run ('' if never, or without a report): how long, and the run's figures."""
    v = health.get('values') or {}
    if v.get('worst', 'OK') == 'OK':
        return ''
    figures = [f'rate {v.get("run_rate_pct", "?")} % of {v.get("plan_hz", "?")} Hz']
    if v.get('run_latency_p99_ms', 'n/a') != 'n/a':
        figures.append(f'latency p99 {v["run_latency_p99_ms"]} ms')
    figures += [f'missed {v.get("run_missed_pct", "?")} %',
                f'saturated {v.get("run_saturated_pct", "?")} %']
    return (f'loop degraded ({health.get("name", HEALTH_TASK)}, worst {v["worst"]}): out of plan '
            f'{v.get("warn_s", "?")} s of {v.get("run_s", "?")} s, past the error limits '
            f'{v.get("error_s", "?")} s; over the run: {", ".join(figures)}')


def stray_publishers(node, own, topics):
    """``(line, named)``: ``line`` is '' while each of ``topics`` has at most one publisher and
    it is a node named in ``own`` (the launched nodes, namespace ``/``), as ``node`` sees the
    graph, else one line naming the first topic that has a stray one; ``named`` is False while
    the graph has a publisher of that topic but not yet its node's name (its discovery info has
    not come). Such an endpoint alone is judged on a later look; two make the topic crowded."""
    for topic in topics:
        infos = node.get_publishers_info_by_topic(topic)
        known = [i for i in infos if i.node_name != UNKNOWN_NODE]
        named = len(known) == len(infos)
        foreign = [i for i in known if i.node_namespace != '/' or i.node_name not in own]
        if foreign:
            return (f'stray publisher on {topic}: {endpoint_text(foreign[0])} is not a node of '
                    'this run (each loop topic has one publisher, the graph\'s own)'), named
        if len(infos) > 1:
            return crowded_reason(topic, len(infos), sorted(endpoint_text(i) for i in infos),
                                  node.context.get_domain_id()), named
    return '', True


class _Monitor:
    """An rclpy node on its own context that records the run's attitude, truth and setpoint."""

    def __init__(self, domain_id, clock):
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import Vector3Stamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock

        from bicopter_common.executors import make_executor
        from bicopter_common.qos import LOCKSTEP, RELIABLE, keep_last
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('launch_monitor', context=self.context)
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        # attitude and sim/state: as the loop's publishers in lockstep (every sample,
        # reproducible), best effort in real time (matches both kinds of publisher)
        if clock == 'lockstep':
            qos = truth_qos = LOCKSTEP
        else:
            qos, truth_qos = keep_last(100), keep_last(1000)
        self._release_client = self._release_future = None
        self.attitude = []  # (stamp s, roll, pitch)
        self.truth = []
        self.setpoint = (0.0, 0.0)
        # lockstep: an estimate is compared with the setpoint stamped for it, as the PIDs use
        self.schedule = Schedule() if clock == 'lockstep' else None
        self.latest_sim = 0.0
        self.truth_stamps = set()  # stamps (s) of sim/state: the plant's timeline
        self.clock = None  # s: the latest /clock (lockstep: the plant's sim time)
        self.last_attitude_wall = None  # time.monotonic() of the last attitude sample
        self.errors = {}  # diagnostic status name → message, of statuses at ERROR
        self.matched = {}  # node name → {topic: subscriptions its publishers matched}
        self.health = {}  # the last loop-health report: {'name', 'level', 'message', 'values'}
        self._stray_seen = None  # time.monotonic() a stray publisher was first seen unnamed
        self._error_level = DiagnosticStatus.ERROR
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      RELIABLE)
        self.node.create_subscription(
            Vector3Stamped, 'attitude', cdr.taking(cdr.decode_vector3_stamped, self._on_attitude),
            qos, raw=True)
        self.node.create_subscription(
            Odometry, 'sim/state', cdr.taking(cdr.decode_odometry, self._on_state), truth_qos,
            raw=True)
        self.node.create_subscription(Vector3Stamped, 'setpoint/attitude', self._on_setpoint,
                                      RELIABLE)
        if clock == 'lockstep':
            self.node.create_subscription(Clock, '/clock', self._on_clock, RELIABLE)

    def _on_attitude(self, msg):
        roll, pitch, _ = msg.vector
        if self.schedule is not None:
            self.setpoint = self.schedule.at(msg.stamp_ns) or (0.0, 0.0)
        self.attitude.append((msg.stamp_ns * 1e-9, roll, pitch) + self.setpoint)
        self.last_attitude_wall = time.monotonic()

    def _on_diagnostics(self, msg):
        for s in msg.status:
            node, _, task = s.name.partition(': ')
            if task == PUBLISHERS_TASK:
                self.matched[node] = {kv.key: int(kv.value) for kv in s.values}
            elif task == HEALTH_TASK:
                self.health = {'name': s.name, 'level': s.level, 'message': s.message,
                               'values': {kv.key: kv.value for kv in s.values}}
            if s.level == self._error_level:
                self.errors[s.name] = s.message
            else:
                self.errors.pop(s.name, None)

    def _on_state(self, msg):
        x, y, z, w = msg.orientation
        # the kernel's Python: a few µs per sample; its machine code would cost the launcher
        # numba's import and a cache load (seconds of CPU) and stall the first callback
        roll, pitch, _ = quat_to_rpy.py_func(w, x, y, z)
        t = msg.stamp_ns * 1e-9
        self.truth.append((t, roll, pitch))
        self.truth_stamps.add(t)
        self.latest_sim = max(self.latest_sim, t)

    def _on_clock(self, msg):
        t = to_ns(msg.clock) * 1e-9
        self.clock = t if self.clock is None else max(self.clock, t)

    def strays(self, own, topics):
        """What :func:`stray_publishers` finds (once its publishers are named, or
        :data:`STRAY_NAME_WAIT` s after it was first seen without), or else the first node that
        reports a second publisher on one of its loop inputs (ERROR in its ``input publishers``
        task)."""
        found, named = stray_publishers(self.node, own, topics)
        if found:
            now = time.monotonic()
            first = self._stray_seen = self._stray_seen or now
            return found if named or now - first >= STRAY_NAME_WAIT else ''
        self._stray_seen = None
        for name, message in sorted(self.errors.items()):
            if name.endswith(f': {PUBLISHERS_CHECK_TASK}'):
                return f'{name.split(":")[0]}: {message}'
        return ''

    def _on_setpoint(self, msg):
        if self.schedule is None:
            self.setpoint = (msg.vector.x, msg.vector.y)
        else:
            self.schedule.add(to_ns(msg.header.stamp), (msg.vector.x, msg.vector.y))

    def not_ready(self, node_names, recording):
        """What the run still waits for before a held lockstep plant may start ('' = nothing):
        every launched node in the graph, this monitor matched to ``attitude`` and
        ``sim/state``, and (``recording``) the recorder subscribed to every published topic."""
        from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
        n = self.node
        absent = node_names - set(n.get_node_names())
        if absent:
            return 'nodes not in the graph yet: ' + ', '.join(sorted(absent))
        if not (n.count_publishers('attitude') and n.count_publishers('sim/state')):
            return 'no publisher of attitude and sim/state yet'
        if recording:
            unrecorded = []
            for topic, _ in n.get_topic_names_and_types():
                if topic_or_service_is_hidden(topic) or not n.count_publishers(topic):
                    continue
                subs = n.get_subscriptions_info_by_topic(topic)
                if not any(s.node_name == '_recorder_intake' for s in subs):
                    unrecorded.append(topic)
            if unrecorded:
                return 'the recorder has not subscribed to ' + ', '.join(sorted(unrecorded))
        return self.unmatched(node_names)

    def unmatched(self, node_names):
        """'' once every publisher of the nodes ``node_names`` has matched every subscription
        this monitor sees on its topic (that it can match: compatible QoS), by the nodes' own
        ``publishers`` reports on ``/diagnostics``; else what is still waited for.

        A subscription in this monitor's graph may not be matched by the writer yet (each
        participant discovers it on its own), and a message published before that never
        reaches it: under load the recorder missed the first ``/imu/data_raw`` sample."""
        from rclpy.qos import QoSCompatibility, qos_check_compatible
        n = self.node
        silent = sorted(node_names - set(self.matched))
        if silent:
            return 'no publishers report on /diagnostics yet from ' + ', '.join(silent)
        waiting = []
        for node in sorted(node_names):
            for topic, count in self.matched[node].items():
                offered = [p.qos_profile for p in n.get_publishers_info_by_topic(topic)
                           if p.node_name == node]
                if not offered:
                    continue  # not in this monitor's graph yet: its readers cannot be either
                readers = sum(
                    qos_check_compatible(offered[0], s.qos_profile)[0] != QoSCompatibility.ERROR
                    for s in n.get_subscriptions_info_by_topic(topic))
                if count < readers:
                    waiting.append(f'{node} {topic} ({count} of {readers})')
        if waiting:
            return 'publishers not matched to every subscription yet: ' + ', '.join(waiting)
        return ''

    def release(self, plant):
        """Ask the lockstep plant named ``plant`` to unpause; False while its parameter service
        is not reachable yet (call again)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        if self._release_client is None:
            self._release_client = self.node.create_client(SetParameters,
                                                           f'{plant}/set_parameters')
        if not self._release_client.service_is_ready():
            return False
        unpause = Parameter('paused', value=False).to_parameter_msg()
        self._release_future = self._release_client.call_async(
            SetParameters.Request(parameters=[unpause]))
        return True

    def spin(self, seconds):
        """Take every message that arrives within ``seconds`` (s)."""
        from rclpy.task import Future
        self.executor.spin_until_future_complete(Future(), timeout_sec=seconds)

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def rmse_from_series(attitude, truth, t0, t1):
    """RMSE (deg) of roll and pitch over stamps in [t0, t1].

    ``attitude`` rows: (stamp, roll, pitch, roll_sp, pitch_sp) (rad); ``truth`` rows (stamp,
    roll, pitch). Truth is matched to each estimate at the same stamp, or the nearest earlier one.
    Duplicated stamps (re-sent lockstep steps) count once.
    """
    if not attitude:
        return {}, 0
    a = np.array(sorted({row[0]: row for row in attitude}.values()))
    a = a[(a[:, 0] >= t0) & (a[:, 0] <= t1)]
    if len(a) == 0:
        return {}, 0
    out = {'estimate_vs_setpoint': {
        'roll': math.degrees(float(np.sqrt(np.mean((a[:, 1] - a[:, 3]) ** 2)))),
        'pitch': math.degrees(float(np.sqrt(np.mean((a[:, 2] - a[:, 4]) ** 2))))}}
    if truth:
        tr = np.array(sorted({row[0]: row for row in truth}.values()))
        idx = np.clip(np.searchsorted(tr[:, 0], a[:, 0] + 1e-9) - 1, 0, len(tr) - 1)
        m = tr[idx]
        out['truth_vs_setpoint'] = {
            'roll': math.degrees(float(np.sqrt(np.mean((m[:, 1] - a[:, 3]) ** 2)))),
            'pitch': math.degrees(float(np.sqrt(np.mean((m[:, 2] - a[:, 4]) ** 2))))}
        out['estimate_vs_truth'] = {
            'roll': math.degrees(float(np.sqrt(np.mean((a[:, 1] - m[:, 1]) ** 2)))),
            'pitch': math.degrees(float(np.sqrt(np.mean((a[:, 2] - m[:, 2]) ** 2))))}
    return out, len(a)


class _Stop:
    """Set by SIGINT/SIGTERM while a run is in progress (main thread only)."""

    def __init__(self):
        self.reason = ''
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        self.reason = signal.Signals(signum).name

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _stop_processes(procs, timeout=8.0):
    """SIGINT every group, then SIGTERM, then SIGKILL those still running; return exit codes."""
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        alive = [p for p in procs.values() if p.poll() is None]
        if not alive:
            break
        for p in alive:
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for p in alive:
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for p in procs.values():  # leftovers in a group
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return {name: p.returncode for name, p in procs.items()}


def _running_nodes(domain_id, names, wait=1.0):
    """Which of ``names`` already run on ``domain_id`` (another graph would mix with ours)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = Node('launch_domain_check', context=context)
        deadline = time.monotonic() + wait
        found = set()
        while time.monotonic() < deadline:
            found |= {n for n, _ns in node.get_node_names_and_namespaces()} & set(names)
            time.sleep(0.1)
        node.destroy_node()
        return found
    finally:
        rclpy.try_shutdown(context=context)


#: ``composed`` choices: which of the profile's nodes share one process (bicopter_common's
#: ``container``): ``control`` = the loop nodes of bicopter_control (PIDs and mixer), ``loop`` =
#: every loop node (plant, imu, estimator, PIDs, mixer).
COMPOSED = ('control', 'loop')
STALL_TIMEOUT = 10.0  # s: the plant's default stall_timeout_s
STALL_BACKSTOP = 3.0  # × the plant's stall timeout without an attitude sample: the plant is silent
STRAY_CHECK = 0.2  # s of wall time between looks for stray publishers
STRAY_NAME_WAIT = 1.0  # s a stray publisher may go unnamed (its node not known yet) before the
#                        run ends without the name
#: What a run measures besides the loop: each has one publisher too (the estimator, the plant)
MEASURED_TOPICS = ('attitude', 'sim/state')


def _composed_group(composed):
    """Normalise ``composed`` (False/None, True = 'control', or a name of :data:`COMPOSED`)."""
    if composed in (None, False):
        return None
    if composed is True:
        return 'control'
    if composed not in COMPOSED:
        raise ConfigError(f'composed must be one of {", ".join(COMPOSED)}, not {composed!r}')
    return composed


def plan(profile, wind_knots=None, duration=None, seed=None, clock=None, record=None,
         overrides=None, composed=False, cpus='auto', priority='auto'):
    """``(profile, settings, [(node name, argv)])`` of a run, without starting anything.

    ``composed`` (:data:`COMPOSED`): ``'control'`` (or True) runs the profile's loop nodes of
    bicopter_control (PIDs, mixer) in one process named ``control_loop``, ``'loop'`` every loop
    node (plant to mixer) in one process named ``loop``; both through bicopter_common's
    ``container`` (one executor).

    ``cpus``: where the loop processes run (``settings['cpus']``, ``BICOPTER_CPUS`` syntax, and
    ``settings['pinned']``, their names): ``'auto'`` = in lockstep one CPU, the last of this
    process's (when it has two or more; :mod:`bicopter_common.affinity` says why), in real time
    unpinned; ``'all'`` = unpinned; or a list such as ``'1'`` or ``'0-1'``.

    ``priority``: the loop processes' ``BICOPTER_PRIORITY`` (``settings['priority']``):
    ``'auto'`` = :data:`bicopter_common.affinity.LOOP_PRIORITY`, ``'normal'``, or ``'nice:N'``.
    ``settings['prioritized']`` names the processes that get it: in real time the loop's, in
    lockstep every one (the loop waits for the setpoint source there, and nothing runs on the
    wall clock that the priority could starve).
    """
    group_name = _composed_group(composed)
    prof = profile if hasattr(profile, 'nodes') else load_profile(profile)
    d = prof.defaults
    settings = {
        'clock': clock or d['clock'],
        'wind': float(d['wind'] if wind_knots is None else wind_knots),
        'seed': int(d['seed'] if seed is None else seed),
        'duration': float(d['duration'] if duration is None else duration),
    }
    if settings['clock'] not in CLOCKS:
        raise ConfigError(f'clock must be one of {", ".join(CLOCKS)}, not {settings["clock"]!r}')
    if not settings['duration'] > 0:
        raise ConfigError('duration must be > 0 s')
    settings['cpus'] = affinity.loop_cpus(cpus, settings['clock'])
    chosen = affinity.LOOP_PRIORITY if priority == 'auto' else str(priority)
    settings['priority'] = (None if affinity.parse_priority(chosen, what='priority') is None
                            else chosen)
    if settings['wind'] < 0 or not math.isfinite(settings['wind']):
        raise ConfigError('wind must be ≥ 0 knots')
    specs = list(prof.nodes)
    if record is not None:
        from .profiles import NodeSpec
        r = prof.record
        if not r:
            raise ConfigError(f'profile {prof.name} has no "record" section')
        specs.append(NodeSpec(r.get('name', 'recorder'), r['package'], r['executable'], False,
                              list(r.get('param_files') or []),
                              {r.get('parameter', 'output_dir'): str(Path(record).resolve())}))
    names = sorted(s.name for s in specs)
    for key in overrides or {}:
        if key.partition('.')[0] not in names:
            raise ConfigError(f'--set {key}: profile {prof.name} has no node '
                              f'{key.partition(".")[0]!r}; its nodes: {", ".join(names)}')
    values = {'wind': settings['wind'], 'seed': settings['seed'],
              'duration': settings['duration']}
    commands, group, pinned = [], [], []
    for s in specs:
        args = node_arguments(prof, s, settings['clock'], values, overrides)
        if s.loop and (group_name == 'loop' or (group_name == 'control'
                                               and s.package == 'bicopter_control')):
            group.append({'package': s.package, 'executable': s.executable, 'args': args})
        else:
            commands.append((s.name, node_command(s.package, s.executable, *args)))
            if s.loop:
                pinned.append(s.name)
    if group:
        import json
        name = 'loop' if group_name == 'loop' else 'control_loop'
        commands.append((name, node_command('bicopter_common', 'container', json.dumps(group))))
        pinned.append(name)
    settings['prioritized'] = (tuple(pinned) if settings['clock'] == 'realtime'
                               else tuple(name for name, _ in commands))
    settings['pinned'] = tuple(pinned) if settings['cpus'] else ()
    return prof, settings, commands


def _not_prioritized(procs, settings):
    """Names of the processes to prioritize whose nice (``/proc/<pid>/stat``) is not the planned
    one."""
    if not settings['priority']:
        return []
    want = affinity.parse_priority(settings['priority'])
    low = []
    for name in settings['prioritized']:
        try:
            stat = Path(f'/proc/{procs[name].pid}/stat').read_text().rpartition(')')[2].split()
        except (OSError, KeyError):
            continue
        if int(stat[16]) != want:
            low.append(name)
    return low


def launch(profile, wind_knots=None, duration=None, seed=None, clock=None, record=None,
           overrides=None, domain_id=None, log_dir=None, echo=None, startup_timeout=60.0,
           keep_series=False, rmse_skip=None, composed=False, cpus='auto', priority='auto'):
    """Run ``profile`` and return a :class:`RunResult`.

    ``wind_knots``, ``duration`` (s), ``seed``, ``clock`` ('realtime' | 'lockstep') default to the
    profile's ``defaults``; ``record`` = a directory adds the recorder node; ``overrides`` =
    ``{'node.parameter': value}``; ``domain_id`` overrides the environment's (without it, a run
    whose domain already has nodes of the same names moves to a free leased domain, so two
    runs never mix); ``log_dir`` keeps the
    nodes' output (default: a fresh temporary directory); ``echo(line)`` receives progress lines.
    ``keep_series`` puts the recorded samples into ``result.series``; ``rmse_skip`` (s) replaces
    the profile's; ``composed`` puts nodes in one process, ``cpus`` and ``priority`` place the
    loop's processes (:func:`plan`). Raises
    :class:`ConfigError` for a bad profile or option.
    """
    prof = profile if hasattr(profile, 'nodes') else load_profile(profile)
    plants = [s.name for s in prof.nodes if (s.package, s.executable) == ('bicopter_sim', 'plant')]
    held = (clock or prof.defaults['clock']) == 'lockstep' and len(plants) == 1
    if held:
        # the plant starts paused and is released once our monitor (and the recorder) have
        # subscribed: both then see the run from t = 0, however fast the loop itself starts
        overrides = {f'{plants[0]}.paused': True, **(overrides or {})}
    prof, settings, commands = plan(prof, wind_knots, duration, seed, clock, record, overrides,
                                    composed, cpus, priority)
    stall_timeout = float((overrides or {}).get(f'{plants[0]}.stall_timeout_s', STALL_TIMEOUT)
                          if plants else STALL_TIMEOUT)
    skip = prof.rmse_skip if rmse_skip is None else float(rmse_skip)
    if settings['duration'] <= skip:
        raise ConfigError(f'duration {settings["duration"]:g} s must exceed the {skip:g} s that '
                          f'the RMSE leaves out at the start (profile {prof.name})')
    say = echo or (lambda line: None)
    log_path = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix=f'bicopter_{prof.name}_'))
    log_path.mkdir(parents=True, exist_ok=True)
    env = ros_environment(domain_id=domain_id)
    lease = None
    if domain_id is None:
        busy = _running_nodes(int(env['ROS_DOMAIN_ID']), {n for n, _ in commands})
        if busy:
            from bicopter_common.domains import DomainLease
            lease = DomainLease()
            say(f'ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]} already runs {", ".join(sorted(busy))}: '
                f'using domain {lease.domain_id} for this run (reach it with '
                f'ROS_DOMAIN_ID={lease.domain_id} bicopter topic list)')
            env = ros_environment(domain_id=lease.domain_id)
    result = RunResult(prof.name, settings['clock'], settings['wind'], settings['seed'],
                       settings['duration'], log_dir=str(log_path), cpus=settings['cpus'] or '')
    ensure_compiled(say)
    procs, logs = {}, []
    monitor = None
    first_wall = first_sim = None
    t_wall0 = time.monotonic()
    own = {s.name for s in prof.nodes} | ({prof.record.get('name', 'recorder')}
                                          if record is not None else set())
    watched = LOOP_TOPICS + MEASURED_TOPICS + (
        ('/clock',) if settings['clock'] == 'lockstep' else ())
    next_stray_check = t_wall0
    with _Stop() as stop:
        try:
            monitor = _Monitor(int(env['ROS_DOMAIN_ID']), settings['clock'])
            for name, argv in commands:
                log = open(log_path / f'{name}.log', 'wb')
                logs.append(log)
                node_env = dict(env)
                if name in settings['pinned']:
                    node_env[affinity.ENV] = settings['cpus']
                if name in settings['prioritized'] and settings['priority']:
                    node_env[affinity.PRIORITY_ENV] = settings['priority']
                # SIGINT held until the node's entry point takes it (bicopter_common.entry)
                procs[name] = spawn_blocked(subprocess.Popen, argv, env=node_env, stdout=log,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            start_new_session=True)
            placed = (f'; loop processes on CPU {settings["cpus"]}' if settings['pinned']
                      else '')
            say(f'started {len(procs)} nodes ({", ".join(procs)}) on ROS_DOMAIN_ID '
                f'{env["ROS_DOMAIN_ID"]}, {settings["clock"]} clock{placed}; logs in {log_path}')
            t_released = None if held else t_wall0
            while True:
                monitor.spin(0.05)
                if time.monotonic() >= next_stray_check:
                    next_stray_check = time.monotonic() + STRAY_CHECK
                    stray = monitor.strays(own, watched)
                    if stray:
                        result.error, result.stopped_by = stray, 'stray publisher'
                        break
                if held:
                    # a condition, not a time: under load the nodes may take long to start, and
                    # the plant must not step before the monitor and the recorder listen
                    waiting = monitor.not_ready({s.name for s in prof.nodes}, record is not None)
                    if not waiting and monitor.release(plants[0]):
                        held = False
                        t_released = time.monotonic()
                    elif time.monotonic() - t_wall0 > startup_timeout:
                        why = waiting or 'the plant did not answer'
                        result.stopped_by = (f'the graph was not ready after '
                                             f'{startup_timeout:.0f} s ({why})')
                        break
                if stop.reason:
                    result.stopped_by = stop.reason
                    break
                dead = [n for n, p in procs.items() if p.poll() is not None]
                if dead:
                    result.failed_node = dead[0]
                    result.stopped_by = f'{dead[0]} exited with {procs[dead[0]].returncode}'
                    break
                if monitor.attitude and first_wall is None:
                    first_wall = time.monotonic()
                    first_sim = monitor.attitude[0][0]
                    say('graph running')
                    low = _not_prioritized(procs, settings)
                    if low:
                        say(f'warning: {", ".join(low)} could not take priority '
                            f'{settings["priority"]} (needs root or CAP_SYS_NICE): the loop '
                            'shares the CPU with other work at normal priority')
                if first_wall is None:
                    if t_released is not None and time.monotonic() - t_released > startup_timeout:
                        result.stopped_by = f'no attitude sample within {startup_timeout:.0f} s'
                        break
                    continue
                if settings['clock'] == 'lockstep':
                    # sim time is the plant's /clock (an estimate's stamp may come from
                    # elsewhere), and the estimates up to the end have arrived
                    end = settings['duration'] - 1e-6
                    if monitor.clock is not None and monitor.clock >= end \
                            and monitor.attitude[-1][0] >= end:
                        result.stopped_by = 'duration'
                        break
                    stalled = _stalled(monitor, plants, stall_timeout)
                    if stalled:
                        result.failed_node, result.error = plants[0], stalled
                        result.stopped_by = 'stalled'
                        break
                elif time.monotonic() - first_wall >= settings['duration']:
                    result.stopped_by = 'duration'
                    break
        finally:
            if first_wall is not None and monitor is not None and monitor.attitude:
                elapsed = time.monotonic() - first_wall
                if elapsed > 0:
                    result.sim_per_wall = (monitor.attitude[-1][0] - first_sim) / elapsed
            result.exit_codes = _stop_processes(procs)
            for log in logs:
                log.close()
            result.wall_time = time.monotonic() - t_wall0
            if monitor is not None:
                att, truth = monitor.attitude, monitor.truth
                monitor.close()
                result.health = monitor.health
                lockstep = settings['clock'] == 'lockstep'
                if lockstep and att:
                    att, result.off_timeline = on_timeline(att, monitor.truth_stamps)
                if att:
                    # lockstep: sim time from 0 (stamps k·P, the same in every run); real time:
                    # from the first sample that arrived
                    t_first = 0.0 if lockstep else min(r[0] for r in att)
                    t1 = t_first + settings['duration'] + 1e-6
                    result.rmse_deg, result.samples = rmse_from_series(
                        att, truth, t_first + skip, t1)
                    result.window_s = (skip, settings['duration'])
                    latest = monitor.clock if lockstep and monitor.clock is not None else max(
                        r[0] for r in att)
                    result.sim_time = min(latest, t1) - t_first
                if keep_series:
                    result.series = {'attitude': att, 'truth': truth}
    if lease is not None:
        lease.release()
    if result.failed_node and not result.error:
        tail = (log_path / f'{result.failed_node}.log').read_text(errors='replace')[-2000:]
        say(f'node {result.failed_node} exited early:\n{tail}')
    return result


def on_timeline(attitude, truth_stamps):
    """``(rows, left out)``: the ``attitude`` rows (stamp first) stamped where the plant has a
    step (``truth_stamps``, s), and how many up to its last step are not; rows after the last
    step seen are left out uncounted (their step's ``sim/state`` had not come yet)."""
    if not truth_stamps:
        return [], 0
    last = max(truth_stamps)
    kept = [r for r in attitude if r[0] in truth_stamps]
    off = sum(1 for r in attitude if r[0] <= last and r[0] not in truth_stamps)
    return kept, off


def _stalled(monitor, plants, stall_timeout):
    """Why a lockstep run has stopped advancing, or '': the plant's own ERROR, or no attitude
    sample for :data:`STALL_BACKSTOP` × its stall timeout (a plant that cannot say so)."""
    for plant in plants:
        message = monitor.errors.get(f'{plant}: stepping')
        if message:
            return message
    silent = time.monotonic() - monitor.last_attitude_wall
    if silent > STALL_BACKSTOP * stall_timeout:
        return (f'lockstep stalled: no attitude sample for {silent:.0f} s and no word from the '
                'plant')
    return ''
