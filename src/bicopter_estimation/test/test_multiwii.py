"""MultiWii 2.4 IMU core in driver units: helpers, time constant, gate, heading wrap, gyro
interleave, axis signs, adapter."""

import math

import pytest

from bicopter_common.board_units import MULTIWII_GYRO_PER_DPS
from bicopter_estimation.multiwii import (ACC_1G, MultiWiiFilter, MultiWiiIMU, inv_sqrt, mw_atan2,
                                          si_to_driver)

LOOP_US = 2800


def test_atan2_approximation_in_tenths_of_degrees():
    worst = 0.0
    for y in range(-600, 601, 37):
        for x in range(-600, 601, 41):
            if x == 0 and y == 0:
                continue
            exact = math.degrees(math.atan2(y, x)) * 10.0
            a = mw_atan2(y, x)
            assert isinstance(a, int)
            d = (a - exact + 1800.0) % 3600.0 - 1800.0
            worst = max(worst, abs(d))
    assert worst < 4.0  # MultiWii's Hastings approximation: < 0.4°
    assert mw_atan2(0, 0) == 900  # 0/0 is NaN; the host converts it to INT_MIN: int16 0


def test_inv_sqrt_is_close():
    for x in (1.0, 2.0, 262144.0, 1e6, 3.3e7):
        assert inv_sqrt(x) == pytest.approx(1.0 / math.sqrt(x), rel=2e-3)


def run_static(core, acc, seconds):
    out = None
    for _ in range(int(seconds / (LOOP_US * 1e-6))):
        out = core.update(acc, (0, 0, 0), LOOP_US)
    return out


def test_gyro_weight_gives_a_three_second_time_constant():
    core = MultiWiiIMU()  # firmware start: level, empty accelerometer filter
    tilt = math.radians(20.0)
    acc = (round(ACC_1G * math.sin(tilt)), 0, round(ACC_1G * math.cos(tilt)))
    tau = 1024 * LOOP_US * 1e-6  # 2.87 s
    roll, pitch, _ = run_static(core, acc, tau)
    # small-angle first-order response: 1 − e⁻¹ of the step after one time constant
    assert roll == pytest.approx(200 * (1 - math.exp(-1)), abs=8)
    roll, pitch, _ = run_static(core, acc, 10 * tau)
    assert roll == pytest.approx(200, abs=3) and abs(pitch) <= 2
    assert core.small_angles_25


def test_accelerometer_outside_the_gate_is_ignored():
    core = MultiWiiIMU()
    core.reset((0, 0, ACC_1G))
    strong = (300, 0, 600)  # 1.31 g: outside (0.85, 1.15)·1 g²
    run_static(core, strong, 3.0)
    assert not core.acc_used
    assert core.angle_roll == 0
    weak = (100, 0, 500)   # 1.0 g
    run_static(core, weak, 3.0)
    assert core.acc_used and core.angle_roll > 50


@pytest.mark.parametrize('axis,index,sign', [(0, 0, 1), (1, 1, 1), (2, 2, -1)])
def test_axis_signs_follow_rep103_through_the_adapter(axis, index, sign):
    f = MultiWiiFilter()
    w = [0.0, 0.0, 0.0]
    w[axis] = math.radians(30.0)
    for _ in range(200):
        f.update(*w, 0.0, 0.0, 9.81, 0.0028)
    rpy = f.roll_pitch_yaw
    assert rpy[axis] > math.radians(5.0)  # positive FLU rate → positive REP-103 angle
    acc, gyro = si_to_driver(*w, 0.0, 0.0, 9.81)
    assert gyro[index] == sign * round(30.0 * MULTIWII_GYRO_PER_DPS)
    assert acc == (0, 0, ACC_1G)


def test_driver_units_saturate_like_the_sensor():
    acc, gyro = si_to_driver(100.0, 0.0, 0.0, 0.0, 0.0, 200.0)
    assert acc[2] == 4096 and gyro[0] == 8191


def test_adapter_tracks_a_tilt_and_pitch_sign():
    f = MultiWiiFilter()
    pitch = math.radians(15.0)  # nose down: the accelerometer sees −x
    f.start(-9.81 * math.sin(pitch), 0.0, 9.81 * math.cos(pitch))
    for _ in range(100):
        f.update(0.0, 0.0, 0.0, -9.81 * math.sin(pitch), 0.0, 9.81 * math.cos(pitch), 0.0028)
    assert f.roll_pitch_yaw[1] == pytest.approx(pitch, abs=math.radians(0.3))


def test_heading_product_wraps_like_int32():
    """IMU.cpp: ``EstM.V16.Y * sqGX_sqGZ - (…) * EstG.V16.Y`` is int32 arithmetic. With EstM
    grown to Y16 = 9000 (never renormalised without a magnetometer) and EstG level at 512,
    9000·512² = 2 359 296 000 leaves int32 and wraps negative: the heading reads 180°, not 0°."""
    core = MultiWiiIMU()
    core.reset((0, 0, ACC_1G))
    core.est_m = [0, 9000 << 16, 0]
    _, _, heading = core.update((0, 0, ACC_1G), (0, 0, 0), LOOP_US)
    assert heading == 180
    assert core.heading_wrapped
    core.est_m = [0, 8000 << 16, 0]  # 8000·512² = 2 097 152 000 < 2³¹: no wrap
    _, _, heading = core.update((0, 0, ACC_1G), (0, 0, 0), LOOP_US)
    assert not core.heading_wrapped and heading == 0


def test_acc_gate_is_870_to_1177_on_accmag_over_256():
    """870 < accMag >> 8 < 1177 (IMU.cpp:237), accMag = Σ accSmooth²: |a| in 0.922–1.072 g."""
    seen = set()
    for x in range(0, 300, 7):
        for z in range(380, 600, 3):
            core = MultiWiiIMU()
            core.reset((x, 0, z))  # accSmooth equals this reading on the first loop
            core.update((x, 0, z), (0, 0, 0), LOOP_US)
            mag = (x * x + z * z) >> 8
            seen.add(mag)
            assert core.acc_used == (870 < mag < 1177), (x, z, mag)
    assert {870, 871, 1176, 1177} <= seen  # both edges were tried from both sides
    assert math.sqrt(871 * 256) / ACC_1G == pytest.approx(0.922, abs=5e-4)
    assert math.sqrt(1176 * 256) / ACC_1G == pytest.approx(1.072, abs=5e-4)


def test_gyro_interleave_is_computeimus_weighted_mean():
    """gyroData = (r1 + r2 + prev) / 3 (C division), prev = (r1 + r2) >> 1 of the last loop."""
    from bicopter_estimation.multiwii import GyroInterleave
    gi = GyroInterleave()
    assert gi.update((10, -10, 3), (12, -13, 3)) == [7, -7, 2]  # (22 + 0)/3, (−23)/3 → −7
    assert gi.previous == [11, -12, 3]                         # −23 >> 1 = −12
    assert gi.update((10, -10, 3), (12, -13, 3)) == [11, -11, 3]  # (22 + 11)/3, (−23 − 12)/3
