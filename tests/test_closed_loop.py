"""The closed loop as a ROS 2 graph: every node its own process (slow: a few, short runs).

* lockstep, still air: the test bed holds its attitude, and the same seed gives the same RMSE;
* lockstep, 8 kn of wind: arming through ``mixer/arm`` (refused while the estimator
  calibrates), the attitude holds, a gain set through the parameter service changes the
  behaviour (and a bad one is refused with a reason);
* real time: killing the estimator process trips the failsafe (how fast: a wall-clock matter,
  not asserted here).
"""

import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from bicopter_bringup.launcher import launch, plan
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE, SENSOR



def test_lockstep_holds_and_is_reproducible(ros_graph, tmp_path):  # noqa: F811
    # a short gyro calibration so that the run arms (at ~1 s) inside its 2 s; the third run has
    # every loop node in one process (bicopter_common's container): only the transport changes.
    # Roll follows 1° steps every 0.25 s: setpoints apply by stamp, not by arrival
    runs = [launch('testbed', wind_knots=0, duration=2.0, seed=5, clock='lockstep',
                   domain_id=ros_graph.domain_id, rmse_skip=1.0,
                   overrides={'attitude_estimator.calibration_time': 0.5,
                              'setpoint.mode': 'steps', 'setpoint.amplitude': math.radians(1.0),
                              'setpoint.period': 0.5},
                   log_dir=tmp_path / f'run{i}', composed=composed)
            for i, composed in enumerate((None, None, 'loop'))]
    a, b, c = runs
    assert a.ok and b.ok and c.ok, (a.summary(), b.summary(), c.summary())
    assert a.samples == b.samples == c.samples == 357  # stamps k·2.8 ms in [1, 2] s: k = 358…714
    assert a.rmse_deg == b.rmse_deg == c.rmse_deg, (a.rmse_deg, b.rmse_deg, c.rmse_deg)
    r = a.rmse_deg['truth_vs_setpoint']
    assert r['roll'] < 2.0 and r['pitch'] < 2.0, a.summary()
    assert r['roll'] > 2 * r['pitch'], a.summary()  # roll did step


def _sim_window(probe, box, seconds):
    """Messages of the next ``seconds`` of stamp time (sim time in lockstep)."""
    probe.wait_until(lambda: box, 60, 'attitude')
    t0 = _t(box[-1])
    probe.wait_until(lambda: _t(box[-1]) >= t0 + seconds, 60 + 20 * seconds, 'window')
    return [m for m in box if t0 < _t(m) <= t0 + seconds]


def _t(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _arm(probe, graph):
    replies = []

    def try_arm():
        r = probe.call(SetBool, 'mixer/arm', SetBool.Request(data=True), timeout=60)
        replies.append(r)
        return r.success
    probe.wait_until(try_arm, 90, 'a successful mixer/arm')
    assert all(r.message.startswith('refused') for r in replies[:-1]), graph.logs()
    return replies


def test_lockstep_wind_hold_arming_and_runtime_gain(ros_graph):  # noqa: F811
    # the fan comes on at 3 s (the profile's 8 s shortened), after calibration and arming
    overrides = {'mixer.auto_arm_after': -1.0, 'plant.wind_start_s': 3.0}
    _, _, commands = plan('testbed', wind_knots=8, seed=2, clock='lockstep', overrides=overrides)
    for name, argv in commands:
        ros_graph.start_command(argv, label=name)
    probe = ros_graph.probe
    attitude = probe.collect(Vector3Stamped, 'attitude', RELIABLE)
    _arm(probe, ros_graph)  # refused while the estimator calibrates, then accepted

    # holds in 8 kn of wind; MultiWii's small LEVEL I (windup ±10000 × 10 >> 12 = 24 µs) leaves a
    # pitch offset
    probe.wait_until(lambda: attitude and _t(attitude[-1]) >= 4.5, 120, 'sim time 4.5 s')
    before = _sim_window(probe, attitude, 1.0)
    pitch = [m.vector.y for m in before]
    assert max(abs(m.vector.x) for m in before) < math.radians(5.0), ros_graph.logs()
    assert max(abs(p) for p in pitch) < math.radians(15.0), ros_graph.logs()
    offset_before = abs(sum(pitch) / len(pitch))
    assert offset_before > math.radians(2.0)

    # a bad gain is refused with a reason; a good one, set through the parameter service, acts
    [(ok, reason)] = probe.set_parameters('pid_pitch', {'kp': 3.35})
    assert not ok and 'not a step of the board' in reason, reason
    [(ok, _)] = probe.set_parameters('pid_pitch', {'level_ki': 0.1})
    assert ok
    assert probe.get_parameters('pid_pitch', ['level_ki']) == {'level_ki': 0.1}
    _sim_window(probe, attitude, 0.5)
    after = _sim_window(probe, attitude, 1.0)
    offset_after = abs(sum(m.vector.y for m in after) / len(after))
    assert offset_after < 0.5 * offset_before, (offset_before, offset_after)


def test_killing_the_estimator_trips_the_failsafe(ros_graph):  # noqa: F811
    overrides = {'mixer.auto_arm_after': -1.0}
    _, _, commands = plan('testbed', seed=2, clock='realtime', overrides=overrides)
    procs = {name: ros_graph.start_command(argv, label=name) for name, argv in commands}
    probe = ros_graph.probe
    commands_rx = []
    probe.node.create_subscription(JointState, 'actuators/command',
                                   lambda m: commands_rx.append((time.monotonic(), m)), SENSOR)
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    _arm(probe, ros_graph)
    probe.wait_until(lambda: commands_rx and commands_rx[-1][1].effort[0] >= 1150.0, 20,
                     'armed motor commands')

    procs['attitude_estimator'].signal(signal.SIGKILL)
    n0 = len(commands_rx)

    def failsafe_command():
        return next((t for t, m in commands_rx[n0:] if m.effort[0] == 1000.0 and
                     list(m.effort[2:]) == [1500.0, 1500.0]), None)
    # how soon after the last estimate it trips (failsafe_timeout + a check period on an idle
    # machine) depends on the load: a wall-clock bound here would fail on a busy host
    probe.wait_until(failsafe_command, 60, 'the failsafe command')
    probe.wait_until(lambda: any(s.name == 'mixer: arming' and 'failsafe' in s.message
                                 for d in diagnostics for s in d.status), 10,
                     'failsafe on /diagnostics')
    # recovery needs a new arm, refused while the estimator is gone
    r = probe.call(SetBool, 'mixer/arm', SetBool.Request(data=True))
    assert not r.success and 'imu/data' in r.message
