"""attitude_estimator as a process: a second publisher on ``imu/data_raw`` (a second vehicle on
the domain) is an ERROR on /diagnostics that names both, not a warning about odd stamps."""

from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import Imu

from bicopter_common.qos import SENSOR
from bicopter_common.stamps import from_ns
from bicopter_testing.harness import GraphProbe
from bicopter_estimation.node_feed import DiagnosticsWatch

P = 2_800_000
STATUS = 'attitude_estimator: input publishers'


def raw(k, offset_ns=0):
    """Sample ``k`` of a level IMU at rest (REP-145 raw)."""
    m = Imu()
    m.header.stamp = from_ns(k * P + offset_ns)
    m.header.frame_id = 'imu_link'
    m.orientation_covariance[0] = -1.0
    m.linear_acceleration.z = 9.81
    return m


def test_a_second_imu_on_the_domain_is_an_error_naming_both(ros_graph):
    ros_graph.start('bicopter_estimation', 'attitude_estimator', '--ros-args', '-p',
                    'calibration_time:=0.05')
    probe = ros_graph.probe
    watch = DiagnosticsWatch(probe.node)
    out = probe.collect(Imu, 'imu/data')
    # two vehicles' IMUs: nodes of the same name, each with its stream
    first, second = (GraphProbe(ros_graph.domain_id, 'imu') for _ in range(2))
    try:
        pub = first.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        k = 0

        def pump():
            nonlocal k
            k += 1
            pub.publish(raw(k))
            probe.spin(0.003)
            return out
        probe.wait_until(pump, 120, 'imu/data from the first stream')
        level, message, _ = watch.wait(probe, STATUS, lambda *s: True, 60)
        assert level == DiagnosticStatus.OK, message

        other = second.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
        other.publish(raw(1, offset_ns=P // 2))
        # the graph learns a publisher's endpoint before its node's name ('a node not known
        # yet' in the first reports): wait for the report that names both
        level, message, values = watch.wait(
            probe, STATUS, lambda lv, msg, *_: lv == DiagnosticStatus.ERROR
            and 'not known yet' not in msg, 60)
        assert message.startswith('imu/data_raw has 2 publishers (/imu (gid '), message
        assert message.count('/imu (gid ') == 2 and 'second vehicle' in message, message
        assert values['imu/data_raw'] == '2'

        second.node.destroy_publisher(other)
        level, message, _ = watch.wait(
            probe, STATUS, lambda lv, *_: lv != DiagnosticStatus.ERROR, 60)
        assert level == DiagnosticStatus.WARN and 'earlier more than one' in message, message
    finally:
        second.close()
        first.close()
