"""The fan's jet (issue 28): span-differential gusts at the rotor hubs with the stated spread,
the jet's profile off its axis, and the rolling moment they make where a uniform wind makes
almost none."""

import math

import numpy as np

from bicopter_sim.plant import Plant
from bicopter_sim.vehicle import load_profile
from bicopter_sim.wind import Wind, lateral_correlation

VEHICLE = load_profile('default')


def test_hub_gusts_have_the_spread_of_partly_correlated_turbulence():
    w = Wind(speed_knots=8.0, turbulence='jet', jet_intensity=0.3)
    g = lateral_correlation(0.45, 0.5)
    assert math.isclose(g, (1 - 0.45) * math.exp(-0.9))
    assert math.isclose(w.jet_sigma(0.225), 0.3 * w.speed * math.sqrt((1 - g) / 2))
    # the plant's OU process keeps that σ: a long run of the hub gusts
    plant = Plant(VEHICLE, 'testbed', w, np.random.default_rng(3))
    s = plant.initial_state()
    hover = VEHICLE.hover_pwm()
    samples = []
    for k in range(20000):
        s = plant.step(s, (hover, hover, 1500, 1500), 0.0007)
        if k % 20 == 0:
            samples.append(s.jet)
    sd = np.std(np.array(samples), axis=0)
    assert np.all(np.abs(sd / w.jet_sigma(0.225) - 1) < 0.25), sd


def test_the_jet_profile_off_axis_makes_the_hubs_speeds_differ():
    on_axis = Wind(speed_knots=8.0, turbulence='jet')
    assert on_axis.jet_mean(0.225) == 0.0
    # the vehicle 0.1 m to the left of the axis (+y): its left hub is farther out, slower
    left = Wind(speed_knots=8.0, turbulence='jet', offset=0.1, half_width=0.3)
    assert left.jet_mean(0.225) < 0.0
    assert Wind(speed_knots=8.0, turbulence='dryden', offset=0.1).jet_mean(0.225) == 0.0


def _roll_rate_rms(turbulence):
    w = Wind(speed_knots=8.0, turbulence=turbulence, jet_intensity=0.3)
    plant = Plant(VEHICLE, 'testbed', w, np.random.default_rng(5))
    hover = VEHICLE.hover_pwm()
    s = plant.initial_state(rotor_speed=(VEHICLE.hover_rotor_speed(),) * 2,
                            pwm=(hover, hover, 1500, 1500))
    rates = []
    for _ in range(3000):  # 2.1 s open loop at hover
        s = plant.step(s, (hover, hover, 1500, 1500), 0.0007)
        rates.append(s.omega[0])
    return float(np.sqrt(np.mean(np.square(rates))))


def test_the_jet_rolls_a_symmetric_vehicle_a_uniform_wind_hardly_does():
    uniform, jet = _roll_rate_rms('dryden'), _roll_rate_rms('jet')
    assert jet > 5 * uniform, (uniform, jet)
