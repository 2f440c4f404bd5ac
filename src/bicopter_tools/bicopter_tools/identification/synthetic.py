"""A recorded run made in process, without ROS: the test bed flown with the MultiWii test-bed
gains under the identification's excitation, on the same cores the graph's nodes run
(``SimulatedBicopter``, the attitude_estimator's core, the MultiWii PIDs, the BI mixer) and in the
lockstep graph's order (the command computed from sample k drives period k+1).

For the unit tests and the method measurements of ``benchmarks/bench_identify.py``, which need
many recordings fast; the recovery bar itself is measured on runs recorded through the ROS graph.
"""

import numpy as np

from bicopter_common.rotations import quat_to_rpy

from .recording import Recording


def record(vehicle, seconds, excitation, seed=0, throttle=1650.0, arm_after=2.5,
           imu_config=None, wind=None):
    """A :class:`~.recording.Recording` of ``seconds`` of sim time on the rig.

    ``vehicle``: :class:`~bicopter_sim.vehicle.VehicleParams` (or a profile name);
    ``excitation``: :class:`bicopter_control.setpoints.Excitation` (its ``start`` in sim time);
    yaw holds the excited heading (MultiWii's heading hold). ``throttle`` µs; the mixer arms at
    ``arm_after`` s. The estimator's attitude is the recording's attitude, the simulator's truth
    its truth. ``wind``: a :class:`~bicopter_sim.wind.Wind` (still air if None).
    """
    from bicopter_tools.closed_loop import NodeEstimatorAttitude, make_pids
    from bicopter_control.mixer import MixerConfig, mix
    from bicopter_control.setpoints import Setpoint
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    sim = SimulatedBicopter(vehicle, 'testbed', seed=seed, imu_config=imu_config, wind=wind)
    attitude = NodeEstimatorAttitude()
    pids = make_pids('multiwii', 'testbed', heading_hold=True)
    mixer = MixerConfig()
    setpoint = excitation.source(Setpoint(0.0, 0.0, 0.0, throttle))
    n = int(round(seconds / sim.imu_period))
    rest = mix(mixer, mixer.min_command, 0, 0, 0, armed=False).as_tuple()
    rows = {'command': [rest], 'gyro': [], 'accel': [], 'attitude': [], 'truth': []}
    first = sim.imu.read()  # sample 0: the initial state, before any period
    s0 = sim.state
    rows['gyro'].append(first[1])
    rows['accel'].append(first[0])
    rows['truth'].append(quat_to_rpy(*s0.quaternion))
    rpy, rates = attitude(_Reading(0.0, first))
    rows['attitude'].append(rpy)
    cmd = _control(pids, mixer, setpoint(0.0), rpy, rates, arm_after, 0.0, mix)
    for _ in range(n):
        rows['command'].append(cmd)
        s = sim.step(cmd)
        rpy, rates = attitude(s)
        rows['gyro'].append(s.gyro)
        rows['accel'].append(s.acc)
        rows['attitude'].append(rpy)
        rows['truth'].append(s.rpy)
        cmd = _control(pids, mixer, setpoint(s.time), rpy, rates, arm_after, s.time, mix)
    t = np.arange(n + 1) * sim.imu_period
    arrays = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    return Recording('synthetic', 0.0, t, np.full(n + 1, sim.imu_period), arrays['command'],
                     arrays['gyro'], arrays['accel'], arrays['attitude'], arrays['truth'],
                     'actuators/command', 'attitude')


class _Reading:
    """The attitude source's view of sample 0 (the chip's first reading)."""

    def __init__(self, time, reading):
        self.time = time
        self.acc, self.gyro = reading


def _control(pids, mixer, sp, rpy, rates, arm_after, t, mix):
    out = [pids[a].update(rpy[i], getattr(sp, a), rates[i], sp.throttle).output
           for i, a in enumerate(('roll', 'pitch', 'yaw'))]
    return mix(mixer, sp.throttle, out[0], out[1], out[2], t >= arm_after).as_tuple()


def write_bag(recording, path, commands=True, attitude=True):
    """Write ``recording`` to a bag at ``path`` as the lockstep graph's recorder writes it:
    imu/data_raw and attitude stamped with their samples, each command stamped with the sample it
    was computed from; ``commands``/``attitude`` False leave that topic empty (bad input for
    the tests). Returns ``path``."""
    from bicopter_bags.writer import BagWriter
    from bicopter_common import cdr
    from bicopter_common.msgtypes import message_definition
    writer = BagWriter(path, fsync=False)
    topics = {name: writer.add_topic(name, kind, *message_definition(kind))
              for name, kind in (('/imu/data_raw', 'sensor_msgs/msg/Imu'),
                                 ('/actuators/command', 'sensor_msgs/msg/JointState'),
                                 ('/attitude', 'geometry_msgs/msg/Vector3Stamped'))}
    cov = (0.0,) * 9
    names = ('motor_left', 'motor_right', 'servo_left', 'servo_right')
    for k, t in enumerate(recording.t):
        ns = int(round(t * 1e9))
        writer.write(topics['/imu/data_raw'], ns, cdr.encode_imu(
            ns, 'imu_link', (0.0, 0.0, 0.0, 1.0), (-1.0,) + cov[1:],
            tuple(recording.gyro[k]), cov, tuple(recording.accel[k]), cov))
        if attitude:
            writer.write(topics['/attitude'], ns, cdr.encode_vector3_stamped(
                ns, 'base_link', *recording.attitude[k]))
        if commands and k + 1 < len(recording.t):
            writer.write(topics['/actuators/command'], ns, cdr.encode_joint_state(
                ns, '', names, effort=tuple(recording.command[k + 1])))
    writer.close()
    return path
