"""``bicopter identify`` (issue 28): a perturbed vehicle's inertia, lags and friction recovered
from a recording of its closed-loop excitation, the parameters the data cannot determine reported
as such and left at their start values, the IMU's noise from the rest samples, and the verb's
files and one-line refusals."""

from dataclasses import replace
import math

import numpy as np
import pytest

from bicopter_control.setpoints import Excitation
from bicopter_tools.identification import fit, parameters, synthetic
from bicopter_tools.identification.identify import identify, sensor_estimates
from bicopter_tools.identification.prepare import rest_of, segment
from bicopter_tools.identification.recording import load
from bicopter_tools.identification.synthetic import write_bag
from bicopter_tools.tuning.scenarios import scaled_inertia
from bicopter_sim.mpu6050 import Mpu6050Config
from bicopter_sim.vehicle import load_profile

BASE = load_profile('default')
#: A vehicle perturbed as the issue's recovery bar perturbs: inertia (its second moments), rotor
#: lag, servo lag and rig friction each scaled by a factor in 0.6–1.6.
TRUE = replace(BASE, inertia=scaled_inertia(BASE.inertia, (1.45, 0.7, 1.2)),
               rotor_time_constant=BASE.rotor_time_constant * 0.65,
               servo_time_constant=BASE.servo_time_constant * 1.4,
               rig_viscous=tuple(v * 1.3 for v in BASE.rig_viscous),
               rig_coulomb=tuple(v * 0.8 for v in BASE.rig_coulomb))
SECONDS = 20.0


@pytest.fixture(scope='module')
def excited():
    return synthetic.record(TRUE, SECONDS, Excitation(start=4.0), seed=4)


def test_identified_parameters_are_within_ten_percent_and_the_rest_is_not_invented(excited):
    rest = rest_of(excited)
    seg = segment(excited, Mpu6050Config(), rest)
    result = fit.fit([seg], BASE)
    truth = dict(zip(parameters.PARAMETERS, parameters.values(TRUE, list(parameters.PARAMETERS))))
    identified = [e for e in result.estimates if e.identifiable]
    names = {e.name for e in identified}
    # the excitation moves every axis: the three inertias and both lags are determined
    assert {'inertia_x', 'inertia_y', 'inertia_z', 'rotor_time_constant',
            'servo_time_constant'} <= names
    for e in identified:
        assert abs(e.value / truth[e.name] - 1) < 0.10, e
        assert e.low < e.value < e.high and e.relative <= 0.05
    # the servo never reaches its rate limit: set aside at its start value, with the reason
    rate = result.estimate('servo_rate_max')
    assert not rate.identifiable and rate.value == BASE.servo_rate_max
    assert 'hardly depends' in rate.reason
    # whatever is not identified says why and is not reported with an interval it does not have
    for e in result.estimates:
        if not e.identifiable:
            assert e.reason
    # the fitted model replays the gyro to within its noise; the start model did not
    noise = rest.gyro_sigma
    assert np.all(result.rms_end < 1.5 * noise) and np.all(result.rms_start > 3 * noise)


def test_without_excitation_nothing_is_identified_and_nothing_invented():
    still = synthetic.record(TRUE, 8.0, Excitation(angle=0.0, yaw_angle=0.0, start=4.0),
                             seed=2)
    seg = segment(still, Mpu6050Config(), rest_of(still))
    result = fit.fit([seg], BASE, ('inertia_x', 'servo_rate_max', 'rig_coulomb_z'))
    assert not any(e.identifiable for e in result.estimates)
    rate = result.estimate('servo_rate_max')
    assert rate.value == BASE.servo_rate_max and math.isnan(rate.relative)


def test_imu_noise_density_comes_back_from_the_rest_samples(excited):
    config = Mpu6050Config()
    sensor = {s.name: s for s in sensor_estimates([rest_of(excited)], [excited], config)}
    g = sensor['gyro_noise_density']
    assert abs(g.value / config.gyro_noise_density - 1) < 0.1 and g.low < g.value < g.high
    a = sensor['accel_noise_density']
    assert abs(a.value / config.accel_noise_density - 1) < 0.1


def test_a_bag_reads_back_as_the_recording(excited, tmp_path):
    rec = load(write_bag(excited, tmp_path / 'run'))
    assert len(rec) == len(excited)
    np.testing.assert_allclose(rec.command, excited.command)
    np.testing.assert_allclose(rec.gyro, excited.gyro)
    np.testing.assert_allclose(rec.attitude, excited.attitude, atol=1e-12)


def test_identify_of_several_bags_fits_one_vehicle(excited, tmp_path):
    other = synthetic.record(TRUE, 12.0, Excitation(start=4.0, period=10.0), seed=9)
    paths = [write_bag(excited, tmp_path / 'a'), write_bag(other, tmp_path / 'b')]
    ident = identify(paths, 'default')
    assert len(ident.recordings) == 2 and len(ident.sensor) == 4  # a bias per bag, 2 densities
    identified = [e for e in ident.fit.estimates if e.identifiable]
    assert {'inertia_y', 'servo_time_constant'} <= {e.name for e in identified}
    for e in identified:
        assert abs(e.value / parameters.PARAMETERS[e.name].get(TRUE) - 1) < 0.1, e


def test_a_subset_fitted_against_wrong_fixed_values_is_not_reported_identified(excited):
    # only the pitch inertia and the servo lag free, everything else at the default's values
    # (the true vehicle's differ by 0.65–1.45): the fit leaves several times the noise
    seg = segment(excited, Mpu6050Config(), rest_of(excited))
    result = fit.fit([seg], BASE, ('inertia_y', 'servo_time_constant'))
    assert not any(e.identifiable for e in result.estimates)
    assert all('noise' in e.reason for e in result.estimates)
