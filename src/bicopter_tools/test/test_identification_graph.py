"""Issue 28's recovery bar, one case: a perturbed vehicle flown through the ROS graph (lockstep,
the setpoint node's excitation, the recorder), its bag identified; each parameter reported
identified is within 10 % of the truth. The study of five vehicles is
``benchmarks/bench_identify.py``."""

from dataclasses import replace

from bicopter_tools.identification.graph_run import record_excitation
from bicopter_tools.identification.identify import identify
from bicopter_tools.identification import parameters
from bicopter_tools.tuning.scenarios import scaled_inertia
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_sim.vehicle import load_profile, write_profile

FIT = ('inertia_x', 'inertia_y', 'inertia_z', 'rotor_time_constant', 'servo_time_constant')


def test_a_perturbed_vehicle_recorded_through_the_graph_is_recovered(ros_graph, tmp_path):  # noqa: F811
    base = load_profile('default')
    true = replace(base, inertia=scaled_inertia(base.inertia, (0.75, 1.35, 1.1)),
                   rotor_time_constant=base.rotor_time_constant * 1.4,
                   servo_time_constant=base.servo_time_constant * 0.7)
    path = write_profile(true, tmp_path / 'true.yaml', header='a perturbed vehicle')
    lines = []
    bag, result = record_excitation(path, tmp_path / 'bags', 12.0, 'excite',
                                    domain_id=ros_graph.domain_id, log_dir=tmp_path / 'logs',
                                    echo=lines.append)
    ident = identify([bag], 'default', FIT)
    identified = [e for e in ident.fit.estimates if e.identifiable]
    assert identified, [(e.name, e.reason) for e in ident.fit.estimates]
    for e in identified:
        truth = parameters.PARAMETERS[e.name].get(true)
        assert abs(e.value / truth - 1) < 0.10, (e, truth)
    # the plant flew the file's vehicle: the start model (the default) misses the gyro
    assert max(ident.fit.rms_start / ident.rests[0].gyro_sigma) > 3
