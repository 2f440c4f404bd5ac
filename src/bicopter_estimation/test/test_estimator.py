"""The node's core: calibration, stamps, bad input, mounting, settings."""

import math

import pytest

from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig, rotate_covariance
from bicopter_common.rotations import quat_from_rpy, quat_to_rpy
from bicopter_estimation.quaternion import gravity
from bicopter_estimation.quaternion_filter import QuaternionFilter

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
    assert abs(quat_to_rpy(*e.quaternion)[2]) < math.radians(0.5)  # yaw does not drift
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
    assert est.process(11 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0] == 'ok'


G = 9.80665


def test_readings_are_checked_against_the_sensor_full_scale():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))  # MPU6050: ±8 g, ±2000 °/s
    feed(est, 10)
    nan = float('nan')
    _, e = est.process(11 * P, (nan, 0.0, 0.0), (0.0, 0.0, 9.81))  # gyro not finite: held
    assert not e.reliable and 'not finite' in e.reason
    est.process(12 * P, (0.0, 0.0, 0.0), (math.inf, 0.0, 9.81))     # gyro only
    est.process(13 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 8.0 * G))       # clipped: used, flagged
    est.process(14 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 100.0))         # 10.2 g from a ±8 g sensor
    est.process(15 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 0.5))           # free fall: a true reading
    est.process(16 * P, (0.0, math.radians(2000.0), 0.0), (0.0, 0.0, 9.81))  # clipped gyro
    est.process(17 * P, (40.0, 0.0, 0.0), (0.0, 0.0, 9.81))         # 2292 °/s: not a reading
    c = est.counts
    assert (c['non_finite'], c['acc_saturated'], c['acc_implausible'], c['gyro_saturated'],
            c['gyro_implausible'], c['gated']) == (2, 1, 1, 1, 1, 6)
    assert c['gyro_only'] == 4  # samples 11, 12, 14 and 17 had no accelerometer correction


def test_the_magnitude_window_is_gone_every_possible_reading_is_used():
    """Translation and free fall are real specific force: the core feeds them to the filter as
    the filter alone would get them (the old [0.3, 3] g window made BROAD trial 15 3.2°)."""
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    bare = QuaternionFilter()
    readings = [(0.0, 0.0, 9.81), (35.0, 0.0, 9.81), (0.0, 2.0, 0.5), (-30.0, 10.0, 25.0),
                (0.0, 0.0, 0.0), (1.0, 0.0, 9.7)] * 50
    for k, acc in enumerate(readings, start=1):
        gyro = (0.3, -0.2, 0.1)
        _, e = est.process(k * P, gyro, acc)
        if k == 1:
            bare.start(*acc)
        else:
            bare.update(*gyro, *acc, P * 1e-9)
    assert e.quaternion == pytest.approx(bare.quaternion, abs=1e-12)
    assert est.counts['gated'] == 0 and est.counts['gyro_only'] == 0


def test_a_clipped_gyro_is_integrated_at_the_clip_an_impossible_one_not_at_all():
    cfg = EstimatorConfig(calibration_time=0.0, tau_rest_bias=0.0, tau_motion_bias=0.0)
    est = AttitudeEstimator(cfg)
    feed(est, 10)
    _, before = est.process(11 * P, (1e30, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert math.degrees(abs(quat_to_rpy(*before.quaternion)[0])) < 1e-9  # not turned (old: 132°)
    assert not before.reliable and 'beyond 2000' in before.reason
    est.process(12 * P, (1e200, -1e200, 1e200), (0.0, 0.0, 9.81))    # |w| overflows: no raise
    est.process(13 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))  # integrated over 13P − 10P
    assert math.degrees(abs(quat_to_rpy(*est.last.quaternion)[0])) < 1e-9
    est.process(14 * P, (math.radians(2000.0), 0.0, 0.0), (0.0, 0.0, 9.81))
    roll = quat_to_rpy(*est.last.quaternion)[0]
    assert roll == pytest.approx(math.radians(2000.0) * P * 1e-9, rel=1e-3)  # the clip's turn
    assert (est.counts['gyro_implausible'], est.counts['gyro_saturated']) == (2, 1)


def test_one_outlier_stamp_costs_one_sample():
    """A sample stamped 10 s in the future used to make every later sample 'backwards'."""
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    feed(est, 100)
    est.status()
    assert est.process(101 * P + 10**10, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)) == ('dropped', None)
    statuses = [est.process(k * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0]
                for k in range(101, 201)]
    assert statuses == ['ok'] * 100
    assert est.counts['stamp_jumps'] == 1 and est.counts['resyncs'] == 0
    level, message = est.status()
    assert level == 1 and '1 samples dropped for their stamps' in message
    assert est.last.reliable


@pytest.mark.parametrize('jump_s', [0.5, -3.0, -200.0])
def test_a_moved_timeline_is_taken_after_three_consistent_samples(jump_s):
    """A real pause of the stream, a restarted publisher, a replayed bag."""
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    feed(est, 100)
    base = 100 * P + round(jump_s * 1e9)
    got = [est.process(base + k * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)) for k in range(1, 6)]
    assert [g[0] for g in got] == ['dropped', 'dropped', 'ok', 'ok', 'ok']
    assert est.counts['resyncs'] == 1
    # a pause: the samples that would have come in it are lost (the two dropped ones arrived)
    assert est.counts['lost'] == (round(jump_s * 1e9 / P) if jump_s > 0 else 0)
    assert not got[2][1].reliable and 'resynchronised' in got[2][1].reason


def test_lockstep_resends_recover_from_a_stamp_slightly_ahead():
    """One sample stamped a step + 1 µs ahead, then the plant re-sends the real step."""
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    feed(est, 10)
    assert est.process(12 * P + 1000, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0] == 'ok'
    sends = [est.process(12 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0] for _ in range(3)]
    assert sends == ['dropped', 'dropped', 'ok']
    assert est.process(13 * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0] == 'ok'


def test_lost_samples_are_counted_from_stamp_gaps():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    ks = [k for k in range(1, 300) if k not in (3, 50, 51, 52, 200)]
    for k in ks:
        est.process(k * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert est.counts['lost'] == 5
    jitter = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    for k in range(1, 300):  # stamps taken at reception, ±10 % of a period off
        stamp = k * P + (P // 10 if k % 2 else -P // 10)
        jitter.process(stamp, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert jitter.counts['lost'] == 0
    level, message = est.status()
    assert level == 1 and '5 samples lost' in message


def test_gyro_only_time_grows_the_covariance_with_the_drift_rate():
    """σ² = floor² + (tilt_drift_rate · t)²: unreliable once σ exceeds max_tilt_stddev, i.e.
    after √(3² − 1²) / 0.5 = 5.7 s of gyro-only time by default; one good sample does not reset
    the accumulated time, the correction decays it with its time constant (tau_acc)."""
    cfg = EstimatorConfig(calibration_time=0.0)
    est = AttitudeEstimator(cfg)
    _, good = feed(est, 10)
    assert good.orientation_covariance[0] == pytest.approx(cfg.orientation_stddev ** 2)
    nan = float('nan')
    n = round(1.5 / (P * 1e-9))
    _, e = feed(est, n, acc=(nan, nan, nan), start=10)
    drift = cfg.tilt_drift_rate * n * P * 1e-9
    assert e.orientation_covariance[0] == pytest.approx(cfg.orientation_stddev ** 2 + drift ** 2,
                                                        rel=1e-6)
    assert e.orientation_covariance[4] == e.orientation_covariance[0]
    assert e.reliable and est.tilt_stddev() == pytest.approx(math.sqrt(e.orientation_covariance[0]))
    _, e = feed(est, 3 * n, acc=(nan, nan, nan), start=10 + n)
    assert not e.reliable and 'gyro-only' in e.reason and 'above max_tilt_stddev 3.0°' in e.reason
    level, message = est.status()
    assert level == 1 and 'tilt stddev' in message
    # accelerometer back: the time decays with the filter's correction time constant (tau_acc)
    t = est.gyro_only_time
    _, e = feed(est, round(cfg.tau_acc / (P * 1e-9)), start=10 + 4 * n)
    assert est.gyro_only_time == pytest.approx(t / math.e, rel=0.01)
    assert e.reliable


def test_interleaved_good_samples_do_not_hide_a_mostly_gated_accelerometer():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    nan = float('nan')
    e = None
    for k in range(1, 4000):  # 11 s, nine of ten accelerometer samples unusable
        _, e = est.process(k * P, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81) if k % 10 == 0 else
                           (nan, 0.0, 0.0))
    assert not e.reliable and 'gyro-only' in e.reason


def test_diagnostics_give_the_share_of_gated_samples():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    feed(est, 10)
    assert est.status() == (0, 'estimating')
    for k in range(11, 111):
        est.process(k * P, (0.0, 0.0, 0.0), (0.0, 0.0, 8.0 * G) if k % 10 == 0 else
                    (0.0, 0.0, 9.81))
    level, message = est.status()
    assert level == 1
    assert '10.0 % of the last 100 samples gated (accelerometer saturated 10)' in message
    feed(est, 10, start=110)
    assert est.status() == (0, 'estimating')


def test_mounting_rotation_is_undone():
    mount = (0.0, 0.0, math.pi / 2)  # imu_link yawed 90° on base_link
    true = quat_from_rpy(0.1, -0.2, 0.0)
    g = [9.81 * v for v in gravity(true)]
    # what the mounted IMU reads: v_imu = Rmᵀ v_base (imu x = base y, imu y = −base x)
    acc_imu = (g[1], -g[0], g[2])
    est = AttitudeEstimator(EstimatorConfig(method='quaternion', mounting_rpy=mount,
                                            calibration_time=0.5))
    _, e = feed(est, 400, gyro=(0.0, 0.3, 0.0), acc=acc_imu)
    roll, pitch, _ = quat_to_rpy(*e.quaternion)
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
