"""attitude_estimator as a process: stamps flow through, bad samples reach /diagnostics."""

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu

from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_common.stamps import from_ns, to_ns

P = 2_800_000


def raw(k, acc=(0.0, 0.0, 9.81), gyro=(0.0, 0.0, 0.0)):
    m = Imu()
    m.header.stamp = from_ns(k * P)
    m.header.frame_id = 'imu_link'
    m.orientation_covariance[0] = -1.0
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = gyro
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = acc
    return m


def start(ros_graph, *params):
    args = ['--ros-args', '-p', 'calibration_time:=0.05']
    for p in params:
        args += ['-p', p]
    proc = ros_graph.start('bicopter_estimation', 'attitude_estimator', *args)
    probe = ros_graph.probe
    pub = probe.node.create_publisher(Imu, 'imu/data_raw', SENSOR)
    return proc, probe, pub


def test_imu_data_and_attitude_carry_the_sample_stamp(ros_graph):
    # imu_link rolled 90° on base_link: the imu's y axis is base up
    proc, probe, pub = start(ros_graph, 'mounting_rpy:=[1.5707963267948966, 0.0, 0.0]')
    out = probe.collect(Imu, 'imu/data')
    att = probe.collect(Vector3Stamped, 'attitude')
    k = 0

    def pump():
        nonlocal k
        k += 1
        pub.publish(raw(k, acc=(0.0, 9.81, 0.0), gyro=(0.0, 0.0, 0.1)))
        probe.spin(0.003)
        return len(out) >= 60 and len(att) >= 60
    probe.wait_until(pump, timeout=60.0, what='imu/data and attitude\n' + ros_graph.logs())
    sent = {i * P for i in range(1, k + 1)}
    assert {to_ns(m.header.stamp) for m in out} <= sent
    last = out[-1]
    assert last.header.frame_id == 'base_link'
    assert abs(last.orientation.w - 1.0) < 1e-3  # level base_link
    assert abs(last.angular_velocity.z) < 1e-6   # imu z (0.1 rad/s) is base −y, calibrated away
    a = att[-1]
    assert a.header.frame_id == 'base_link' and to_ns(a.header.stamp) in sent
    assert max(abs(a.vector.x), abs(a.vector.y)) < math.radians(0.5)
    # a repeated stamp (lockstep resend) re-publishes the cached output
    probe.wait_until(lambda: any(to_ns(m.header.stamp) == k * P for m in out), timeout=20.0,
                     what='the last sample\'s estimate')
    before = sum(to_ns(m.header.stamp) == k * P for m in out)
    pub.publish(raw(k, acc=(0.0, 0.0, 50.0)))
    probe.wait_until(lambda: sum(to_ns(m.header.stamp) == k * P for m in out) > before,
                     timeout=20.0, what='re-published estimate')
    again = [m for m in out if to_ns(m.header.stamp) == k * P]
    assert again[-1].orientation == again[0].orientation
    assert proc.stop() == 0


def test_bad_samples_are_counted_on_diagnostics(ros_graph):
    proc, probe, pub = start(ros_graph)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    out = probe.collect(Imu, 'imu/data')
    k = 0

    def counted():
        nonlocal k
        k += 1
        bad = k % 10 == 0
        pub.publish(raw(k, acc=(math.nan, 0.0, 9.81) if bad else (0.0, 0.0, 9.81)))
        probe.spin(0.003)
        for arr in diags:
            for st in arr.status:
                if st.name == 'attitude_estimator: attitude':
                    v = {kv.key: kv.value for kv in st.values}
                    if int(v.get('non_finite', 0)) >= 3:
                        return v
        return None
    values = probe.wait_until(counted, timeout=60.0, what='non_finite count\n' + ros_graph.logs())
    assert values['method'] == 'quaternion'
    assert out, 'estimates kept coming'
    # parameters: ranges and read-only are enforced with a reason, gains change at run time
    results = probe.set_parameters('attitude_estimator', {'tau_acc': -1.0})
    assert not results[0][0]
    results = probe.set_parameters('attitude_estimator', {'method': 'vqf'})
    assert not results[0][0]
    results = probe.set_parameters('attitude_estimator', {'acc_min_g': 0.9, 'acc_max_g': 1.0})
    assert all(r[0] for r in results)
    results = probe.set_parameters('attitude_estimator', {'acc_max_g': 1.0, 'acc_min_g': 1.0})
    assert not all(r[0] for r in results)
    assert probe.set_parameters('attitude_estimator', {'tau_acc': 3.0})[0][0]
    assert probe.get_parameters('attitude_estimator', ['tau_acc'])['tau_acc'] == 3.0
    assert proc.stop() == 0
