"""Plant core: the paper's model at small angles, analytic cases, invariants, signs, bad input."""

from dataclasses import replace
import math

import numpy as np
import pytest

from bicopter_sim.plant import Plant
from bicopter_common.rotations import quat_to_matrix, rotate
from bicopter_sim.testbed import inertia_matrix
from bicopter_sim.vehicle import load_profile
from bicopter_sim.wind import Wind

PAPER = load_profile('paper')
DEFAULT = load_profile('default')


def pwm_for(p, omega):
    """ESC pulse whose steady rotor speed is ``omega``."""
    return p.esc_pwm_min + omega / p.max_rotor_speed * (p.esc_pwm_max - p.esc_pwm_min)


def still(p):
    """No air damping or reaction torque: the paper's idealised model."""
    return replace(p, torque_coefficient=0.0, rotor_drag_coefficient=0.0, flapping_coefficient=0.0,
                   drag_area=(0.0, 0.0, 0.0), rotor_inertia=0.0, rig_viscous=(0.0, 0.0, 0.0),
                   rig_coulomb=(0.0, 0.0, 0.0))


def accel_with(plant, wl, wr, gl, gr):
    s = plant.initial_state(rotor_speed=(wl, wr), tilt=(gl, gr))
    return plant.accelerations(s)[1]


@pytest.mark.parametrize('profile', [PAPER, DEFAULT])
def test_small_angles_reduce_to_the_papers_rotational_model(profile):
    """eq3w43 with u2..u4 of eq3w39–eq3w41 (u in N: C_T·Ω² is the rotor thrust F)."""
    p = still(profile)
    plant = Plant(p, 'testbed')
    ixx, iyy, izz = p.inertia
    L, h = p.arm_length, p.rotor_height
    w0 = p.hover_rotor_speed()
    # eq3w45: roll from differential thrust, servos at zero
    wl, wr = w0 * 1.02, w0 * 0.98
    FL, FR = p.k_thrust * wl ** 2, p.k_thrust * wr ** 2
    roll = accel_with(plant, wl, wr, 0.0, 0.0)
    assert roll[0] == pytest.approx(L / ixx * (FL - FR), rel=1e-9)
    assert roll[1] == pytest.approx(0.0, abs=1e-9) and roll[2] == pytest.approx(0.0, abs=1e-9)
    # the paper's sign F_R − F_L is the opposite of r × F in FLU with the right rotor at −y
    assert roll[0] == pytest.approx(-L / ixx * (FR - FL), rel=1e-9)
    # eq3w46: pitch from equal tilts; eq3w47: yaw from opposite tilts (small angles)
    g = 0.01
    F = p.k_thrust * w0 ** 2
    pitch = accel_with(plant, w0, w0, g, g)
    assert pitch[1] == pytest.approx(h / iyy * (F * math.sin(g) + F * math.sin(g)), rel=1e-9)
    assert pitch[0] == pytest.approx(0.0, abs=1e-9)
    yaw = accel_with(plant, w0, w0, -g, g)
    assert yaw[2] == pytest.approx(L / izz * (F * math.sin(g) - F * math.sin(-g)), rel=1e-9)
    assert yaw[1] == pytest.approx(0.0, abs=1e-9)


def test_roll_transfer_function_of_the_paper_profile():
    """roll modelTF: Φ/U₂ = 1939.7/s², U₂ = T_L − T_R (N) in FLU."""
    plant = Plant(still(PAPER), 'testbed')
    w0 = PAPER.hover_rotor_speed()
    wl, wr = w0 * 1.001, w0 * 0.999
    u2 = PAPER.k_thrust * (wl ** 2 - wr ** 2)
    assert accel_with(plant, wl, wr, 0.0, 0.0)[0] / u2 == pytest.approx(1939.7, abs=0.05)


def test_roll_step_follows_the_double_integrator():
    p = still(PAPER)
    plant = Plant(p, 'testbed')
    w0 = p.hover_rotor_speed()
    wl, wr = w0 * 1.0005, w0 * 0.9995
    u2 = p.k_thrust * (wl ** 2 - wr ** 2)
    s = plant.initial_state(rotor_speed=(wl, wr), pwm=(pwm_for(p, wl), pwm_for(p, wr), 1500, 1500))
    dt, t_end = 0.0007, 0.1
    for _ in range(round(t_end / dt)):
        s = plant.step(s, (pwm_for(p, wl), pwm_for(p, wr), 1500, 1500), dt)
    expected = 0.5 * 1939.7 * u2 * s.t ** 2
    assert 0.02 < expected < 0.2
    assert plant.rpy(s)[0] == pytest.approx(expected, rel=2e-3)


def test_hover_thrust_equals_weight():
    p = DEFAULT
    plant = Plant(p, 'flight')
    w0 = p.hover_rotor_speed()
    assert 2 * p.k_thrust * w0 ** 2 == pytest.approx(p.mass * p.gravity)
    s = plant.initial_state(position=(0, 0, 10), rotor_speed=(w0, w0),
                            pwm=(p.hover_pwm(), p.hover_pwm(), 1500, 1500))
    for _ in range(1000):
        s = plant.step(s, (p.hover_pwm(), p.hover_pwm(), 1500, 1500), 0.001)
    assert s.position[2] == pytest.approx(10.0, abs=1e-6)
    assert max(abs(v) for v in s.omega) < 1e-9
    f, _ = plant.ideal_imu(s)
    assert f == pytest.approx((0.0, 0.0, p.gravity), abs=1e-9)


def test_free_fall_reads_zero_specific_force():
    plant = Plant(still(DEFAULT), 'flight')
    s = plant.initial_state(position=(0, 0, 50), rpy=(0.3, -0.2, 1.0))
    for _ in range(1000):
        s = plant.step(s, (1000, 1000, 1500, 1500), 0.001)
    assert s.t == pytest.approx(1.0)
    assert s.position[2] == pytest.approx(50 - 0.5 * DEFAULT.gravity, abs=1e-9)
    assert s.velocity[2] == pytest.approx(-DEFAULT.gravity, abs=1e-9)
    assert plant.ideal_imu(s)[0] == pytest.approx((0, 0, 0), abs=1e-9)
    # with air drag the fall is slower and the accelerometer feels the drag
    drag = Plant(DEFAULT, 'flight')
    s = drag.initial_state(position=(0, 0, 50))
    for _ in range(1000):
        s = drag.step(s, (1000, 1000, 1500, 1500), 0.001)
    assert -DEFAULT.gravity < s.velocity[2] < -0.8 * DEFAULT.gravity
    assert drag.ideal_imu(s)[0][2] > 0.1


def test_torque_free_tumbling_conserves_energy_and_momentum():
    p = still(DEFAULT)
    plant = Plant(p, 'flight')
    s = plant.initial_state(position=(0, 0, 1e4), omega=(1.0, 8.0, 0.5))
    inertia = p.inertia

    def invariants(s):
        w = s.omega
        e = 0.5 * sum(inertia[i] * w[i] ** 2 for i in range(3))
        hb = [inertia[i] * w[i] for i in range(3)]
        hw = rotate(quat_to_matrix(*s.quaternion), *hb)
        return e, hw

    e0, h0 = invariants(s)
    for _ in range(2000):
        s = plant.step(s, (1000, 1000, 1500, 1500), 0.0007)
    e1, h1 = invariants(s)
    assert e1 == pytest.approx(e0, rel=1e-6)
    assert h1 == pytest.approx(h0, rel=1e-5, abs=1e-9)
    assert max(abs(v) for v in s.omega) > 1  # it did tumble (intermediate axis)


def test_rig_pendulum_conserves_energy_without_friction():
    p = replace(still(DEFAULT), rig_pivot=(0.0, 0.0, 0.03),
                rig_limits=(math.inf, math.inf, math.inf))
    plant = Plant(p, 'testbed')
    Ip = inertia_matrix(p, p.rig_pivot)

    def energy(s):
        w = s.omega
        kin = 0.5 * sum(w[i] * sum(Ip[3 * i + j] * w[j] for j in range(3)) for i in range(3))
        return kin + p.mass * p.gravity * s.position[2]

    s = plant.initial_state(rpy=(0.4, 0.2, 0.0))
    e0 = energy(s)
    rolls = []
    for _ in range(3000):
        s = plant.step(s, (1000, 1000, 1500, 1500), 0.0007)
        rolls.append(plant.rpy(s)[0])
    assert energy(s) == pytest.approx(e0, abs=1e-7)
    assert min(rolls) < -0.3  # it swung through the bottom
    # pendulum about the pivot above the CoG: the CoG hangs below it
    assert plant.initial_state().position == pytest.approx((0, 0, -0.03))


def test_rig_friction_and_stops_bound_the_motion():
    plant = Plant(DEFAULT, 'testbed')
    s = plant.initial_state(omega=(5.0, 0.0, 0.0))
    peak, late = 0.0, 0.0
    for i in range(6000):
        s = plant.step(s, (1000, 1000, 1500, 1500), 0.0007)
        peak = max(peak, plant.rpy(s)[0])
        if i > 5000:
            late = max(late, abs(s.omega[0]))
    assert DEFAULT.rig_limits[0] < peak < DEFAULT.rig_limits[0] + 0.3
    assert late < 2.5  # friction and stop damping take energy out
    assert s.position == (0.0, 0.0, 0.0)  # translation locked


def test_sign_chain_per_axis_with_default_servo_mounting():
    """Left motor up → roll +; MultiWii pitch (L = mid + p, R = mid − p) → pitch + (nose down);
    MultiWii yaw (L = R = mid + y) → yaw − (nose right)."""
    p = DEFAULT
    plant = Plant(p, 'testbed')
    hp = p.hover_pwm()
    w0 = p.hover_rotor_speed()

    def response(pwm):
        s = plant.initial_state(rotor_speed=(w0, w0), pwm=(hp, hp, 1500, 1500))
        for _ in range(50):
            s = plant.step(s, pwm, 0.0007)
        return s.omega

    assert response((hp + 50, hp - 50, 1500, 1500))[0] > 0
    assert response((hp, hp, 1550, 1450))[1] > 0
    assert response((hp, hp, 1550, 1550))[2] < 0
    s = plant.step(plant.initial_state(), (hp, hp, 2000, 2000), 0.5)
    assert s.tilt[0] > 0 > s.tilt[1]
    flipped = Plant(p.with_servo_dirs(-1, 1), 'testbed')
    s = flipped.step(flipped.initial_state(), (hp, hp, 2000, 2000), 0.5)
    assert s.tilt[0] < 0 < s.tilt[1]


def test_reaction_torque_yaws_against_the_spin():
    p = DEFAULT
    plant = Plant(replace(p, rotor_inertia=0.0), 'testbed')
    w0 = p.hover_rotor_speed()
    # left spins CCW (spin_left = +1): more left speed → body yaws clockwise (−z)
    assert accel_with(plant, w0 * 1.1, w0, 0.0, 0.0)[2] < 0
    assert accel_with(plant, w0, w0 * 1.1, 0.0, 0.0)[2] > 0
    assert accel_with(plant, w0, w0, 0.0, 0.0)[2] == pytest.approx(0.0, abs=1e-12)


def test_actuators_lag_rate_limit_and_dead_band():
    p = DEFAULT
    plant = Plant(p, 'testbed')
    s = plant.initial_state()
    s1 = plant.step(s, (2000, 2000, 2000, 1000), p.rotor_time_constant)
    assert s1.rotor_speed[0] == pytest.approx(p.max_rotor_speed * (1 - math.exp(-1)))
    s2 = plant.step(s, (1000, 1000, 2000, 1000), 0.01)
    assert s2.tilt[0] == pytest.approx(p.servo_rate_max * 0.01)  # rate-limited
    assert s2.tilt[1] == pytest.approx(p.servo_rate_max * 0.01)  # right servo mirrored
    s3 = plant.step(s, (1000, 1000, 1502, 1500), 0.5)
    assert s3.tilt == (0.0, 0.0)  # 2 µs is inside the 5 µs dead band
    s4 = plant.step(s, (1000, 1000, 1600, 1500), 1.0)
    assert s4.tilt[0] == pytest.approx(100 / p.servo_us_per_rad, abs=0.5 * 5 / p.servo_us_per_rad)


def test_bad_commands_are_held_or_clamped_and_counted():
    p = DEFAULT
    plant = Plant(p, 'testbed')
    s = plant.initial_state()
    s = plant.step(s, (1600, 1600, 1600, 1400), 0.001)
    s = plant.step(s, (math.nan, math.inf, 'x', None), 0.001)
    assert s.pwm == (1600, 1600, 1600, 1400)
    assert plant.counts.nonfinite == 4
    s = plant.step(s, (5000, -3, 2600, 0), 0.001)
    assert s.pwm == (2000, 1000, 2000, 1000)
    assert plant.counts.clamped == 4
    s = plant.step(s, (1500,), 0.001)
    assert s.pwm[0] == 1500 and plant.counts.nonfinite == 7
    assert all(math.isfinite(v) for v in s.omega + s.quaternion)


def test_flight_mode_rests_on_the_ground_and_takes_off():
    p = DEFAULT
    plant = Plant(p, 'flight')
    s = plant.initial_state()
    for _ in range(1000):
        s = plant.step(s, (1000, 1000, 1500, 1500), 0.0007)
    assert s.position[2] == pytest.approx(plant.initial_state().position[2], abs=1e-4)
    assert plant.ideal_imu(s)[0] == pytest.approx((0, 0, p.gravity), abs=1e-3)
    for _ in range(1500):
        s = plant.step(s, (1800, 1800, 1500, 1500), 0.0007)
    assert s.position[2] > 0.3 and s.velocity[2] > 0


def test_head_wind_pitches_the_nose_up_and_turbulence_is_seeded():
    def run(seed):
        plant = Plant(DEFAULT, 'testbed', Wind(speed_knots=9.0), np.random.default_rng(seed))
        hp = DEFAULT.hover_pwm()
        w0 = DEFAULT.hover_rotor_speed()
        s = plant.initial_state(rotor_speed=(w0, w0), pwm=(hp, hp, 1500, 1500))
        for _ in range(300):
            s = plant.step(s, (hp, hp, 1500, 1500), 0.0007)
        return s

    a, b, c = run(1), run(1), run(2)
    assert a == b and a != c
    assert Plant.rpy(a)[1] < -0.01  # nose up is negative pitch in FLU
    with pytest.raises(ValueError):
        Plant(DEFAULT, 'testbed', Wind(speed_knots=9.0))


def test_dryden_turbulence_has_the_configured_intensity():
    w = Wind(speed_knots=10.0, intensity=0.2, length_scale=0.5)
    rng = np.random.default_rng(3)
    st = w.initial_state(rng)
    dt = 0.002
    out = []
    noise = rng.standard_normal((60000, 3))
    for n in noise:
        st = w.step(st, dt, n)
        out.append(w.velocity(st))
    v = np.array(out)
    sigma = 0.2 * w.speed
    assert v[:, 0].mean() == pytest.approx(-w.speed, abs=0.1 * sigma)
    assert np.std(v, axis=0) == pytest.approx([sigma] * 3, rel=0.1)
