"""Each filter on exact synthetic data: static tilt, a rotating trajectory, bias, ±90° pitch."""

import math

import pytest

from bicopter_estimation.complementary import ComplementaryFilter
from bicopter_estimation.multiwii import MultiWiiFilter
from bicopter_common.rotations import quat_from_rpy
from bicopter_estimation.quaternion import gravity, inclination_angle
from bicopter_estimation.quaternion_filter import QuaternionFilter
from bicopter_estimation.synthetic import imu_samples
from bicopter_estimation.vqf_backend import VqfFilter

DT = 0.0028
FILTERS = {
    'complementary': lambda: ComplementaryFilter(cutoff_hz=0.1),
    'multiwii': MultiWiiFilter,
    'quaternion': QuaternionFilter,
    'vqf': VqfFilter,
}


def run(filt, attitude, seconds, bias=(0.0, 0.0, 0.0), start_level=False):
    """Feed the trajectory; return the worst inclination error (deg) over the last half."""
    worst = 0.0
    for t, q, w, f in imu_samples(attitude, seconds, DT, bias):
        if start_level and t == DT:
            filt.start(0.0, 0.0, 9.81, DT)
        filt.update(*w, *f, DT)
        if t > seconds / 2:
            worst = max(worst, math.degrees(inclination_angle(q, filt.quaternion)))
    return worst


@pytest.mark.parametrize('name', FILTERS)
def test_static_tilt_is_found_from_a_level_start(name):
    att = (math.radians(12.0), math.radians(-20.0), 0.3)
    err = run(FILTERS[name](), lambda t: att, 60.0, start_level=True)
    assert err < 0.5, f'{name}: {err:.2f}°'


def wobble(t):
    return (0.5 * math.sin(1.3 * t), 0.4 * math.sin(0.7 * t + 0.3), 0.3 * t)


@pytest.mark.parametrize('name,limit', [('quaternion', 0.3), ('vqf', 0.3), ('multiwii', 6.0),
                                        ('complementary', 12.0)])
def test_rotating_body_is_tracked(name, limit):
    err = run(FILTERS[name](), wobble, 20.0)
    assert err < limit, f'{name}: {err:.2f}°'


def test_euler_kinematics_helps_the_complementary_filter_on_large_angles():
    plain = run(ComplementaryFilter(0.1), wobble, 20.0)
    euler = run(ComplementaryFilter(0.1, euler_kinematics=True), wobble, 20.0)
    assert euler < plain


def test_quaternion_filter_learns_bias_at_rest():
    bias = (0.012, -0.02, 0.006)
    f = QuaternionFilter()
    att = (0.1, -0.2, 0.0)
    run(f, lambda t: att, 15.0, bias)
    assert f.rest
    assert f.bias == pytest.approx(bias, abs=2e-4)


def test_quaternion_filter_learns_bias_in_motion():
    bias = (0.015, -0.012, 0.0)
    f = QuaternionFilter()
    err = run(f, wobble, 120.0, bias)
    assert not f.rest
    assert f.bias[0] == pytest.approx(bias[0], abs=3e-3)
    assert f.bias[1] == pytest.approx(bias[1], abs=3e-3)
    off = QuaternionFilter(tau_motion_bias=0.0)
    assert err < run(off, wobble, 120.0, bias)


def test_quaternion_filter_goes_through_90_degrees_pitch():
    # nose down through +90° and on to 150°, then back, while rolling a little
    def loop(t):
        return (0.2 * math.sin(t), 1.3 * math.sin(0.4 * t), 0.0)
    err = run(QuaternionFilter(), loop, 30.0)
    assert err < 0.3
    # the Euler-angle complementary filter has no such guarantee near ±90°
    assert run(ComplementaryFilter(0.1), loop, 30.0) > 5 * err


NO_BIAS = {  # bias estimation off, so that pure gyro propagation of a zero rate stands still
    'complementary': lambda: ComplementaryFilter(cutoff_hz=0.1),
    'quaternion': lambda: QuaternionFilter(tau_motion_bias=0.0, tau_rest_bias=0.0),
    'vqf': lambda: VqfFilter(motion_bias=False, rest_bias=False),
    'multiwii': lambda: MultiWiiFilter(),
}


@pytest.mark.parametrize('name', NO_BIAS)
def test_an_unusable_accelerometer_sample_means_pure_gyro_propagation(name):
    """Never a repeated older sample: with the correction half done, 500 flagged samples of a
    still body must leave the estimate exactly where it was (an old reading fed again, or an HPF
    that keeps decaying, would go on pulling it towards that reading)."""
    f = NO_BIAS[name]()
    f.start(0.0, 0.0, 9.81, DT)
    q = quat_from_rpy(0.3, 0.0, 0.0)
    g = [9.81 * v for v in gravity(q)]
    for _ in range(300):  # level start, body tilted 0.3 rad: the correction is under way
        f.update(0.0, 0.0, 0.0, *g, DT)
    before = f.quaternion
    for _ in range(500):
        f.update(0.0, 0.0, 0.0, 0.0, 9.81, 0.0, DT, acc_ok=False)  # garbage, flagged
    assert math.degrees(inclination_angle(before, f.quaternion)) < 1e-9
    assert not f.acc_used


def test_quaternion_filter_counts_its_rejections():
    f = QuaternionFilter()
    f.start(0.0, 0.0, 9.81, DT)
    for _ in range(5):
        f.update(0.0, 0.0, 0.0, 0.0, 9.81, 0.0, DT, acc_ok=False)
    assert f.rejected == 5


def test_lost_samples_do_not_disturb_the_quaternion_filters_low_pass():
    """Bursts of lost samples (steps of 11 periods) while the low-pass filter is still moving:
    with a constant reading, feeding the sample after a gap once per period it stands for is
    exactly what the lost samples would have done, so the estimate must match the run without
    losses (a low-pass filter whose coefficients switch for the long step gets a transient)."""
    q = quat_from_rpy(0.3, -0.2, 0.0)
    g = [9.81 * v for v in gravity(q)]
    full, lossy = (QuaternionFilter(tau_motion_bias=0.0, tau_rest_bias=0.0) for _ in range(2))
    full.start(0.0, 0.0, 9.81, DT)
    lossy.start(0.0, 0.0, 9.81, DT)
    worst = 0.0
    pending = 0.0
    for k in range(1, 2000):
        full.update(0.0, 0.0, 0.0, *g, DT)
        pending += DT
        if k < 100 or k % 100 >= 10:  # samples 100·n … 100·n + 9 are lost
            lossy.update(0.0, 0.0, 0.0, *g, pending)
            pending = 0.0
            worst = max(worst, inclination_angle(full.quaternion, lossy.quaternion))
    assert math.degrees(worst) < 1e-6


def test_jittered_steps_keep_a_still_estimate_where_it_is():
    q = quat_from_rpy(0.2, -0.1, 0.0)
    g = [9.81 * v for v in gravity(q)]
    f = QuaternionFilter()
    for k in range(8000):
        f.update(0.0, 0.0, 0.0, *g, DT * (1.3 if k % 2 else 0.7) if k > 4000 else DT)
    assert math.degrees(inclination_angle(q, f.quaternion)) < 0.01


def test_a_lost_sample_is_integrated_over_its_whole_step():
    """Rotation during a gap is the gyro's over the gap's duration."""
    for name in ('quaternion', 'vqf'):
        f = FILTERS[name]()
        f.start(0.0, 0.0, 9.81, DT)
        for _ in range(10):
            f.update(0.0, 0.0, 0.0, 0.0, 0.0, 9.81, DT)
        f.update(0.0, 0.0, 1.0, 0.0, 0.0, 9.81, 10 * DT)  # 1 rad/s about z over 10 periods
        assert math.degrees(2 * math.atan2(f.quaternion[3], f.quaternion[0])) == \
            pytest.approx(math.degrees(10 * DT), abs=1e-3), name


def test_quaternion_filter_survives_an_overflowing_gyro():
    f = QuaternionFilter()
    f.start(0.0, 0.0, 9.81, DT)
    f.update(1e200, 1e200, 0.0, 0.0, 0.0, 9.81, DT)  # |w|² overflows
    q = f.quaternion
    assert math.sqrt(sum(v * v for v in q)) == pytest.approx(1.0)


def test_spike_rejection_cuts_taps():
    att = (0.2, 0.1, 0.0)
    q = quat_from_rpy(*att)
    g = [9.81 * v for v in gravity(q)]
    errors = {}
    for reject in (0.0, 5.0):
        f = QuaternionFilter(acc_reject=reject)
        for i in range(3000):
            tap = 150 <= (i % 300) < 153  # 8 ms sideways taps of 6 g every 0.84 s
            f.update(0.0, 0.0, 0.0, g[0] + (60.0 if tap else 0.0), g[1], g[2], DT)
        errors[reject] = math.degrees(inclination_angle(q, f.quaternion))
    assert errors[5.0] < 0.05 < errors[0.0]


def test_complementary_filter_is_lpf_plus_hpf_of_the_rc_equations():
    """One step by hand: α = ΔT/(RC+ΔT); HPF coefficient RC/(RC+ΔT) on (y + Δx)."""
    f = ComplementaryFilter(cutoff_hz=1.0)
    f.start(0.0, 0.0, 9.81)
    rc = 1.0 / (2 * math.pi)
    dt = 0.01
    alpha = dt / (rc + dt)
    fy, fz = 9.81 * math.sin(0.3), 9.81 * math.cos(0.3)
    f.update(0.5, 0.0, 0.0, 0.0, fy, fz, dt)
    assert f.low[0] == pytest.approx(alpha * 0.3)
    assert f.high[0] == pytest.approx(rc / (rc + dt) * 0.5 * dt)
    assert f.roll == pytest.approx(f.low[0] + f.high[0])
    f.update(0.0, 0.0, 0.2, 0.0, fy, fz, dt)
    assert f.yaw == pytest.approx(0.2 * dt)
