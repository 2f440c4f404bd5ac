"""The plant and imu nodes as processes: sample timing, static reading, lockstep, a stall, bad
input."""

import statistics

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from bicopter_common.qos import LOCKSTEP, RELIABLE, SENSOR
from bicopter_common.stamps import to_ns

PERIOD_NS = 2_800_000
QUIET_IMU = ['-p', 'gyro_bias_sigma:=0.0', '-p', 'accel_bias_sigma:=0.0',
             '-p', 'gyro_bias_walk:=0.0', '-p', 'accel_bias_walk:=0.0']
NAMES = ['servo_right', 'motor_left', 'servo_left', 'motor_right']  # any order, by name


def _status(diags, name):
    for arr in reversed(diags):
        for st in arr.status:
            if st.name == name:
                return st.level, {kv.key: kv.value for kv in st.values}
    return None, {}


def test_imu_samples_are_one_period_apart_and_read_gravity(ros_graph):
    ros_graph.start('bicopter_sim', 'plant')
    ros_graph.start('bicopter_sim', 'imu', '--ros-args', *QUIET_IMU)
    msgs = ros_graph.probe.wait_messages(Imu, 'imu/data_raw', count=300, timeout=60)
    stamps = [to_ns(m.header.stamp) for m in msgs]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert all(g > 0 and g % PERIOD_NS == 0 for g in gaps), [g for g in gaps if g % PERIOD_NS]
    assert statistics.median(gaps) == PERIOD_NS
    assert stamps[0] % PERIOD_NS == 0
    m = msgs[-1]
    assert m.header.frame_id == 'imu_link' and m.orientation_covariance[0] == -1.0
    assert m.linear_acceleration_covariance[0] > 0 and m.angular_velocity_covariance[8] > 0
    z = statistics.fmean(m.linear_acceleration.z for m in msgs)
    x = statistics.fmean(m.linear_acceleration.x for m in msgs)
    wx = statistics.fmean(m.angular_velocity.x for m in msgs)
    assert abs(z - 9.81) < 0.02 and abs(x) < 0.02 and abs(wx) < 0.005


def test_lockstep_waits_for_each_command_and_advances_one_period(ros_graph):
    ros_graph.start('bicopter_sim', 'plant', '--ros-args', '-p', 'lockstep:=true',
                    '-p', 'lockstep_resend_s:=0.1')
    ros_graph.start('bicopter_sim', 'imu', '--ros-args', '-p', 'lockstep:=true')
    probe = ros_graph.probe
    clocks = probe.collect(Clock, '/clock', RELIABLE)
    raw = probe.collect(Imu, 'imu/data_raw', LOCKSTEP)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    pub = probe.node.create_publisher(JointState, 'actuators/command', LOCKSTEP)
    probe.wait_until(lambda: raw, 60, 'the first imu/data_raw sample')
    assert to_ns(raw[0].header.stamp) == 0
    # no command: the plant re-sends step 0 (same stamps), time does not move
    probe.wait_until(lambda: len(clocks) >= 3 and len(raw) >= 2, 30, 're-sends of step 0')
    assert {to_ns(c.clock) for c in clocks} == {0}
    assert {to_ns(m.header.stamp) for m in raw} == {0}  # the imu node re-publishes its sample
    assert len({m.linear_acceleration.z for m in raw}) == 1  # unchanged, no new noise drawn
    seen = []
    for k in range(20):
        stamp = raw[-1].header.stamp
        effort = [1500.0, 1600.0, 1500.0, 1600.0] if k != 5 else [float('nan')] * 4
        pub.publish(JointState(header=Header(stamp=stamp), name=NAMES, effort=effort))
        probe.wait_until(lambda: to_ns(raw[-1].header.stamp) > to_ns(stamp), 30,
                         f'the sample after command {k}')
        seen.append(to_ns(raw[-1].header.stamp))
    assert seen == [(k + 1) * PERIOD_NS for k in range(20)]
    probe.wait_until(lambda: to_ns(clocks[-1].clock) == 20 * PERIOD_NS, 30, '/clock at step 20')
    # /clock every clock_period = 10 ms: every 4th step (11.2 ms)
    assert {to_ns(c.clock) for c in clocks} == {k * 4 * PERIOD_NS for k in range(6)}
    # a command with an old stamp does not step the plant
    pub.publish(JointState(header=Header(stamp=raw[0].header.stamp), name=NAMES,
                           effort=[1500.0] * 4))

    def plant_status():
        return _status(diags, 'plant: actuator commands')[1]

    probe.wait_until(lambda: plant_status().get('old_stamps', '0') != '0', 30,
                     'the old command counted on /diagnostics')
    status = plant_status()
    assert status['nonfinite'] == '4' and status['commands'] == '20'
    assert to_ns(clocks[-1].clock) == 20 * PERIOD_NS


def test_lockstep_without_progress_reports_a_stall_on_the_wall_clock(ros_graph):
    # nothing answers step 0: sim time stands still, so the report must run on the wall clock
    ros_graph.start('bicopter_sim', 'plant', '--ros-args', '-p', 'lockstep:=true',
                    '-p', 'use_sim_time:=true', '-p', 'lockstep_resend_s:=0.1',
                    '-p', 'stall_timeout_s:=1.0')
    probe = ros_graph.probe
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    ideal = probe.collect(Imu, 'sim/imu_ideal', LOCKSTEP)
    pub = probe.node.create_publisher(JointState, 'actuators/command', LOCKSTEP)

    def stepping():
        for arr in reversed(diags):
            for st in arr.status:
                if st.name == 'plant: stepping':
                    return st
        return None

    # a command stamped ahead of the step (computed from a sample the plant never sent) is not
    # the answer, and the report says so
    probe.wait_until(lambda: ideal and pub.get_subscription_count(), 60, 'the plant')
    ahead = Header(stamp=Time(sec=0, nanosec=PERIOD_NS + 1000))
    pub.publish(JointState(header=ahead, name=NAMES, effort=[1500.0] * 4))
    probe.wait_until(lambda: stepping() and stepping().level == DiagnosticStatus.ERROR and
                     'ahead of the step' in stepping().message, 60, 'the stall on /diagnostics')
    st = stepping()
    assert st.message.startswith('lockstep stalled: no step for'), st.message
    assert 'waiting for actuators/command stamped 0.000000 s' in st.message, st.message
    assert 'last command was stamped 0.002801 s (1 ahead of the step' in st.message, st.message
    pub.publish(JointState(header=Header(stamp=ideal[-1].header.stamp), name=NAMES,
                           effort=[1500.0] * 4))

    def after_the_step():
        return [st for arr in diags for st in arr.status if st.name == 'plant: stepping' and
                {kv.key: kv.value for kv in st.values}.get('steps') == '1']

    probe.wait_until(after_the_step, 60, 'progress again')
    # the step was taken; a report after it is OK, or (should the machine be so slow that the
    # next report comes a stall timeout later) a new stall one step on, never the old one
    for st in after_the_step():
        assert st.level == DiagnosticStatus.OK or 'at sim time 0.0028 s' in st.message, st.message


def test_bad_start_up_parameters_exit_with_one_line(ros_graph):
    proc = ros_graph.start('bicopter_sim', 'plant', '--ros-args', '-p', 'substeps:=1')
    proc.proc.wait(60)
    out = proc.output()
    assert proc.proc.returncode == 2
    assert 'physics rate must be ≥ 1 kHz' in out and 'Traceback' not in out
    proc = ros_graph.start('bicopter_sim', 'plant', '--ros-args', '-p', 'profile:=nope')
    proc.proc.wait(60)
    assert proc.proc.returncode == 2 and "no vehicle profile 'nope'" in proc.output()


def test_real_time_bad_and_stale_commands_and_parameter_checks(ros_graph):
    ros_graph.start('bicopter_sim', 'plant', '--ros-args', '-p', 'command_timeout_s:=0.3')
    probe = ros_graph.probe
    probe.wait_messages(Imu, 'sim/imu_ideal', count=1, timeout=60)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    acts = probe.collect(JointState, 'sim/actuators')
    pub = probe.node.create_publisher(JointState, 'actuators/command', SENSOR)
    probe.wait_until(lambda: pub.get_subscription_count() > 0, 30, 'the plant subscribing')

    def command_until_applied(effort, applied):
        def sent_and_seen():
            pub.publish(JointState(name=NAMES, effort=effort))
            return acts and list(acts[-1].effort) == applied
        probe.wait_until(sent_and_seen, 30, f'{applied} applied')

    command_until_applied([1700.0, 1700.0, 1600.0, 1400.0], [1700.0, 1400.0, 1600.0, 1700.0])
    # by name: servo_right keeps 1700 through its NaN, motor_left 9999 is clamped to 2000
    command_until_applied([float('nan'), 9999.0, 1600.0, 1400.0], [2000.0, 1400.0, 1600.0, 1700.0])
    # commands stop: after the timeout the ESCs stop the motors, servos hold
    probe.wait_until(lambda: _status(diags, 'plant: actuator commands')[1].get('stale_events')
                     == '1', 30, 'the stale command reported')
    level, values = _status(diags, 'plant: actuator commands')
    assert level == DiagnosticStatus.WARN
    assert int(values['nonfinite']) >= 1 and int(values['clamped']) >= 1
    probe.wait_until(lambda: list(acts[-1].effort) == [1000.0, 1000.0, 1600.0, 1700.0], 30,
                     'motors stopped, servos holding')
    [(ok, reason)] = probe.set_parameters('plant', {'servo_dir_left': 0})
    assert not ok and '+1 or -1' in reason
    [(ok, reason)] = probe.set_parameters('plant', {'turbulence': 'karman'})
    assert not ok and 'dryden' in reason
    [(ok, _)] = probe.set_parameters('plant', {'wind_speed_knots': 9.0})
    assert ok
    assert probe.get_parameters('plant', ['wind_speed_knots']) == {'wind_speed_knots': 9.0}


def test_real_time_samples_leave_after_their_stamp_and_commands_are_held(ros_graph):
    """Real time: the plant's timer sits on the stamp grid (no sample arrives before its stamp),
    and a command sent reaches the plant's actuators (zero-order hold). How late samples leave,
    and whether a command is applied to a period that began before it was sent (it can be once
    the plant lags behind the wall clock on a loaded machine), depend on the load:
    benchmarks/bench_plant_timer.py measures both."""
    import time
    ros_graph.start('bicopter_sim', 'plant')
    probe = ros_graph.probe
    got = []  # (stamp ns, receive ns) of the period-boundary sim/imu_ideal samples
    probe.node.create_subscription(
        Imu, 'sim/imu_ideal', lambda m: got.append((to_ns(m.header.stamp), time.time_ns()))
        if to_ns(m.header.stamp) % PERIOD_NS == 0 else None, SENSOR)
    acts = probe.collect(JointState, 'sim/actuators')
    pub = probe.node.create_publisher(JointState, 'actuators/command', SENSOR)
    probe.wait_until(lambda: len(got) >= 200 and pub.get_subscription_count() > 0, 300,
                     '200 samples and the plant subscribing')
    assert min(r - s for s, r in got) > 0, 'a sample arrived before its stamp'
    pub.publish(JointState(name=['motor_left'], effort=[1234.0]))
    probe.wait_until(lambda: acts and acts[-1].effort[0] == 1234.0, 300, 'the command applied')
