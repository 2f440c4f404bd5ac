"""The core's roll/pitch covariance: its parts follow the innovation, the steps and the gyro-only
time (estimator module docstring), and the estimate is unreliable above ``max_tilt_stddev``."""

import math

import pytest

from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig

P = 2_800_000  # ns
G = 9.81
DEG = math.pi / 180.0


def feed(est, seconds, acc_of_t, gyro=(0.0, 0.0, 0.0), start=0):
    """Samples every P from sample ``start`` on for ``seconds``; ``acc_of_t(t)`` (s since the
    first of them); returns (next sample index, the largest tilt stddev, the last estimate)."""
    peak, e = 0.0, None
    n = round(seconds / (P * 1e-9))
    for k in range(start + 1, start + n + 1):
        _, e = est.process(k * P, gyro, acc_of_t((k - start) * P * 1e-9))
        peak = max(peak, est.tilt_stddev())
    return start + n, peak, e


def level(t):
    return (0.0, 0.0, G)


def test_a_persistent_disagreement_raises_the_stddev_and_an_oscillating_one_does_not():
    """The gyro says still, the accelerometer turns 10° (a rotation the gyro missed, or a
    sustained acceleration the estimate will follow): the stddev rises above max_tilt_stddev
    (3°) and the diagnostics warn; a horizontal oscillation of the same amplitude (3 m/s² at
    1 Hz, 17° of accelerometer direction) averages out in the filter and leaves it near its
    floor."""
    tilt = 10.0 * DEG
    est = AttitudeEstimator(EstimatorConfig())
    k, _, e = feed(est, 3.0, level)
    assert est.calibrated and e.reliable
    assert est.tilt_stddev() == pytest.approx(est.config.orientation_stddev, rel=1e-3)
    est.status()
    k, peak, e = feed(est, 6.0, lambda t: (G * math.sin(tilt), 0.0, G * math.cos(tilt)), start=k)
    assert peak > 3.5 * DEG, f'{peak / DEG:.2f}°'
    level_, message = est.status()
    assert level_ == 1 and 'tilt stddev' in message, message
    assert max(est.tilt_parts(), key=est.tilt_parts().get) == 'disagreement'
    # the filter has followed the accelerometer: the disagreement is gone, so is the part
    k, _, e = feed(est, 20.0, lambda t: (G * math.sin(tilt), 0.0, G * math.cos(tilt)), start=k)
    assert e.reliable and est.tilt_stddev() < 1.2 * DEG

    est = AttitudeEstimator(EstimatorConfig())
    k, _, _ = feed(est, 3.0, level)
    k, peak, e = feed(est, 20.0, lambda t: (3.0 * math.sin(2.0 * math.pi * t), 0.0, G), start=k)
    assert peak < 0.8 * est.config.max_tilt_stddev, f'{peak / DEG:.2f}°'  # the onset's half wave
    assert e.reliable and est.tilt_stddev() < 1.2 * DEG
    assert est.tilt_parts()['disturbance'] > 0.0


def test_the_unreliable_reason_names_the_largest_part():
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    tilt = 20.0 * DEG
    k, _, _ = feed(est, 1.0, level)
    k, _, e = feed(est, 3.0, lambda t: (G * math.sin(tilt), 0.0, G * math.cos(tilt)), start=k)
    assert not e.reliable, est.tilt_parts()
    assert e.reason.startswith('tilt stddev ') and 'above max_tilt_stddev 3.0°' in e.reason
    assert 'the accelerometer disagreeing with the estimate by' in e.reason
    assert est.status() == (1, f'estimate unreliable: {e.reason}')
    # a wider bound at run time: the same stddev is fine now
    est.reconfigure(max_tilt_stddev=math.radians(30.0))
    k, _, e = feed(est, 0.01, lambda t: (G * math.sin(tilt), 0.0, G * math.cos(tilt)), start=k)
    assert e.reliable
    assert est.status() == (0, 'estimating')


@pytest.mark.parametrize('method', ['quaternion', 'vqf', 'multiwii', 'complementary'])
def test_a_step_over_lost_samples_adds_its_integration_error(method):
    """The rate jumps from 0 to 0.5 rad/s across 20 lost samples: the held rate can be wrong by
    up to 0.5 rad/s over the 20 missing periods, RMS 1/√3 of it, about a horizontal axis; about
    the vertical the same jump leaves the tilt alone. The part then decays as the filter
    corrects: the square of its step response's complement after tau."""
    cfg = EstimatorConfig(method=method, calibration_time=0.0)
    for axis, tilting in ((0, True), (2, False)):
        est = AttitudeEstimator(cfg)
        k, _, _ = feed(est, 0.5, level)
        assert est.tilt_parts()['steps'] == 0.0
        gyro = [0.0, 0.0, 0.0]
        gyro[axis] = 0.5
        k += 20
        est.process((k + 1) * P, tuple(gyro), level(0.0))
        steps = est.tilt_parts()['steps']
        if not tilting:
            assert steps == 0.0
            continue
        expected = (0.5 * 20 * P * 1e-9 / math.sqrt(3.0)) ** 2
        # plus the accelerometer reading weighed 20 times more (the estimate tilted by the step)
        assert steps == pytest.approx(expected, rel=0.1)
        s0 = est.config.orientation_stddev
        assert est.tilt_stddev() ** 2 == pytest.approx(s0 * s0 + sum(
            v for name, v in est.tilt_parts().items() if name != 'floor'), rel=1e-9)
        e = est.last
        assert e.orientation_covariance[0] == e.orientation_covariance[4] == \
            pytest.approx(est.tilt_stddev() ** 2)


def test_the_step_part_decays_with_the_filters_step_response():
    """After x = t / tau of corrected time the variance is e^{-2x}(1 + sin 2x) of what the step
    added (second-order Butterworth: quaternion), e^{-2x} (first-order: complementary); the
    21-period step itself is corrected over its length, x0 = 21 P / tau."""
    for method, tau in (('quaternion', 4.5), ('complementary', 1.0 / (2.0 * math.pi))):
        est = AttitudeEstimator(EstimatorConfig(method=method, calibration_time=0.0))
        k, _, _ = feed(est, 0.5, level)
        k += 20
        est.process((k + 1) * P, (0.5, 0.0, 0.0), level(0.0))
        before = est.tilt_parts()['steps']
        n = round(tau / (P * 1e-9))
        feed(est, n * P * 1e-9, level, gyro=(0.5, 0.0, 0.0), start=k + 1)
        x0, x = 21 * P * 1e-9 / tau, n * P * 1e-9 / tau
        if method == 'quaternion':
            fraction = math.exp(-2.0 * x) * (1.0 + math.sin(2.0 * (x0 + x))) / (
                1.0 + math.sin(2.0 * x0))
        else:
            fraction = math.exp(-2.0 * x)
        assert est.tilt_parts()['steps'] == pytest.approx(before * fraction, rel=1e-3), method
