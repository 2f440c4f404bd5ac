"""The setpoint node as a process: in lockstep a grid of sim time, stamped and sent ahead; its
rate set at run time."""

import math

from geometry_msgs.msg import Vector3Stamped
from rosgraph_msgs.msg import Clock

from bicopter_common.qos import RELIABLE
from bicopter_common.stamps import from_ns, to_ns
from bicopter_control.setpoint_node import LEAD_SAMPLES
from bicopter_control.setpoints import Setpoint, steps

STEP_NS = 20_000_000  # rate 50 Hz: one setpoint per 20 ms of sim time


def test_lockstep_setpoints_are_stamped_on_the_sim_grid_ahead_of_the_clock(ros_graph):
    ros_graph.start('bicopter_control', 'setpoint', '--ros-args', '-p', 'lockstep:=true',
                    '-p', 'use_sim_time:=true', '-p', 'mode:=steps', '-p', 'period:=0.1',
                    '-p', 'amplitude:=0.1')
    probe = ros_graph.probe
    box = probe.collect(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    expect = steps(Setpoint(), 'roll', 0.1, 0.1)

    def stamps():
        return sorted({to_ns(m.header.stamp) for m in box})

    # sim time stands at 0: the first window, then the same window again (a late subscriber's
    # chance), never anything further ahead
    window = [k * STEP_NS for k in range(LEAD_SAMPLES + 1)]
    probe.wait_until(lambda: len(box) > len(window), 60, 'the window and a re-send of it')
    assert stamps() == window
    for m in box:
        assert math.isclose(m.vector.x, expect(to_ns(m.header.stamp) * 1e-9).roll)
        assert m.vector.y == 0.0 and m.header.frame_id == 'base_link'
    # the clock moves: the window moves with it, each setpoint computed for its own stamp
    clock = probe.node.create_publisher(Clock, '/clock', RELIABLE)
    now = 5 * STEP_NS + 3
    probe.wait_until(lambda: clock.publish(Clock(clock=from_ns(now))) or
                     stamps()[-1] == 13 * STEP_NS, 30, 'setpoints up to /clock + the lead')
    assert stamps() == [k * STEP_NS for k in range(14)]
    for m in box:
        assert math.isclose(m.vector.x, expect(to_ns(m.header.stamp) * 1e-9).roll)


def test_rate_set_at_run_time_changes_the_publish_rate(ros_graph):
    # real time: setpoints are stamped when they go out; at 0.5 Hz they are 2 s apart (a timer
    # can be late under load, never early), at the start-up rate 20 ms
    ros_graph.start('bicopter_control', 'setpoint', '--ros-args', '-p', 'rate:=50.0')
    probe = ros_graph.probe
    box = probe.collect(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    probe.wait_until(lambda: len(box) >= 2, 60, 'setpoints at 50 Hz')
    [(ok, reason)] = probe.set_parameters('setpoint', {'rate': 0.5})
    assert ok, reason
    # the old timer is gone once the change is answered: what is stamped later is the new one's
    t_set = probe.node.get_clock().now().nanoseconds

    def after():
        return [to_ns(m.header.stamp) for m in box if to_ns(m.header.stamp) > t_set]
    probe.wait_until(lambda: len(after()) >= 3, 30, 'three setpoints at the new rate')
    stamps = after()
    gaps = [(b - a) * 1e-9 for a, b in zip(stamps, stamps[1:])]
    assert min(gaps) > 1.0, gaps
    [(ok, reason)] = probe.set_parameters('setpoint', {'throttle': 2500.0})
    assert not ok and 'RC pulse' in reason, reason


def test_excite_mode_publishes_the_bounded_multisine_by_stamp(ros_graph):
    from bicopter_control.setpoints import Excitation
    ros_graph.start('bicopter_control', 'setpoint', '--ros-args', '-p', 'lockstep:=true',
                    '-p', 'use_sim_time:=true', '-p', 'mode:=excite', '-p', 'excite_start:=0.0',
                    '-p', 'throttle:=1650.0', '-p', 'excite_throttle:=40.0', '-p', 'f1:=5.0')
    probe = ros_graph.probe
    box = probe.collect(Vector3Stamped, 'setpoint/attitude', RELIABLE)
    clock = probe.node.create_publisher(Clock, '/clock', RELIABLE)
    now = 60 * STEP_NS
    probe.wait_until(lambda: clock.publish(Clock(clock=from_ns(now))) or
                     max((to_ns(m.header.stamp) for m in box), default=0) >= 68 * STEP_NS, 60,
                     'setpoints up to /clock + the lead')
    expect = Excitation(f0=0.1, f1=5.0, throttle=40.0, start=0.0).source(Setpoint(throttle=1650.0))
    moved = 0
    for m in box:
        sp = expect(to_ns(m.header.stamp) * 1e-9)
        assert math.isclose(m.vector.x, sp.roll, abs_tol=1e-12)
        assert math.isclose(m.vector.y, sp.pitch, abs_tol=1e-12)
        assert math.isclose(m.vector.z, sp.yaw, abs_tol=1e-12)
        moved += abs(m.vector.x) > 1e-3
    assert moved > 10
    # the throttle's excitation must stay an RC pulse: refused with the reason
    [(ok, reason)] = probe.set_parameters('setpoint', {'throttle': 1980.0})
    assert not ok and 'excite_throttle' in reason and 'RC pulse' in reason, reason
    [(ok, reason)] = probe.set_parameters('setpoint', {'excite_angle': 0.5})
    assert not ok and 'end stops' in reason, reason
