"""Conversions against scipy's independent rotation implementation, on random rotations."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bicopter_common.rotations import quat_from_rpy, quat_multiply, quat_rotate, quat_to_rpy
from bicopter_estimation.quaternion import (from_gravity, gravity, inclination_angle,
                                            yaw_pitch_roll)

ROTATIONS = Rotation.random(200, random_state=1)


def wxyz(r):
    x, y, z, w = r.as_quat()
    return (w, x, y, z)


@pytest.mark.parametrize('i', range(0, 200, 7))
def test_quat_to_rpy_and_back_match_scipy(i):
    r = ROTATIONS[i]
    yaw, pitch, roll = r.as_euler('ZYX')
    assert quat_to_rpy(*wxyz(r)) == pytest.approx((roll, pitch, yaw), abs=1e-9)
    q = quat_from_rpy(roll, pitch, yaw)
    assert abs(np.dot(q, wxyz(r))) == pytest.approx(1.0, abs=1e-12)


def test_gravity_rotate_and_multiply_match_scipy():
    for k in range(len(ROTATIONS)):
        r = ROTATIONS[k]
        q = wxyz(r)
        m = r.as_matrix()
        assert gravity(q) == pytest.approx(tuple(m.T @ [0, 0, 1]), abs=1e-12)
        v = (0.3, -1.2, 2.0)
        assert quat_rotate(q, v) == pytest.approx(tuple(m @ v), abs=1e-12)
        other = ROTATIONS[(k + 1) % len(ROTATIONS)]
        prod = quat_multiply(q, wxyz(other))
        assert abs(np.dot(prod, wxyz(r * other))) == pytest.approx(1.0, abs=1e-12)


def test_dmp_yaw_pitch_roll_is_aircraft_signs_of_zyx():
    for k in range(len(ROTATIONS)):
        q = wxyz(ROTATIONS[k])
        roll, pitch, yaw = quat_to_rpy(*q)
        if gravity(q)[2] <= 0.05:
            continue  # upside down: the DMP continues pitch past ±90°, ZYX flips roll/yaw
        y, p, r = yaw_pitch_roll(q)
        assert (y, p, r) == pytest.approx((-yaw, -pitch, roll), abs=1e-9)


def test_paper_typos_would_fail():
    """The printed eq2w20 (sign of q_y q_z in g_y, no −q_y² in g_z) is not a rotation."""
    q = wxyz(ROTATIONS[3])
    w, x, y, z = q
    printed = (2 * (x * z - w * y), 2 * (w * x - y * z), w * w - x * x + z * z)
    assert printed != pytest.approx(gravity(q), abs=1e-3)


def test_through_plus_minus_90_pitch():
    for pitch in (math.radians(89.9), math.pi / 2, -math.pi / 2):
        q = quat_from_rpy(0.0, pitch, 0.0)
        assert quat_to_rpy(*q)[1] == pytest.approx(pitch, abs=1e-6)
    # DMP pitch keeps going past 90° when the body is upside down (nose down 120°)
    q = quat_from_rpy(0.0, math.radians(120.0), 0.0)
    assert yaw_pitch_roll(q)[1] == pytest.approx(-math.radians(120.0), abs=1e-9)


def test_from_gravity_and_inclination():
    for k in range(0, len(ROTATIONS), 5):
        q = wxyz(ROTATIONS[k])
        g = gravity(q)
        q0 = from_gravity(*(9.81 * v for v in g))
        assert gravity(q0) == pytest.approx(g, abs=1e-9)
        assert inclination_angle(q, q0) == pytest.approx(0.0, abs=1e-6)
    assert gravity(from_gravity(0.0, 0.0, -1.0)) == pytest.approx((0.0, 0.0, -1.0))
    tilted = quat_from_rpy(math.radians(3.0), 0.0, 1.0)
    assert math.degrees(inclination_angle(tilted, (1.0, 0.0, 0.0, 0.0))) == pytest.approx(3.0)
    with pytest.raises(ValueError):
        from_gravity(0.0, 0.0, 0.0)
