"""The fan's switch-on time: still air before ``onset``, the configured wind after it."""

import math

import numpy as np

from bicopter_sim.plant import Plant
from bicopter_sim.vehicle import load_profile
from bicopter_sim.wind import KNOT, Wind


def test_still_air_before_onset_and_mean_wind_after():
    wind = Wind(speed_knots=8.0, turbulence='none', onset=5.0)
    state = wind.initial_state()
    assert wind.velocity(state, 4.999) == (0.0, 0.0, 0.0)
    vx, vy, vz = wind.velocity(state, 5.0)
    assert math.isclose(-vx, 8.0 * KNOT) and vy == 0.0 and vz == 0.0
    assert wind.velocity(state) == wind.velocity(state, 5.0)  # no time: always on


def test_plant_feels_the_wind_only_after_onset():
    params = load_profile('default')
    plant = Plant(params, 'testbed', Wind(speed_knots=10.0, onset=0.5),
                  np.random.default_rng(3))
    hover = params.hover_pwm()
    s = plant.initial_state(pwm=(hover, hover, 1500.0, 1500.0),
                            rotor_speed=(params.hover_rotor_speed(),) * 2)
    for _ in range(int(0.5 / 0.0007)):
        s = plant.step(s, (hover, hover, 1500.0, 1500.0), 0.0007)
    calm = abs(Plant.rpy(s)[1])
    for _ in range(int(0.5 / 0.0007)):
        s = plant.step(s, (hover, hover, 1500.0, 1500.0), 0.0007)
    assert calm < 1e-6 < abs(Plant.rpy(s)[1])
