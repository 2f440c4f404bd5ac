"""An identification run of the simulated test bed recorded through the ROS graph: the testbed
launch profile in lockstep with the setpoint node in ``excite`` mode, yaw on heading hold (so
the yaw setpoint moves the vehicle), a vehicle profile file for the plant, and the recorder.
The same as ``bicopter launch testbed --record DIR --set setpoint.mode=excite
--set pid_yaw.heading_hold=true --set plant.profile=VEHICLE.yaml`` (docs/identification.md).
"""

#: The overrides of an excitation run (node.parameter → value), besides the plant's profile.
EXCITE = {'setpoint.mode': 'excite', 'pid_yaw.heading_hold': True, 'setpoint.f1': 5.0,
          'setpoint.excite_start': 4.0}


def record_excitation(vehicle, out_dir, seconds, bag_name, seed=1, wind_knots=0.0,
                      domain_id=None, log_dir=None, echo=None, overrides=None):
    """Run the excitation for ``seconds`` of sim time on ``vehicle`` (a profile name or .yaml
    path) and record it to ``out_dir/bag_name``; returns (bag path, the launcher's RunResult).
    Raises RuntimeError with the launcher's reason when the run failed."""
    from pathlib import Path

    from bicopter_bringup.launcher import launch
    settings = {**EXCITE, 'plant.profile': str(vehicle), 'recorder.bag_name': bag_name,
                **(overrides or {})}
    result = launch('testbed', wind_knots=wind_knots, duration=seconds, seed=seed,
                    clock='lockstep', record=str(out_dir), overrides=settings,
                    domain_id=domain_id, log_dir=log_dir, echo=echo, rmse_skip=0.5)
    bag = Path(out_dir) / bag_name
    if not result.ok or not bag.exists():
        raise RuntimeError(f'identification run on {vehicle} failed: '
                           f'{result.error or result.failed_node or result.stopped_by}; logs in '
                           f'{result.log_dir}')
    return bag, result
