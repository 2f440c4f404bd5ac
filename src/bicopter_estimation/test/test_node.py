"""attitude_estimator as a process: stamps flow through, bad samples reach /diagnostics, and no
finite input, outlier stamp or foreign frame silences or kills it."""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import Imu

from bicopter_common.qos import RELIABLE, SENSOR
from bicopter_common.stamps import from_ns, to_ns

P = 2_800_000


def raw(k, acc=(0.0, 0.0, 9.81), gyro=(0.0, 0.0, 0.0), frame='imu_link', offset_ns=0):
    m = Imu()
    m.header.stamp = from_ns(k * P + offset_ns)
    m.header.frame_id = frame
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
    assert probe.set_parameters('attitude_estimator', {'acc_full_scale_g': 16.0})[0][0]
    assert not probe.set_parameters('attitude_estimator', {'acc_full_scale_g': 0.5})[0][0]
    assert probe.set_parameters('attitude_estimator', {'tau_acc': 3.0})[0][0]
    assert probe.get_parameters('attitude_estimator', ['tau_acc'])['tau_acc'] == 3.0
    assert proc.stop() == 0


def test_absurd_samples_outlier_stamps_and_foreign_frames_are_survived_and_reported(ros_graph):
    """A gyro of 1e200 rad/s used to end the node, one of 1e30 turned the attitude 132°, a stamp
    10 s ahead silenced it for 10 s, and a foreign frame_id went unnoticed."""
    proc, probe, pub = start(ros_graph)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    att = probe.collect(Vector3Stamped, 'attitude')
    k = 0

    def send(n, **kw):
        nonlocal k
        for _ in range(n):
            k += 1
            pub.publish(raw(k, **kw))
            probe.spin(0.003)
        return k

    def estimate_after(stamp_k):
        """Keep sending good samples until an estimate later than sample ``stamp_k`` is back."""
        probe.wait_until(lambda: any(to_ns(m.header.stamp) > stamp_k * P for m in att)
                         or send(1) and False, timeout=30.0,
                         what=f'an estimate after sample {stamp_k}\n' + ros_graph.logs())
        return att[-1]

    estimate_after(send(60))
    bad = send(1, gyro=(1e200, -1e200, 1e200))
    send(1, gyro=(1e30, 0.0, 0.0))
    send(1, offset_ns=10**10)        # 10 s in the future
    send(5, frame='camera_link')
    last = estimate_after(send(20))
    assert proc.alive(), ros_graph.logs()
    assert max(abs(last.vector.x), abs(last.vector.y)) < math.radians(0.5)
    assert to_ns(last.header.stamp) > bad * P

    def reported():
        for arr in diags:
            for st in arr.status:
                if st.name == 'attitude_estimator: attitude':
                    v = {kv.key: kv.value for kv in st.values}
                    if int(v['wrong_frame']) >= 5 and int(v['stamp_jumps']) >= 1:
                        return st, v
        return None
    st, values = probe.wait_until(lambda: reported() or send(1) and None, timeout=30.0,
                                  what='the counts on /diagnostics\n' + ros_graph.logs())
    assert values['gyro_implausible'] == '2' and values['wrong_frame_id'] == 'camera_link'
    warned = [s.message for arr in diags for s in arr.status
              if s.name == 'attitude_estimator: attitude' and s.level == DiagnosticStatus.WARN]
    text = ' | '.join(warned)
    assert "frame 'camera_link', expected 'imu_link'" in text, text
    assert 'gyro beyond its range 2' in text and 'dropped for their stamps' in text, text
    assert proc.stop() == 0


def test_a_disagreeing_accelerometer_raises_the_covariance_and_warns(ros_graph):
    """The gyro says still while the accelerometer turns 10°: imu/data's roll/pitch covariance
    rises above max_tilt_stddev (3°) and /diagnostics warns with the same stddev; with the bound
    raised at run time the same stddev is no warning."""
    proc, probe, pub = start(ros_graph)
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    out = probe.collect(Imu, 'imu/data')
    tilt = math.radians(10.0)
    tilted = (9.81 * math.sin(tilt), 0.0, 9.81 * math.cos(tilt))
    k = 0

    def send(acc):
        nonlocal k
        k += 1
        pub.publish(raw(k, acc=acc))
        probe.spin(0.003)

    def reports(since=0):
        return [(st, {kv.key: kv.value for kv in st.values}) for arr in diags[since:]
                for st in arr.status if st.name == 'attitude_estimator: attitude']

    def warned():
        for _ in range(10):  # level until 100 estimates are back (calibrated), then tilted
            send(tilted if len(out) >= 100 else (0.0, 0.0, 9.81))
        big = max((m.orientation_covariance[0] for m in out[-20:]), default=0.0)
        warn = [(st, v) for st, v in reports() if st.level == DiagnosticStatus.WARN
                and 'tilt stddev' in st.message and float(v['tilt_stddev_peak_deg']) > 3.0]
        return warn[0] if math.sqrt(big) > math.radians(3.5) and warn else None
    st, values = probe.wait_until(warned, timeout=120.0, what='a raised covariance and its WARN\n'
                                  + ros_graph.logs())
    assert 'max_tilt_stddev 3.0°' in st.message, st.message
    assert out[-1].orientation_covariance[4] == out[-1].orientation_covariance[0]
    ok, reason = probe.set_parameters('attitude_estimator', {'max_tilt_stddev': 2.0})[0]
    assert not ok and 'max_tilt_stddev' in reason, reason
    assert probe.set_parameters('attitude_estimator', {'max_tilt_stddev': 0.5})[0][0]
    seen = len(diags)

    def quiet():
        for _ in range(10):
            send(tilted)
        later = [(st, v) for st, v in reports(seen) if float(v['tilt_stddev_peak_deg']) > 3.0]
        return later[-1] if later else None
    st, values = probe.wait_until(quiet, timeout=60.0, what='a report after the change')
    assert 'tilt stddev' not in st.message, st.message
    assert proc.stop() == 0
