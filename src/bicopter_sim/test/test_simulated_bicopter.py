"""In-process plant + MPU6050: timing, static reading, reproducibility."""

import math

import pytest

from bicopter_sim.simulated_bicopter import SimulatedBicopter


def test_samples_are_one_period_apart_and_read_gravity_at_rest():
    sim = SimulatedBicopter(seed=0)
    samples = sim.run((1000, 1000, 1500, 1500), 100)
    assert [s.time for s in samples[:3]] == pytest.approx([0.0028, 0.0056, 0.0084])
    assert samples[-1].time == pytest.approx(0.28)
    mean_z = sum(s.acc[2] for s in samples) / len(samples)
    assert mean_z == pytest.approx(9.81, abs=0.5)
    assert samples[-1].specific_force == pytest.approx((0, 0, 9.81))
    assert max(map(abs, samples[-1].rpy)) < 1e-12


def test_one_seed_gives_the_same_run_and_another_seed_does_not():
    def run(seed):
        sim = SimulatedBicopter(mode='testbed', wind_knots=9.0, seed=seed)
        hp = sim.hover_pwm()
        return [(s.acc, s.gyro, s.quaternion) for s in sim.run((hp, hp, 1500, 1500), 200)]

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_flight_hover_stays_near_the_ground_point():
    sim = SimulatedBicopter(mode='flight', seed=0, initial={'position': (0, 0, 2)})
    hp = sim.hover_pwm()
    sim.state = sim.state._replace(rotor_speed=(sim.params.hover_rotor_speed(),) * 2,
                                   pwm=(hp, hp, 1500, 1500))
    s = sim.run((hp, hp, 1500, 1500), 357)[-1]
    assert s.position[2] == pytest.approx(2.0, abs=1e-3)
    assert math.isclose(s.time, 357 * 0.0028)


def test_a_bad_command_is_held_and_counted_once_per_period():
    sim = SimulatedBicopter(seed=0)
    sim.step((1600, 1600, 1500, 1500))
    s = sim.step((float('nan'), 1600, 1500, 3000))
    assert s.state.pwm == (1600, 1600, 1500, 2000)
    assert sim.input_counts.as_dict() == {'nonfinite': 1, 'clamped': 1}


def test_paper_profile_rests_stably_on_the_ground_and_on_the_rig():
    for mode in ('flight', 'testbed'):
        sim = SimulatedBicopter('paper', mode, seed=0)
        start = sim.state.position
        s = sim.run((1000, 1000, 1500, 1500), 300)[-1]
        assert s.position == pytest.approx(start, abs=1e-4)
        assert max(map(abs, s.omega)) < 1e-6
        assert s.specific_force == pytest.approx((0, 0, 9.81), abs=1e-3)
