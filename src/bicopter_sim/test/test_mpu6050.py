"""MPU6050 model: static reading, noise against the density, LSB, saturation, mounting."""

import math

import numpy as np
import pytest
from scipy import signal

from bicopter_sim.mpu6050 import DEG, G0, Mpu6050, Mpu6050Config

DT = 0.0007  # input sample spacing (physics rate)
QUIET = dict(gyro_bias_sigma=0.0, accel_bias_sigma=0.0, gyro_bias_walk=0.0, accel_bias_walk=0.0)


def readings(imu, n, per_read=4, f=(0.0, 0.0, 9.81), w=(0.0, 0.0, 0.0)):
    acc, gyr = [], []
    for _ in range(n):
        for _ in range(per_read):
            imu.update(f, w, DT)
        a, g = imu.read()
        acc.append(a)
        gyr.append(g)
    return np.array(acc), np.array(gyr)


def test_at_rest_reads_plus_g_on_z():
    imu = Mpu6050(Mpu6050Config(), np.random.default_rng(0))
    acc, gyr = readings(imu, 3000)
    cfg = imu.config
    assert acc.mean(axis=0) == pytest.approx([0, 0, 9.81], abs=4 * cfg.accel_bias_sigma)
    assert acc.mean(axis=0)[2] > 9.3
    assert np.abs(gyr.mean(axis=0)).max() < 4 * cfg.gyro_bias_sigma


def test_noise_matches_the_density():
    cfg = Mpu6050Config(quantize=False, dlpf_cfg=4, **QUIET)  # 20 Hz: little aliasing at 357 Hz
    imu = Mpu6050(cfg, np.random.default_rng(1))
    acc, gyr = readings(imu, 40000)
    sa, sg = imu.noise_std(DT)
    assert acc[:, 0].std() == pytest.approx(sa, rel=0.05)
    assert gyr[:, 1].std() == pytest.approx(sg, rel=0.05)
    # low-frequency one-sided PSD equals the datasheet density²
    fs = 1 / (4 * DT)
    f, p = signal.welch(gyr[:, 0], fs=fs, nperseg=4096)
    band = (f > 0.5) & (f < 3.0)
    assert math.sqrt(p[band].mean()) == pytest.approx(0.005 * DEG, rel=0.1)
    f, p = signal.welch(acc[:, 2], fs=fs, nperseg=4096)
    assert math.sqrt(p[band].mean()) == pytest.approx(400e-6 * G0, rel=0.1)


def test_wider_filter_lets_more_noise_through():
    narrow = Mpu6050(Mpu6050Config(dlpf_cfg=6), np.random.default_rng(0))
    wide = Mpu6050(Mpu6050Config(dlpf_cfg=0), np.random.default_rng(0))
    assert wide.noise_std(DT)[1] > 3 * narrow.noise_std(DT)[1]
    va, vg = wide.covariances(DT)
    assert vg == pytest.approx(wide.noise_std(DT)[1] ** 2 + wide.config.gyro_lsb ** 2 / 12)


@pytest.mark.parametrize('fs_sel,lsb_per_dps', [(0, 131.0), (1, 65.5), (2, 32.8), (3, 16.4)])
def test_gyro_quantisation_step(fs_sel, lsb_per_dps):
    cfg = Mpu6050Config(gyro_fs_sel=fs_sel, gyro_noise_density=0.0, **QUIET)
    imu = Mpu6050(cfg, np.random.default_rng(0))
    _, gyr = readings(imu, 1, w=(0.0, 0.0, 10.3 * DEG))
    lsb = DEG / lsb_per_dps
    assert gyr[0, 2] / lsb == pytest.approx(round(10.3 * lsb_per_dps), abs=1e-9)


def test_accel_quantisation_step():
    cfg = Mpu6050Config(accel_afs_sel=2, accel_noise_density=0.0, **QUIET)
    imu = Mpu6050(cfg, np.random.default_rng(0))
    acc, _ = readings(imu, 1)
    assert acc[0, 2] == pytest.approx(round(9.81 / G0 * 4096) * G0 / 4096)


def test_register_counts_of_a_reading():
    imu = Mpu6050(Mpu6050Config(gyro_fs_sel=3, accel_afs_sel=2), np.random.default_rng(0))
    counts = imu.to_counts((0.0, 0.0, G0), (DEG, 0.0, -1e4))
    assert counts == (0, 0, 4096, 16, 0, -32768)  # 4096 LSB/g; 16.4 LSB/(°/s); saturated


def test_saturation_at_full_scale():
    cfg = Mpu6050Config(gyro_fs_sel=0, accel_afs_sel=0, **QUIET)
    imu = Mpu6050(cfg, np.random.default_rng(0))
    acc, gyr = readings(imu, 5, f=(0.0, 5 * G0, -5 * G0), w=(-1000 * DEG, 0.0, 1000 * DEG))
    assert gyr[-1, 0] == pytest.approx(-32768 / 131.0 * DEG)
    assert gyr[-1, 2] == pytest.approx(32767 / 131.0 * DEG)
    assert acc[-1, 1] == pytest.approx(32767 / 16384 * G0)
    assert acc[-1, 2] == pytest.approx(-32768 / 16384 * G0)


def test_mounting_rotation_moves_gravity_to_the_imu_axes():
    # imu_link rolled +90° about base_link x: its y axis is base z (up)
    cfg = Mpu6050Config(mounting_rpy=(math.pi / 2, 0.0, 0.0), **QUIET)
    imu = Mpu6050(cfg, np.random.default_rng(0))
    acc, gyr = readings(imu, 200, w=(0.0, 0.0, 0.5))
    assert acc.mean(axis=0) == pytest.approx([0, 9.81, 0], abs=0.02)
    assert gyr.mean(axis=0) == pytest.approx([0, 0.5, 0], abs=0.01)


def test_dlpf_delays_a_step_and_bias_walks():
    cfg = Mpu6050Config(dlpf_cfg=3, gyro_noise_density=0.0, quantize=False, **QUIET)
    imu = Mpu6050(cfg, np.random.default_rng(0))
    imu.update((0, 0, 9.81), (0, 0, 0), DT)
    out = []
    for _ in range(200):
        imu.update((0, 0, 9.81), (1.0, 0, 0), DT)
        out.append(imu.read()[1][0])
    t_half = (np.argmax(np.array(out) > 0.5) + 1) * DT
    assert 0.003 < t_half < 0.007  # datasheet: 4.8 ms delay at 42 Hz
    walk = Mpu6050(Mpu6050Config(gyro_bias_walk=0.01, gyro_bias_sigma=0.0),
                   np.random.default_rng(0))
    b = []
    for _ in range(2000):
        walk.update((0, 0, 9.81), (0, 0, 0), 0.01)
        walk.read()
        b.append(walk.gyro_bias[0])
    assert np.std(np.diff(b)) == pytest.approx(0.01 * math.sqrt(0.01), rel=0.1)


def test_bad_register_settings_are_rejected_with_a_reason():
    with pytest.raises(ValueError, match='dlpf_cfg must be 0..6'):
        Mpu6050(Mpu6050Config(dlpf_cfg=7), np.random.default_rng(0))
    assert 'gyro_fs_sel' in Mpu6050Config(gyro_fs_sel=4).reason_to_reject()
    assert 'density' in Mpu6050Config(gyro_noise_density=math.nan).reason_to_reject()


def test_same_seed_same_readings():
    a = readings(Mpu6050(Mpu6050Config(), np.random.default_rng(5)), 50)
    b = readings(Mpu6050(Mpu6050Config(), np.random.default_rng(5)), 50)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
