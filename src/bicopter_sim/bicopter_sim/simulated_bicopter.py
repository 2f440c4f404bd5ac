"""Plant + MPU6050 in one process, one call per IMU period: for offline tools, in-process tests
and the virtual flight board (which runs MultiWii's loop on it at 357 Hz).

Same cores as the ``plant`` and ``imu`` nodes, same order of operations: one :meth:`step` is N
physics substeps of ``imu_period/N`` with the command held, every substep's true specific force
and rate fed to the MPU6050, and the chip read at the end of the period. The sample for step k is
stamped k·imu_period, as in lockstep. One :meth:`SimulatedBicopter.step` is one call of the
compiled :func:`~bicopter_sim.period_kernel.period` on the plant's and the chip's state arrays.
"""

from typing import NamedTuple

import numpy as np

from bicopter_common.rotations import quat_to_rpy

from . import period_kernel
from .actuators import as_floats
from .layout import X_PWM
from .mpu6050 import Mpu6050, Mpu6050Config
from .plant import Plant, pack_state, unpack_state
from .vehicle import load_profile
from .wind import Wind


class Sample(NamedTuple):
    """One IMU period's outcome. SI units; frames as named.

    time: sample time (s). acc, gyro: MPU6050 reading in imu_link (m/s², rad/s). quaternion: true
    attitude [w, x, y, z] base_link→world. omega: true body rates (rad/s). rpy: true ZYX roll,
    pitch, yaw (rad, FLU). position, velocity: CoG, world (m, m/s). rotor_speed: (left, right)
    rad/s. tilt: (left, right) rad. specific_force: true, base_link (m/s²). state: the full
    :class:`~bicopter_sim.plant.PlantState`.
    """

    time: float
    acc: tuple
    gyro: tuple
    quaternion: tuple
    omega: tuple
    rpy: tuple
    position: tuple
    velocity: tuple
    rotor_speed: tuple
    tilt: tuple
    specific_force: tuple
    state: object


class SimulatedBicopter:
    """A bicopter with its MPU6050, stepped one IMU period at a time.

    profile: vehicle profile name (``config/vehicle_<name>.yaml``) or a
    :class:`~bicopter_sim.vehicle.VehicleParams`. mode: 'testbed' or 'flight'. wind_knots,
    wind_direction (rad, from-direction), turbulence ('dryden'/'none'), wind_start (s, the fan's
    switch-on time; still air before): the wind. seed: one seed
    for everything (plant turbulence and sensor get independent streams spawned from it).
    imu_period (s) and substeps (physics dt = imu_period/substeps). imu_config:
    :class:`~bicopter_sim.mpu6050.Mpu6050Config` (or a dict of its fields). initial: keyword
    arguments of :meth:`Plant.initial_state` (e.g. ``rpy=(0.1, 0, 0)``). wind: a
    :class:`~bicopter_sim.wind.Wind` instead of the wind arguments (intensity, the fan jet).
    """

    def __init__(self, profile='default', mode='testbed', wind_knots=0.0, wind_direction=0.0,
                 turbulence='dryden', seed=0, imu_period=0.0028, substeps=4, imu_config=None,
                 initial=None, wind_start=0.0, wind=None):
        params = load_profile(profile) if isinstance(profile, str) else profile
        if substeps < 1 or imu_period <= 0:
            raise ValueError('need substeps ≥ 1 and imu_period > 0')
        plant_seq, imu_seq = np.random.SeedSequence(seed).spawn(2)
        if wind is None:
            wind = Wind(speed_knots=wind_knots, direction=wind_direction,
                        turbulence=turbulence, onset=wind_start)
        self.plant = Plant(params, mode=mode, wind=wind, rng=np.random.default_rng(plant_seq))
        if isinstance(imu_config, dict):
            imu_config = Mpu6050Config(**imu_config)
        self.imu = Mpu6050(imu_config or Mpu6050Config(), np.random.default_rng(imu_seq))
        self.params = params
        self.imu_period = float(imu_period)
        self.substeps = int(substeps)
        self.dt = self.imu_period / self.substeps
        self.x = pack_state(self.plant.initial_state(**(initial or {})))
        self.k = 0
        self._truth = np.empty(6)
        self._reading = np.empty(6)
        f, w = self.plant.ideal_imu(self.state)
        self.imu.update(f, w, self.dt)

    @property
    def state(self):
        """The plant's :class:`~bicopter_sim.plant.PlantState` (assignable, e.g.
        ``sim.state = sim.state._replace(...)``); ``x`` is its array."""
        return unpack_state(self.x)

    @state.setter
    def state(self, value):
        pack_state(value, self.x)

    @property
    def time(self):
        """Simulated time (s) of the last sample."""
        return self.k * self.imu_period

    @property
    def input_counts(self):
        """Bad-command counters (``nonfinite``, ``clamped``) of the plant."""
        return self.plant.counts

    def hover_pwm(self):
        """ESC pulse (µs) holding m·g in steady state."""
        return self.params.hover_pwm()

    def step(self, pwm):
        """Run one IMU period under ``pwm`` = (motor_left, motor_right, servo_left, servo_right)
        in µs and return the :class:`Sample` at its end. Bad values are held or clamped and
        counted once in :attr:`input_counts`."""
        plant, imu = self.plant, self.imu
        c = as_floats(pwm)
        pbuf, pi = plant.noise_for(self.substeps)
        ibuf, ii = imu.noise.reserve(6 * self.substeps + 6)
        pi, ii, bad, clamped = period_kernel.period(
            self.x, plant.p, imu.s, imu.q, c[0], c[1], c[2], c[3], self.dt, self.substeps, pbuf,
            pi, ibuf, ii, self._truth, self._reading)
        if plant.noise is not None:
            plant.noise.advance(pi)
        imu.noise.advance(ii)
        if bad or clamped:
            plant.counts.add(bad, clamped)
        self.k += 1
        s = self.state
        r = self._reading.tolist()
        t = self._truth.tolist()
        return Sample(self.k * self.imu_period, tuple(r[:3]), tuple(r[3:]), s.quaternion,
                      s.omega, quat_to_rpy(*s.quaternion), s.position, s.velocity,
                      s.rotor_speed, s.tilt, tuple(t[:3]), s)

    def run(self, pwm, steps):
        """``steps`` periods under a constant command; the list of samples."""
        return [self.step(pwm) for _ in range(steps)]

    @property
    def applied_pwm(self):
        """The last applied command (µs, CHANNELS order)."""
        return tuple(self.x[X_PWM:X_PWM + 4].tolist())
