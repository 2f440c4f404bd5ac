"""``bicopter identify``: a profile the simulator loads and a report from a bag, bad input refused
in one line, and the fan jet's intensities from a fan-on run."""

from dataclasses import replace

from bicopter_cli.main import main as cli_main
from bicopter_control.setpoints import Excitation
from bicopter_sim.vehicle import load_profile
from bicopter_tools.identification import synthetic
from bicopter_tools.identification.synthetic import write_bag
from bicopter_tools.tuning.scenarios import scaled_inertia
import pytest

BASE = load_profile('default')
#: A vehicle perturbed as the issue's recovery bar perturbs (as in bicopter_tools'
#: test_identification.py).
TRUE = replace(BASE, inertia=scaled_inertia(BASE.inertia, (1.45, 0.7, 1.2)),
               rotor_time_constant=BASE.rotor_time_constant * 0.65,
               servo_time_constant=BASE.servo_time_constant * 1.4,
               rig_viscous=tuple(v * 1.3 for v in BASE.rig_viscous),
               rig_coulomb=tuple(v * 0.8 for v in BASE.rig_coulomb))


@pytest.fixture(scope='module')
def excited():
    return synthetic.record(TRUE, 20.0, Excitation(start=4.0), seed=4)


def test_identify_verb_writes_a_profile_the_simulator_loads_and_a_report(excited, tmp_path):
    bag = write_bag(excited, tmp_path / 'run')
    out = tmp_path / 'mine.yaml'
    rc = cli_main(['identify', str(bag), '-o', str(out), '--report', str(tmp_path / 'rep'),
                   '--quiet'])
    assert rc == 0
    vehicle = load_profile(str(out))
    assert abs(vehicle.inertia[0] / TRUE.inertia[0] - 1) < 0.1
    assert vehicle.servo_rate_max == BASE.servo_rate_max  # set aside: the base's
    assert vehicle.mass == BASE.mass and vehicle.name == 'mine'
    text = out.read_text()
    assert 'identified' in text and 'base profile: default' in text
    assert (tmp_path / 'mine.imu.yaml').exists()
    report = (tmp_path / 'rep' / 'identification.md').read_text()
    assert 'inertia_x' in report and 'bag0_gyro.png' in report
    assert (tmp_path / 'rep' / 'bag0_spectra.png').stat().st_size > 0
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    SimulatedBicopter(str(out)).step((1500, 1500, 1500, 1500))


def test_identify_verb_refuses_bad_input_in_one_line(excited, tmp_path, capsys):
    assert cli_main(['identify', str(tmp_path / 'nope'), '-o', str(tmp_path / 'v.yaml')]) == 1
    err = capsys.readouterr().err
    assert err.startswith('error:') and 'no such file' in err and len(err.splitlines()) == 1
    bag = write_bag(excited, tmp_path / 'nocmd', commands=False)
    assert cli_main(['identify', str(bag), '-o', str(tmp_path / 'v.yaml')]) == 1
    err = capsys.readouterr().err
    assert '/actuators/command has no messages' in err and len(err.splitlines()) == 1
    assert cli_main(['identify', str(bag), '-o', str(tmp_path / 'v.txt')]) == 2
    assert 'ends in .yaml' in capsys.readouterr().err
    short = synthetic.record(BASE, 1.0, Excitation(), seed=1)
    bag = write_bag(short, tmp_path / 'short')
    assert cli_main(['identify', str(bag), '-o', str(tmp_path / 'v.yaml')]) == 1
    err = capsys.readouterr().err
    assert 'never run' in err and len(err.splitlines()) == 1
    assert not (tmp_path / 'v.yaml').exists()


def test_the_fan_jets_intensities_come_back_from_a_fan_on_run(tmp_path):
    from bicopter_sim.wind import Wind
    wind = Wind(speed_knots=8.0, turbulence='jet', intensity=0.15, jet_intensity=0.33, onset=4.0)
    still = write_bag(synthetic.record(BASE, 16.0, Excitation(start=4.0), seed=4), tmp_path / 's')
    fan = write_bag(synthetic.record(BASE, 24.0, Excitation(angle=0.0, yaw_angle=0.0), seed=3,
                                     wind=wind), tmp_path / 'f')
    out = tmp_path / 'v.yaml'
    assert cli_main(['identify', str(still), '-o', str(out), '--fan', str(fan), '--fan-knots',
                     '8', '--fan-start', '4', '--quiet', '--report', str(tmp_path / 'r')]) == 0
    import yaml
    plant = yaml.safe_load((tmp_path / 'v.plant.yaml').read_text())['plant']['ros__parameters']
    assert plant['turbulence'] == 'jet'
    assert abs(plant['jet_intensity'] / 0.33 - 1) < 0.15
    assert abs(plant['turbulence_intensity'] / 0.15 - 1) < 0.25
    assert 'The disturbance (fan on)' in (tmp_path / 'r' / 'identification.md').read_text()
    assert cli_main(['identify', str(still), '-o', str(out), '--fan', str(fan)]) == 2
