"""Faults against a running graph, every node its own process (slow: few, short runs).

* lockstep: a stray ``imu/data_raw`` sample stamped one step + 1 µs ahead, then a burst of
  10 000 of them, do not stop the run;
* lockstep: a run that does stop advancing ends ``bicopter launch`` with one line and a
  non-zero exit;
* lockstep: every writable parameter of every node, set on the armed graph, is taken (and reads
  back) or refused with a reason, and the loop keeps running, armed, with no motor cut.
"""

import math
import sys

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, ListParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from bicopter_bringup.launcher import plan
from bicopter_common import cdr
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import LOCKSTEP, RELIABLE
from bicopter_common.stamps import to_ns

PERIOD_NS = 2_800_000
NODES = ('plant', 'imu', 'attitude_estimator', 'pid_roll', 'pid_pitch', 'pid_yaw', 'mixer',
         'setpoint')
FAST_START = {'attitude_estimator.calibration_time': 0.5}


def _start_lockstep_testbed(graph, overrides=None):
    _, _, commands = plan('testbed', seed=3, clock='lockstep',
                          overrides={**FAST_START, **(overrides or {})})
    for name, argv in commands:
        graph.start_command(argv, label=name)
    probe = graph.probe
    clocks = probe.collect(Clock, '/clock', RELIABLE)
    probe.wait_until(lambda: clocks, 120, 'the graph running')
    return probe, clocks


def _sim(clocks):
    return to_ns(clocks[-1].clock) * 1e-9


def _advance(probe, clocks, seconds, what):
    """Wait until the plant's sim time (``/clock``: only the plant publishes it) moves on."""
    t0 = _sim(clocks)
    probe.wait_until(lambda: _sim(clocks) >= t0 + seconds, 60 + 30 * seconds, what)


def test_lockstep_outlives_a_stray_sample_and_a_burst(ros_graph):  # noqa: F811
    probe, clocks = _start_lockstep_testbed(ros_graph)
    raw, commands = [], []
    probe.node.create_subscription(Imu, 'imu/data_raw', cdr.taking(
        cdr.decode_imu, lambda m: raw.append(m.stamp_ns)), LOCKSTEP, raw=True)
    probe.node.create_subscription(JointState, 'actuators/command', cdr.taking(
        cdr.decode_joint_state, lambda m: commands.append(m.stamp_ns)), LOCKSTEP, raw=True)
    pub = probe.node.create_publisher(Imu, 'imu/data_raw', LOCKSTEP)
    probe.wait_until(lambda: raw and pub.get_subscription_count() >= 2, 60, 'imu/data_raw')
    _advance(probe, clocks, 0.5, 'sim time 0.5 s further')

    def stray(stamp_ns):
        return cdr.encode_imu(stamp_ns, 'imu_link', cdr.IDENTITY_XYZW,
                              cdr.ORIENTATION_NOT_PROVIDED, (0.0, 0.0, 0.0),
                              cdr.UNKNOWN_COVARIANCE, (0.0, 0.0, 9.81), cdr.UNKNOWN_COVARIANCE)

    def while_paused(stamps, what):
        """Hold the plant after the step now answered, let the stray samples through the loop
        first (so they are the newest stamps everywhere), then release it: the next step's
        sample then comes stamped before them, every time."""
        assert probe.set_parameters('plant', {'paused': True}) == [(True, '')]
        probe.wait_until(lambda: commands and commands[-1] >= raw[-1], 30, 'the step answered')
        step = raw[-1]
        for offset in stamps:
            pub.publish(stray(step + offset))
        # (KEEP_LAST queues may drop part of a burst: any stray sample will do)
        probe.wait_until(lambda: commands[-1] > step, 60, 'a command from a stray sample')
        assert probe.set_parameters('plant', {'paused': False}) == [(True, '')]
        _advance(probe, clocks, 0.5, f'sim time going on after {what}')

    while_paused([PERIOD_NS + 1000], 'one sample stamped a step + 1 µs ahead')
    while_paused([i * PERIOD_NS for i in range(1, 10001)], 'a burst of 10 000 samples')


def test_a_lockstep_run_that_stops_advancing_ends_with_one_line(ros_graph):  # noqa: F811
    # an IMU sampling every other plant step leaves every odd step unanswered: a stall for good
    argv = [sys.executable, '-m', 'bicopter_cli.main', 'launch', 'testbed',
            '--duration', '5', '--set', 'imu.imu_period=0.0056',
            '--set', 'plant.stall_timeout_s=2.0', '--log-dir', str(ros_graph.log_dir / 'run')]
    proc = ros_graph.start_command(argv, label='launch')
    try:
        ros_graph.probe.wait_until(lambda: not proc.alive(), 180, 'the launcher to end the run')
    except TimeoutError:
        proc.signal(2)
        raise
    out = proc.output()
    assert proc.proc.returncode == 1, out
    errors = [line for line in out.splitlines() if line.startswith('error: lockstep stalled')]
    assert errors and 'waiting for actuators/command stamped 0.002800 s' in errors[0], out
    assert 'Traceback' not in out


def _writable(probe, node):
    """``{name: descriptor}`` of the parameters of ``node`` that are not read-only."""
    names = probe.call(ListParameters, f'{node}/list_parameters',
                       ListParameters.Request()).result.names
    descs = probe.call(DescribeParameters, f'{node}/describe_parameters',
                       DescribeParameters.Request(names=list(names))).descriptors
    return {d.name: d for d in descs if not d.read_only}


def _candidates(desc, value):
    """New values to try for a parameter, valid by its descriptor where it says (a node may
    still refuse one with a reason: cross-checks, u8 gains, armed)."""
    t = desc.type
    if t == ParameterType.PARAMETER_BOOL:
        return [not value]
    if t == ParameterType.PARAMETER_STRING:
        text = desc.additional_constraints
        choices = text.split('one of: ', 1)[1].split(', ') if 'one of: ' in text else []
        return [c for c in choices if c != value][:1] or [value + '_x']
    if t == ParameterType.PARAMETER_INTEGER:
        r = desc.integer_range[0] if desc.integer_range else None
        out = [value + 1, value - 1, -value]
        return [v for v in out if v != value and (r is None or r.from_value <= v <= r.to_value)]
    if t == ParameterType.PARAMETER_DOUBLE:
        r = desc.floating_point_range[0] if desc.floating_point_range else None
        lo, hi = (r.from_value, r.to_value) if r else (-math.inf, math.inf)
        span = hi - lo if math.isfinite(hi - lo) else 1.0
        out = [value * 1.1, value * 0.9, value + 0.1, value - 0.1, lo + 0.1 * span]
        return [v for v in out if v != value and lo <= v <= hi]
    return []


def test_every_writable_parameter_acts_safely_on_a_running_graph(ros_graph):  # noqa: F811
    probe, clocks = _start_lockstep_testbed(ros_graph)
    commands = []
    probe.node.create_subscription(JointState, 'actuators/command', cdr.taking(
        cdr.decode_joint_state, lambda m: commands.append(m.effort)), LOCKSTEP, raw=True)
    # armed (auto_arm_after 0.5 s, calibration 0.5 s) and flying at the profile's 1650 µs
    probe.wait_until(lambda: commands and commands[-1][0] > 1500.0, 120, 'armed commands')
    seen, refused = 0, []
    for node in NODES:
        for name, desc in sorted(_writable(probe, node).items()):
            value = probe.get_parameters(node, [name])[name]
            reasons = []
            for candidate in _candidates(desc, value):
                n = len(commands)
                [(ok, reason)] = probe.set_parameters(node, {name: candidate})
                if not ok:
                    assert reason, f'{node}.{name} = {candidate!r} refused without a reason'
                    reasons.append(reason)
                    continue
                assert probe.get_parameters(node, [name]) == {name: candidate}
                if name == 'paused':
                    [(ok, reason)] = probe.set_parameters(node, {name: value})
                    assert ok, reason
                _advance(probe, clocks, 0.02, f'the loop running after {node}.{name} = '
                         f'{candidate!r}')
                [(ok, reason)] = probe.set_parameters(node, {name: value})
                assert ok, reason
                _advance(probe, clocks, 0.02, f'the loop running after {node}.{name} back')
                cut = [c for c in commands[n:] if c[0] < 1100.0 or c[1] < 1100.0]
                assert not cut, f'{node}.{name} = {candidate!r}: motors cut {cut[:3]}'
                seen += 1
                break
            else:
                refused.append((node, name, reasons))
    # every command stayed inside what the ESCs and servos accept
    assert all(1000.0 <= v <= 2000.0 for c in commands for v in c)
    # use_sim_time may not change under a running node; dir_* not while armed; each said why
    names = {(node, name) for node, name, _ in refused}
    assert {(node, 'use_sim_time') for node in NODES} <= names, refused
    assert ('mixer', 'dir_pitch_left') in names and seen > 60, (seen, refused)
