"""The attitude loop in one process, one IMU period per step, on the real cores.

For tuning, the sign-chain test and quick RMSE numbers without a ROS graph: the simulator's
:class:`~bicopter_sim.simulated_bicopter.SimulatedBicopter` (plant + MPU6050, compiled), an
attitude source (ground truth, a filter core, or the estimator node's core fed with the MPU6050
reading), the three PID cores, each stepped through the ``pid`` node's channel rules
(:mod:`bicopter_control.pid_channel`: clamps, dt from the sample stamps, integrators held below
the reset throttle), and the BI mixer core of ``bicopter_control``. The same order of operations
as the lockstep graph: the command computed from sample k is applied during step k+1. The plant
is compiled; the estimator, PIDs and mixer here are the Python cores.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from bicopter_common.rotations import quat_to_rpy
from bicopter_control.mixer import MixerConfig, mix
from bicopter_control.pid import PRESETS, MultiWiiSI, TextbookGains, TextbookPid
from bicopter_control.pid_channel import STEP_OK, PidChannel

AXES = ('roll', 'pitch', 'yaw')


def make_pids(form='multiwii', gains=None, heading_hold=False):
    """``{axis: controller}``; ``gains`` = ``{axis: MultiWiiGains | TextbookGains}`` or a preset
    name ('testbed', 'flight') for the MultiWii form."""
    if form == 'multiwii':
        table = PRESETS[gains or 'testbed'] if gains is None or isinstance(gains, str) else gains
        return {a: MultiWiiSI(a, table[a], heading_hold=heading_hold and a == 'yaw')
                for a in AXES}
    return {a: TextbookPid(gains[a] if gains else TextbookGains(wrap=a == 'yaw')) for a in AXES}


@dataclass
class LoopRun:
    """Series (rad, µs) of a run, one row per IMU period."""

    time: np.ndarray
    truth: np.ndarray       # (n, 3) roll, pitch, yaw
    estimate: np.ndarray    # (n, 3)
    command: np.ndarray     # (n, 4) µs
    pid: np.ndarray         # (n, 3) µs
    saturated: np.ndarray = None  # (n, 2) bool: motor, servo clipped by the mixer
    info: dict = field(default_factory=dict)

    def rmse_deg(self, skip=2.0, which='estimate'):
        """RMSE (deg) of roll and pitch against a zero setpoint after ``skip`` s."""
        m = self.time >= skip
        x = (self.estimate if which == 'estimate' else self.truth)[m]
        return {ax: math.degrees(float(np.sqrt(np.mean(x[:, i] ** 2))))
                for i, ax in enumerate(('roll', 'pitch'))}


def truth_attitude(sample):
    """Attitude source: the simulator's true angles and rates."""
    return sample.rpy, sample.omega


class EstimatorAttitude:
    """Attitude source: a ``bicopter_estimation`` filter core on the MPU6050 reading.

    ``kind``: 'multiwii' (the board's gravity-vector filter) or 'complementary' (``eq2w17``–
    ``eq2w19``); ``kwargs`` go to the filter's constructor.
    """

    def __init__(self, dt, kind='multiwii', **kwargs):
        if kind == 'multiwii':
            from bicopter_estimation.multiwii import MultiWiiFilter as Filter
        else:
            from bicopter_estimation.complementary import ComplementaryFilter as Filter
        self._filter = Filter(**kwargs)
        self._dt = dt
        self._started = False

    def __call__(self, sample):
        (fx, fy, fz), (wx, wy, wz) = sample.acc, sample.gyro
        if not self._started:
            self._filter.start(fx, fy, fz)
            self._started = True
        self._filter.update(wx, wy, wz, fx, fy, fz, self._dt)
        return quat_to_rpy(*self._filter.quaternion), (wx, wy, wz)


class NodeEstimatorAttitude:
    """Attitude source: the ``attitude_estimator`` node's core (``bicopter_estimation.estimator.
    AttitudeEstimator``: input checks, start-up gyro calibration, the configured filter) on the
    MPU6050 reading, stamped like the lockstep graph. ``config``: its ``EstimatorConfig`` (the
    node's defaults if None).
    """

    def __init__(self, config=None):
        from bicopter_estimation.estimator import AttitudeEstimator
        self._core = AttitudeEstimator(config)

    def __call__(self, sample):
        _, est = self._core.process(round(sample.time * 1e9), sample.gyro, sample.acc)
        return quat_to_rpy(*est.quaternion), est.angular_velocity


def run(sim, pids, throttle, seconds, attitude=truth_attitude, mixer=None, setpoint=(0, 0, 0),
        arm_after=0.0, delay_steps=0, fault=None):
    """Close the loop for ``seconds`` of sim time and return a :class:`LoopRun`.

    ``delay_steps`` holds each command back that many extra IMU periods (transport latency of a
    real-time graph). ``fault(t, command) -> command`` replaces the command applied from time
    ``t`` (s) on, e.g. a held or a cut one (what a stall and a failsafe do; ``benchmarks/
    bench_failsafe.py``).

    ``sim``: a SimulatedBicopter; ``pids``: :func:`make_pids`; ``throttle`` µs (or a function of
    (time, sample) → µs, e.g. an altitude loop); ``attitude(sample) -> (rpy, rates)``. Each
    axis's TextbookPid or MultiWiiSI is stepped through a :class:`~bicopter_control.pid_channel.
    PidChannel` of the ``pid`` node's defaults, the samples stamped with their sim time; a
    sample the channel refuses (a non-finite attitude after a divergence) gives 0 µs. Any other
    controller (a stand-in, e.g. a zero baseline) is called as ``update(measured, setpoint,
    rate, throttle)``.
    """
    mixer = mixer or MixerConfig()
    n = int(round(seconds / sim.imu_period))
    rows = {k: [] for k in ('time', 'truth', 'estimate', 'command', 'pid', 'saturated')}
    channels = [PidChannel(pids[axis], axis == 'yaw', sim.imu_period)
                if isinstance(pids[axis], (TextbookPid, MultiWiiSI)) else None for axis in AXES]
    cmd = mix(mixer, mixer.min_command, 0, 0, 0, armed=False).as_tuple()
    queue = [cmd] * delay_steps
    for _ in range(n):
        queue.append(cmd)
        applied = queue.pop(0)
        if fault is not None:
            applied = fault(sim.time, applied)
        s = sim.step(applied)
        rpy, rates = attitude(s)
        thr = throttle(s.time, s) if callable(throttle) else throttle
        stamp = round(s.time * 1e9)
        out = {}
        for i, axis in enumerate(AXES):
            if channels[i] is None:
                out[axis] = pids[axis].update(rpy[i], setpoint[i], rates[i], thr).output
                continue
            status, _, _, result = channels[i].step(rpy[i], setpoint[i], rates[i], stamp, thr)
            out[axis] = result.output if status == STEP_OK else 0.0
        armed = s.time >= arm_after
        mixed = mix(mixer, thr, out['roll'], out['pitch'], out['yaw'], armed)
        cmd = mixed.as_tuple()
        rows['time'].append(s.time)
        rows['truth'].append(s.rpy)
        rows['estimate'].append(rpy)
        rows['command'].append(cmd)
        rows['pid'].append((out['roll'], out['pitch'], out['yaw']))
        rows['saturated'].append((mixed.motor_saturated, mixed.servo_saturated))
    saturated = np.asarray(rows.pop('saturated'), dtype=bool).reshape(-1, 2)
    return LoopRun(**{k: np.asarray(v, dtype=float) for k, v in rows.items()},
                   saturated=saturated)
