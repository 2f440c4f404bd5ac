"""Properties of the estimator core on arbitrary input (hypothesis).

Whatever floats and stamps arrive — finite but absurd (1e200 rad/s), NaN, ±inf, stamps backwards,
repeated or far ahead — the core never raises, every estimate it returns has a unit quaternion
and a finite, positive covariance, and its counters add up.
"""

import math

from hypothesis import given, settings, strategies as st

from bicopter_estimation.estimator import METHODS, AttitudeEstimator, EstimatorConfig
from bicopter_estimation.stamp_clock import RESYNC_SAMPLES

SETTINGS = settings(max_examples=40, deadline=None)

anything = st.floats(allow_nan=True, allow_infinity=True)
big = st.floats(min_value=-1e300, max_value=1e300)
plausible = st.floats(min_value=-80.0, max_value=80.0)
reading = st.one_of(st.tuples(plausible, plausible, plausible), st.tuples(big, big, big),
                    st.tuples(anything, anything, anything))
# stamp steps: mostly one period, sometimes repeated, backwards, a gap or far ahead
step = st.one_of(st.just(2_800_000), st.just(2_800_000), st.just(0),
                 st.integers(-10**10, 10**10), st.integers(1, 200_000_000))
sample = st.tuples(step, reading, reading)


def check(est, samples):
    stamp = 10**12
    for d, gyro, acc in samples:
        stamp += d
        status, e = est.process(stamp, gyro, acc)
        assert status in ('ok', 'repeat', 'dropped')
        if e is None:
            assert status == 'dropped'
            continue
        q = e.quaternion
        assert abs(math.sqrt(sum(v * v for v in q)) - 1.0) < 1e-6, q
        assert all(math.isfinite(v) for v in e.orientation_covariance)
        assert e.orientation_covariance[0] > 0.0 and e.orientation_covariance[8] > 0.0
        assert all(math.isfinite(v) for v in e.angular_velocity + e.linear_acceleration)
        assert e.reliable == (e.reason == '')
    c = est.counts
    assert c['samples'] == len(samples)
    assert c['samples'] == (c['published'] + c['repeated'] + c['backwards'] + c['stamp_jumps'])
    est.status()


@SETTINGS
@given(st.sampled_from(METHODS), st.lists(sample, min_size=1, max_size=100))
def test_the_core_never_raises_and_keeps_a_unit_quaternion(method, samples):
    check(AttitudeEstimator(EstimatorConfig(method=method, calibration_time=0.05)), samples)


@SETTINGS
@given(st.lists(reading, min_size=1, max_size=200))
def test_absurd_gyro_readings_are_never_integrated(gyros):
    """A level sensor's attitude moves only with gyro samples that a ±2000 °/s sensor can
    produce (at most 1.05 × 2000 °/s each; each integrated over its step and those of unusable
    samples just before it); the accelerometer only pulls it back towards level. So the
    estimate's rotation angle stays within twice what those samples turn."""
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0, tau_rest_bias=0.0,
                                            tau_motion_bias=0.0))
    limit = math.radians(2000.0) * 1.05
    p = 2_800_000
    turned = 0.0
    held = 0
    e = None
    for k, gyro in enumerate(gyros, start=1):
        _, e = est.process(k * p, gyro, (0.0, 0.0, 9.80665))
        if k == 1:
            continue
        if all(math.isfinite(v) and abs(v) <= limit for v in gyro):
            turned += math.sqrt(sum(v * v for v in gyro)) * (held + 1) * p * 1e-9
            held = 0
        else:
            held += 1
    angle = 2.0 * math.acos(min(1.0, abs(e.quaternion[0])))
    assert angle <= 2.0 * turned + 1e-9


@SETTINGS
@given(st.integers(-10**12, 10**12), st.integers(1, 50))
def test_any_single_outlier_stamp_costs_at_most_one_sample(offset, before):
    est = AttitudeEstimator(EstimatorConfig(calibration_time=0.0))
    p = 2_800_000
    for k in range(1, before + 1):
        est.process(k * p, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    est.process(before * p + offset, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    after = [est.process((before + k) * p, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))[0]
             for k in range(1, 2 * RESYNC_SAMPLES + 2)]
    # at most the outlier's neighbour is lost (an outlier within max_gap ahead was accepted and
    # the real samples behind it resynchronise after RESYNC_SAMPLES)
    assert after[RESYNC_SAMPLES:] == ['ok'] * (len(after) - RESYNC_SAMPLES)
