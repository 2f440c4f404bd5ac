"""Offline re-estimation: replay a bag's ``imu/data_raw`` into an ``attitude_estimator`` with other
parameters, record its estimate with the replayed ground truth, and measure it (docs/bags.md)."""

import math

from rclpy.serialization import serialize_message
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from bicopter_bags.info import bag_info
from bicopter_bags.writer import BagWriter
from bicopter_common.msgtypes import message_definition
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.rotations import quat_conjugate, quat_from_rpy, quat_rotate
from bicopter_common.stamps import from_sec
from bicopter_tools.analysis import metrics
from bicopter_tools.analysis.series import load_run

PERIOD = 0.0028
ROLL = math.radians(10.0)
PITCH = math.radians(-5.0)
SECONDS = 5.0


def write_run_bag(path):
    """What a recording of the simulator holds: a still, tilted IMU and its ground truth."""
    w = BagWriter(path, fsync=False)
    raw = w.add_topic('/imu/data_raw', 'sensor_msgs/msg/Imu',
                      *message_definition('sensor_msgs/msg/Imu'))
    state = w.add_topic('/sim/state', 'nav_msgs/msg/Odometry',
                        *message_definition('nav_msgs/msg/Odometry'))
    q = quat_from_rpy(ROLL, PITCH, 0.0)
    ax, ay, az = quat_rotate(quat_conjugate(q), (0.0, 0.0, 9.80665))  # specific force, body
    for k in range(1, int(SECONDS / PERIOD)):
        t = k * PERIOD
        imu = Imu()
        imu.header.stamp = from_sec(100.0 + t)
        imu.header.frame_id = 'imu_link'
        imu.orientation_covariance[0] = -1.0
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = \
            ax, ay, az
        w.write(raw, int((100.0 + t) * 1e9), serialize_message(imu))
        odo = Odometry()
        odo.header.stamp = imu.header.stamp
        o = odo.pose.pose.orientation
        o.w, o.x, o.y, o.z = q
        w.write(state, int((100.0 + t) * 1e9), serialize_message(odo))
    w.close()
    return path


def test_replayed_imu_into_a_differently_tuned_estimator(ros_graph, tmp_path):  # noqa: F811
    run = write_run_bag(tmp_path / 'run')
    ros_graph.start('bicopter_estimation', 'attitude_estimator', '--ros-args',
                    '-p', 'method:=complementary', '-p', 'cutoff_hz:=0.5',
                    '-p', 'calibration_time:=0.5', '-p', 'lockstep:=true')  # reliable: no drops
    ros_graph.start('bicopter_bags', 'recorder', '--ros-args', '-p', f'output_dir:={tmp_path}',
                    '-p', 'bag_name:=reestimated', '-p', 'topics:=[/attitude,/sim/state]')
    probe = ros_graph.probe
    replay = ros_graph.start('bicopter_bags', 'replay', '--ros-args', '-p', f'bag:={run}',
                             '-p', 'topics:=[/imu/data_raw,/sim/state]', '-p', 'rate:=1.0',
                             '-p', 'delay:=2.0', '-p', 'wait_for_subscribers:=1')
    probe.wait_until(lambda: not replay.alive(), timeout=60, what='the replay to finish')
    assert replay.proc.returncode == 0, ros_graph.logs()
    resp = probe.call(Trigger, 'recorder/stop', Trigger.Request())
    assert resp.success, ros_graph.logs()
    counts = {t['name']: t['count'] for t in bag_info(tmp_path / 'reestimated')['topics']}
    # a loaded machine may drop some samples between nodes; the comparison needs enough of them
    assert counts['/attitude'] > 500 and counts['/sim/state'] > 1000, (counts, ros_graph.logs())
    result = metrics.rmse_table(load_run(tmp_path / 'reestimated'), start=3.0)
    err = result['estimate_vs_truth']
    assert err['roll'] < 1.0 and err['pitch'] < 1.0, (result, ros_graph.logs())
    # and it really is the tilt, not a trivially zero comparison
    assert result['truth_vs_setpoint']['roll'] > 9.0
