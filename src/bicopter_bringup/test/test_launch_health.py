"""The launcher's verdicts without a graph run: a degraded loop in the summary, estimates off the
plant's timeline, stray publishers named."""

from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu

from bicopter_bringup.launcher import RunResult, degraded_line, on_timeline, stray_publishers
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import SENSOR
from bicopter_testing.harness import GraphProbe

DEGRADED = {'name': 'mixer: loop health', 'values': {
    'plan_hz': '357.1', 'run_rate_pct': '48.2', 'run_latency_p99_ms': '31.5',
    'run_missed_pct': '51.6', 'run_saturated_pct': '62.0', 'run_s': '30.1', 'warn_s': '24.50',
    'error_s': '3.25', 'worst': 'ERROR'}}


def test_a_degraded_loop_is_one_line_with_the_run_figures():
    assert degraded_line(DEGRADED) == (
        'loop degraded (mixer: loop health, worst ERROR): out of plan 24.50 s of 30.1 s, past '
        'the error limits 3.25 s; over the run: rate 48.2 % of 357.1 Hz, latency p99 31.5 ms, '
        'missed 51.6 %, saturated 62.0 %')
    assert degraded_line({}) == ''
    assert degraded_line({'values': dict(DEGRADED['values'], worst='OK')}) == ''
    lockstep = {'values': dict(DEGRADED['values'], run_latency_p99_ms='n/a', worst='WARN')}
    assert 'latency' not in degraded_line(lockstep)
    r = RunResult('testbed', 'realtime', 8.0, 1, 30.0, samples=10, health=DEGRADED)
    assert r.ok and r.summary().splitlines()[-2] == degraded_line(DEGRADED)


def test_only_estimates_on_the_plant_timeline_count():
    truth = {0.0, 0.0028, 0.0056}
    att = [(0.0, 0.1), (0.0028, 0.2), (0.0042, 9.0), (0.0056, 0.3), (0.0084, 0.4)]
    kept, off = on_timeline(att, truth)
    assert [r[0] for r in kept] == [0.0, 0.0028, 0.0056]
    assert off == 1  # 0.0042; 0.0084 is after the last step seen, not counted
    assert on_timeline(att, set()) == ([], 0)


def test_stray_publishers_are_named(ros_graph):  # noqa: F811
    monitor = GraphProbe(ros_graph.domain_id, 'launch_monitor')
    ours = GraphProbe(ros_graph.domain_id, 'attitude_estimator')
    strangers = []
    own = {'attitude_estimator', 'imu'}

    def named_stray(*topics):
        line, named = stray_publishers(monitor.node, own, topics)
        return line if named else ''
    try:
        ours.node.create_publisher(Vector3Stamped, 'attitude', SENSOR)
        monitor.wait_until(lambda: monitor.node.get_publishers_info_by_topic('attitude') and
                           monitor.node.get_publishers_info_by_topic('attitude')[0].node_name ==
                           'attitude_estimator', 30, 'our publisher in the graph')
        assert stray_publishers(monitor.node, own, ('attitude', 'imu/data_raw')) == ('', True)

        strangers.append(GraphProbe(ros_graph.domain_id, 'stray_pub'))
        strangers[-1].node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        line = monitor.wait_until(lambda: named_stray('attitude', 'imu/data_raw'), 30,
                                  'the stray publisher')
        assert line.startswith('stray publisher on imu/data_raw: /stray_pub (gid 01.'), line
        assert line.endswith("is not a node of this run (each loop topic has one publisher, "
                             "the graph's own)"), line

        # a second vehicle's estimator: the same name, so two publishers of one topic
        strangers.append(GraphProbe(ros_graph.domain_id, 'attitude_estimator'))
        strangers[-1].node.create_publisher(Vector3Stamped, 'attitude', SENSOR)
        line = monitor.wait_until(lambda: named_stray('attitude'), 30, 'the second estimator')
        assert line.startswith('attitude has 2 publishers (/attitude_estimator (gid ')
        assert line.count('/attitude_estimator (gid ') == 2, line
    finally:
        for probe in strangers + [ours, monitor]:
            probe.close()
