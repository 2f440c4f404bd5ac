"""Analysis numbers on a synthetic bag whose answers are known in closed form."""

import json
import math

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from bicopter_bags.writer import BagWriter
from bicopter_common.conventions import aircraft_deg_to_flu, flu_to_aircraft_deg
from bicopter_common.msgtypes import message_definition
from bicopter_common.rotations import quat_from_rpy
from bicopter_common.stamps import from_sec
from bicopter_tools.analysis import metrics, report
from bicopter_tools.analysis.plots import plot_attitude
from bicopter_tools.analysis.series import load_run

RATE = 100.0
DURATION = 10.0
TAU = 0.3            # s, first-order roll response to the step
STEP_T = 2.0         # s
STEP = math.radians(10.0)
PITCH_BIAS = math.radians(1.0)
YAW = math.radians(2.0)
T0 = 50.0            # stamp of the first sample


def true_roll(t):
    return np.where(t < STEP_T, 0.0, STEP * (1 - np.exp(-(t - STEP_T) / TAU)))


def write_synthetic_bag(path):
    w = BagWriter(path, fsync=False)

    def topic(name, type_name):
        return w.add_topic(name, type_name, *message_definition(type_name))
    att = topic('/attitude', 'geometry_msgs/msg/Vector3Stamped')
    state = topic('/sim/state', 'nav_msgs/msg/Odometry')
    sp = topic('/setpoint/attitude', 'geometry_msgs/msg/Vector3Stamped')
    terms = topic('/control/roll/terms', 'geometry_msgs/msg/Vector3Stamped')
    act = topic('/actuators/command', 'sensor_msgs/msg/JointState')
    n = int(DURATION * RATE)
    for k in range(n):
        t = k / RATE
        stamp = from_sec(T0 + t)
        ns = int(round((T0 + t) * 1e9))
        roll = float(true_roll(np.array(t)))
        odo = Odometry()
        odo.header.stamp = stamp
        q = quat_from_rpy(roll, 0.0, YAW)
        o = odo.pose.pose.orientation
        o.w, o.x, o.y, o.z = q
        w.write(state, ns, serialize_message(odo))
        est = Vector3Stamped()
        est.header.stamp = stamp
        est.vector.x, est.vector.y, est.vector.z = roll, PITCH_BIAS, YAW
        w.write(att, ns, serialize_message(est))
        if k == 0 or abs(t - STEP_T) < 1e-9:
            s = Vector3Stamped()
            s.header.stamp = stamp
            s.vector.x = STEP if t >= STEP_T else 0.0
            w.write(sp, ns, serialize_message(s))
        term = Vector3Stamped()
        term.header.stamp = stamp
        term.vector.x, term.vector.y, term.vector.z = 3.0, -1.0, 0.0
        w.write(terms, ns, serialize_message(term))
        js = JointState(name=['motor_left', 'servo_left'])
        js.header.stamp = stamp
        js.effort = [1850.0 if 4.0 <= t < 5.0 else 1500.0, 1500.0]
        w.write(act, ns, serialize_message(js))
    w.close()
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return write_synthetic_bag(tmp_path_factory.mktemp('analysis') / 'run')


def test_rmse_per_axis(bag):
    run = load_run(bag)
    assert len(run.estimate) == 1000 and run.estimate.t[0] == 0.0
    table = metrics.rmse_table(run)
    assert table['estimate_vs_truth']['roll'] == pytest.approx(0.0, abs=1e-6)
    assert table['estimate_vs_truth']['pitch'] == pytest.approx(1.0, abs=1e-6)
    assert table['estimate_vs_truth']['yaw'] == pytest.approx(0.0, abs=1e-6)
    assert table['estimate_vs_setpoint']['yaw'] == pytest.approx(2.0, abs=1e-6)
    t = run.estimate.t
    sp = np.where(t >= STEP_T, STEP, 0.0)
    expected = math.degrees(math.sqrt(np.mean((true_roll(t) - sp) ** 2)))
    assert table['truth_vs_setpoint']['roll'] == pytest.approx(expected, rel=1e-6)
    # a window that leaves out the step transient: only the exponential tail remains
    late = metrics.rmse_table(run, start=STEP_T + 5 * TAU)
    assert late['truth_vs_setpoint']['roll'] < 0.1


def test_step_metrics_of_a_first_order_response(bag):
    steps = metrics.steps(metrics_run := load_run(bag))
    assert len(steps) == 1 and metrics_run.setpoint is not None
    s = steps[0]
    assert s['axis'] == 'roll' and s['t_s'] == pytest.approx(STEP_T)
    assert s['to_deg'] == pytest.approx(10.0)
    assert s['rise_s'] == pytest.approx(TAU * math.log(9), abs=0.011)  # 10 ms samples
    assert s['overshoot_pct'] == pytest.approx(0.0)
    assert s['settling_s'] == pytest.approx(TAU * math.log(20), abs=0.011)  # ±0.5° = 5 %


def test_step_metrics_overshoot_and_never_settling():
    t = np.linspace(0, 1, 101)
    y = 1.0 + 0.2 * np.sin(20 * t) * np.exp(-t)  # starts at the setpoint, swings ±20 %
    m = metrics.step_metrics(t, y, 0.0, 1.0, 0.0, band_fraction=0.01, band_min=0.0)
    assert m['overshoot_pct'] == pytest.approx(100 * np.max(y - 1.0), rel=1e-9)
    assert m['settling_s'] is None


def test_pid_terms_and_saturation(bag):
    run = load_run(bag)
    terms = metrics.pid_terms(run)
    assert terms['roll']['P'] == pytest.approx(3.0) and terms['roll']['I'] == pytest.approx(1.0)
    assert terms['roll']['P_share'] == pytest.approx(0.75)
    sat = metrics.saturation(run)
    assert sat['motor_left']['seconds'] == pytest.approx(1.0, abs=1e-6)
    assert sat['motor_left']['fraction'] == pytest.approx(0.1, abs=1e-6)
    assert sat['servo_left']['seconds'] == 0.0


def test_reports_and_plot(bag, tmp_path):
    result = metrics.analyze(load_run(bag))
    md = report.markdown(result)
    assert '| estimate vs true attitude | 0.0000 | 1.0000 | 0.0000 |' in md
    assert 'rise 10–90 %' in md and 'motor_left' in md
    rows = report.to_csv(result).splitlines()
    assert rows[0] == 'section,item,metric,value'
    values = {tuple(r.split(',')[:3]): r.split(',')[3] for r in rows[1:]}
    assert float(values['rmse_deg', 'estimate_vs_truth', 'pitch']) == pytest.approx(1.0)
    assert json.loads(report.to_json(result))['pid_terms']['roll']['P'] == pytest.approx(3.0)
    png = plot_attitude(load_run(bag), tmp_path / 'fig.png')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_aircraft_sign_convention():
    roll, pitch, yaw = flu_to_aircraft_deg(math.radians(5), math.radians(5), math.radians(5))
    assert (round(float(roll), 9), round(float(pitch), 9), round(float(yaw), 9)) == (5, -5, -5)
    back = aircraft_deg_to_flu(roll, pitch, yaw)
    assert np.allclose(back, [math.radians(5)] * 3)
