"""The ``pid`` node, the in-process loop and the compiled loop step an axis through one channel
core (``bicopter_control.pid_channel``), so they answer alike: the node fed the samples an
in-process run recorded gives that run's outputs, and the compiled loop ends where the
in-process loop ends, integrators held below the reset throttle included."""

import math

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE
from bicopter_common.stamps import from_ns, to_ns

SAMPLES = 150
ROLL_SETPOINT = 1.0  # rad: beyond MultiWii's 50°, which every channel clamps it to
THROTTLE = 1050.0  # µs: below the reset throttle, so the integrators are held at zero


def _recorded_run():
    """An in-process closed-loop run of the default MultiWii gains: (samples, roll outputs µs)."""
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_tools.closed_loop import make_pids, run, truth_attitude
    # turning on the rig, motors idle at this throttle: the attitude and rates keep changing
    sim = SimulatedBicopter(mode='testbed', seed=3, initial={'omega': (2.0, 0.5, -1.0)})
    samples = []

    def attitude(sample):
        samples.append(sample)
        return truth_attitude(sample)

    loop = run(sim, make_pids('multiwii'), THROTTLE, SAMPLES * sim.imu_period, attitude=attitude,
               setpoint=(ROLL_SETPOINT, 0.0, 0.0), arm_after=0.0)
    return samples, loop.pid[:, 0]


def test_the_node_gives_the_in_process_loops_outputs_on_its_recorded_samples(
        ros_graph):  # noqa: F811
    samples, expected = _recorded_run()
    assert np.ptp(expected) > 10.0  # the run moves: the outputs are not all one value
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_roll',
                    '-p', 'axis:=roll', '-p', 'lockstep:=true')
    probe = ros_graph.probe
    node = probe.node
    out = probe.collect(JointState, 'control/roll', RELIABLE)
    imu = node.create_publisher(Imu, 'imu/data', RELIABLE)
    setpoint = node.create_publisher(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    throttle = node.create_publisher(Float64, 'setpoint/throttle', RELIABLE)
    probe.wait_until(lambda: imu.get_subscription_count() and setpoint.get_subscription_count()
                     and throttle.get_subscription_count(), 60, 'the PID to subscribe')
    stamps = [round(s.time * 1e9) for s in samples]
    for ns in (0, stamps[-1] + 1_000_000_000):  # one value over the run, the stream past it
        sp = Vector3Stamped()
        sp.header.stamp = from_ns(ns)
        sp.vector.x = ROLL_SETPOINT
        setpoint.publish(sp)
    throttle.publish(Float64(data=THROTTLE))
    answers = {}

    def collect():
        for m in out:
            answers.setdefault(to_ns(m.header.stamp), m.effort[0])
        out.clear()

    def send(s, ns):
        m = Imu()
        m.header.stamp = from_ns(ns)
        m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = s.quaternion
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = s.omega
        imu.publish(m)

    for s, ns in zip(samples, stamps):
        # re-sent until answered, as the lockstep plant does: a repeat changes nothing
        probe.wait_until(lambda: send(s, ns) or collect() or ns in answers, 60,
                         f'the output of the sample at {ns} ns')
    got = np.array([answers[ns] for ns in stamps])
    assert np.allclose(got, expected, rtol=0.0, atol=1e-6), np.flatnonzero(
        ~np.isclose(got, expected, rtol=0.0, atol=1e-6))


def test_the_compiled_loop_ends_where_the_in_process_loop_ends():
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_tools.tuning.compiled import L_CMD, Batch
    from bicopter_tools.tuning.evaluation import InProcessLoop
    from bicopter_tools.tuning.gains import GainSet
    from bicopter_tools.tuning.scenarios import Scenario
    python = InProcessLoop()
    # 1050 µs is below the reset throttle: the integrators are held at zero all along
    pairs = [(GainSet(form), Scenario(wind_knots=0.0, duration=0.6, measure_from=0.1,
                                      wind_start=0.0, arm_after=0.1, throttle=thr,
                                      estimator='truth'))
             for form in ('multiwii', 'textbook') for thr in (1050.0, 1650.0)]
    sims = [SimulatedBicopter(s.vehicle_params(python._vehicle(s)), s.mode,
                              wind_knots=s.wind_knots, seed=s.seed, imu_config=s.imu_config(),
                              wind_start=s.wind_start) for _, s in pairs]
    batch = Batch(sims, pairs)
    batch.run()
    for v, (gains, scenario) in enumerate(pairs):
        loop = python.run(gains, scenario)
        assert tuple(batch.LO[v, L_CMD:L_CMD + 4]) == tuple(loop.command[-1]), (gains.form,
                                                                                scenario.throttle)
        assert all(math.isfinite(x) for x in loop.pid[-1])
