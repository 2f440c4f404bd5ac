"""The node's core: calibration, stamps, bad input, mounting, settings."""

import math

import pytest

from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig, rotate_covariance
from bicopter_estimation.quaternion import euler_zyx, from_euler_zyx, gravity

P = 2_800_000  # ns


def feed(est, n, gyro=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 9.81), start=0):
    out = None
    for k in range(start + 1, start + n + 1):
        out = est.process(k * P, gyro, acc)
    return out


@pytest.mark.parametrize('method', ['complementary', 'multiwii', 'quaternion', 'vqf'])
def test_calibration_removes_the_bias_then_the_estimate_is_reliable(method):
    bias = (0.02, -0.01, 0.03)
    est = AttitudeEstimator(EstimatorConfig(method=method, calibration_time=1.0))
    status, e = feed(est, 100, gyro=bias)
    assert status == 'ok' and not e.reliable and 'calibrating' in e.reason
    status, e = feed(est, 1000, gyro=bias, start=100)
    assert est.calibrated and e.reliable
    assert e.angular_velocity == pytest.approx((0, 0, 0), abs=2e-3)
    assert abs(euler_zyx(e.quaternion)[2]) < math.radians(0.5)  # yaw does not drift
    assert est.status()[0] == 0


def test_moving_during_calibration_restarts_it_and_times_out():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=1.0, calibration_timeout=3.0))
    for k in range(1, 1500):
        est.process(k * P, (0.3 * math.sin(k * 0.05), 0.0, 0.0), (0.0, 0.0, 9.81))
    assert est.counts['calibration_restarts'] > 0
    assert est.calibration_failed and not est.calibrated
    assert est.status()[0] == 1 and 'not calibrated' in est.status()[1]


def test_repeated_stamp_returns_the_cached_estimate_and_old_stamps_are_dropped():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    _, e = feed(est, 10)
    status, again = est.process(10 * P, (1.0, 1.0, 1.0), (5.0, 0.0, 0.0))
    assert status == 'repeat' and again is e
    assert est.process(9 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)) == ('dropped', None)
    assert est.counts['repeated'] == 1 and est.counts['backwards'] == 1


def test_bad_samples_are_counted_and_flagged_never_raised():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    feed(est, 10)
    nan = float('nan')
    _, e = est.process(11 * P, (nan, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert not e.reliable and est.counts['non_finite'] == 1
    est.process(12 * P, (0.0, 0.0, 0.0), (math.inf, 0.0, 9.81))
    est.process(13 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 100.0))   # saturated at ±8 g
    est.process(14 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 0.5))     # free fall
    est.process(15 * P, (40.0, 0.0, 0.0), (0.0, 0.0, 9.81))   # gyro beyond 2000 °/s
    _, e = est.process(15 * P + 10**9, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))  # 1 s jump
    c = est.counts
    assert (c['non_finite'], c['acc_saturated'], c['acc_magnitude'], c['gyro_saturated'],
            c['gaps']) == (2, 1, 1, 1, 1)
    assert not e.reliable and 'jumped' in e.reason
    assert all(math.isfinite(v) for v in e.quaternion)


def test_long_accelerometer_outage_grows_the_covariance_and_warns():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    _, good = feed(est, 10)
    _, bad = feed(est, 800, acc=(0.0, 0.0, 0.0), start=10)
    assert bad.orientation_covariance[0] > 4 * good.orientation_covariance[0]
    assert not bad.reliable and 'accelerometer' in bad.reason
    assert est.status()[0] == 1


def test_mounting_rotation_is_undone():
    mount = (0.0, 0.0, math.pi / 2)  # imu_link yawed 90° on base_link
    true = from_euler_zyx(0.1, -0.2, 0.0)
    g = [9.81 * v for v in gravity(true)]
    # what the mounted IMU reads: v_imu = Rmᵀ v_base (imu x = base y, imu y = −base x)
    acc_imu = (g[1], -g[0], g[2])
    est = AttitudeEstimator(EstimatorConfig(method='quaternion', mounting_rpy=mount,
                                            calibration_time=0.5))
    _, e = feed(est, 400, gyro=(0.0, 0.3, 0.0), acc=acc_imu)
    roll, pitch, _ = euler_zyx(e.quaternion)
    assert (roll, pitch) == pytest.approx((0.1, -0.2), abs=1e-3)
    assert e.linear_acceleration == pytest.approx(g, abs=1e-9)
    cov = rotate_covariance(est.mounting_quaternion(), (1.0, 0, 0, 0, 2.0, 0, 0, 0, 3.0))
    assert cov == pytest.approx((2.0, 0, 0, 0, 1.0, 0, 0, 0, 3.0), abs=1e-12)


def test_settings_change_while_running_but_structure_does_not():
    est = AttitudeEstimator(EstimatorConfig(method='complementary', calibration_time=0.0))
    feed(est, 10)
    est.reconfigure(cutoff_hz=2.0)
    assert est.filter.cutoff_hz == 2.0
    with pytest.raises(ValueError):
        est.reconfigure(method='vqf')
    with pytest.raises(ValueError):
        AttitudeEstimator(EstimatorConfig(method='kalman'))
