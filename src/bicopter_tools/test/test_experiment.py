"""``bicopter experiment paper``: the table from recorded bags, and one short lockstep run."""

import math

import pytest
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from bicopter_bags.writer import BagWriter
from bicopter_common.msgtypes import message_definition
from bicopter_common.rotations import quat_from_rpy
from bicopter_common.stamps import from_sec
from bicopter_testing.harness import DomainLease
from bicopter_tools.experiments import (PAPER_RUNS, markdown_table, outcomes_json, run_paper)


class FakeResult:
    failed_node = ''
    stopped_by = 'duration'
    error = ''


def fake_launch(calls, error=''):
    """Stands in for the launcher: writes the bag the recorder would have written."""
    def launch(profile, wind_knots, duration, seed, clock, record, overrides, domain_id,
               rmse_skip):
        calls.append((profile, wind_knots, duration, seed, clock))
        w = BagWriter(f'{record}/{overrides["recorder.bag_name"]}', fsync=False)
        att = w.add_topic('/attitude', 'geometry_msgs/msg/Vector3Stamped',
                          *message_definition('geometry_msgs/msg/Vector3Stamped'))
        state = w.add_topic('/sim/state', 'nav_msgs/msg/Odometry',
                            *message_definition('nav_msgs/msg/Odometry'))
        for k in range(1, int(duration / 0.0028) + 1):
            t = k * 0.0028
            est = Vector3Stamped()
            est.header.stamp = from_sec(t)
            # 1° roll error before the window (must not count), 2° in it
            est.vector.x = math.radians(1.0 if t < 1.0 else 2.0)
            est.vector.y = math.radians(-3.0)
            w.write(att, int(t * 1e9), serialize_message(est))
            odo = Odometry()
            odo.header.stamp = from_sec(t)
            q = quat_from_rpy(0.0, math.radians(-2.0), 0.0)
            o = odo.pose.pose.orientation
            o.w, o.x, o.y, o.z = q
            w.write(state, int(t * 1e9), serialize_message(odo))
        w.close()
        result = FakeResult()
        result.error = error
        return result
    return launch


def test_table_from_recorded_runs(tmp_path):
    calls, progress = [], []
    outcomes = run_paper(tmp_path, duration=2.0, seed=7, skip=1.0,
                         only=['testbed_9kn', 'flight'], launch_fn=fake_launch(calls),
                         progress=lambda *a: progress.append(a), plots=False)
    assert calls == [('testbed', 9.0, 3.0, 7, 'lockstep'), ('flight', 0.0, 3.0, 7, 'lockstep')]
    assert [p[:2] for p in progress] == [(0, 2), (1, 2), (1, 2), (2, 2)]
    o = outcomes[0]
    assert o.ok and o.samples == pytest.approx(2.0 / 0.0028, abs=2)
    assert o.rmse_estimate_deg['roll'] == pytest.approx(2.0, abs=1e-6)
    assert o.rmse_estimate_deg['pitch'] == pytest.approx(3.0, abs=1e-6)
    assert o.rmse_truth_deg['pitch'] == pytest.approx(2.0, abs=1e-6)
    assert o.rmse_estimate_vs_truth_deg['pitch'] == pytest.approx(1.0, abs=1e-6)
    table = markdown_table(outcomes, 2.0)
    assert '| testbed_9kn | 2.7628 | 2.0000 | 0.0000 | 4.2332 | 3.0000 | 2.0000 |' in table
    assert 'flight: the true yaw oscillates ±0.0° (half its peak-to-peak' in table
    data = outcomes_json(outcomes, 2.0, 7)
    assert data['runs'][1]['paper_rmse_deg'] == {'roll': 2.3728, 'pitch': 4.4219}
    with pytest.raises(ValueError, match='exists already'):
        run_paper(tmp_path, only=['flight'], launch_fn=fake_launch([]))
    with pytest.raises(ValueError, match='unknown run nope'):
        run_paper(tmp_path / 'x', only=['nope'], launch_fn=fake_launch([]))


def test_a_run_that_ended_in_error_is_not_measured(tmp_path):
    stray = 'stray publisher on imu/data_raw: /stray_imu is not a node of this run'
    outcomes = run_paper(tmp_path, duration=2.0, skip=1.0, only=['flight'], plots=False,
                         launch_fn=fake_launch([], error=stray))
    assert not outcomes[0].ok and outcomes[0].message == f'run ended in error: {stray}'


def test_paper_values_are_the_papers():
    values = {r.name: r.paper_rmse_deg for r in PAPER_RUNS}
    assert values['testbed_10kn'] == {'roll': 3.9183, 'pitch': 9.9868}
    assert [r.wind_knots for r in PAPER_RUNS] == [8.0, 9.0, 10.0, 0.0]


@pytest.mark.process
def test_one_short_lockstep_run_is_recorded_and_measured(tmp_path):
    lease = DomainLease()
    try:
        outcomes = run_paper(tmp_path, duration=0.3, skip=0.2, only=['testbed_8kn'],
                             domain_id=lease.domain_id)
    finally:
        lease.release()
    o = outcomes[0]
    assert o.ok, o.message
    assert o.samples > 50  # 0.3 s at 2.8 ms ≈ 107, minus what the recorder missed
    assert all(math.isfinite(v) for v in o.rmse_estimate_deg.values())
    assert (tmp_path / 'testbed_8kn' / 'metadata.yaml').exists()
    assert (tmp_path / 'testbed_8kn_attitude.png').exists()
