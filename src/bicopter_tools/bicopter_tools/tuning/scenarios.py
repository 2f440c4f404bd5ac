"""Scenarios: one closed-loop run of the simulated test bed or flight, fully determined.

A :class:`Scenario` names everything a run depends on — profile, mode, wind, seed, timing and
the vehicle and sensor perturbations — so a run is a pure function of (gain set, scenario) and
gives the same numbers in any process, on a local pool or on a Ray cluster.
"""

from dataclasses import dataclass, fields, replace

import numpy as np

#: Vehicle fields a sweep may scale (relative), with what they mean.
VEHICLE_SCALES = {
    'mass': 'mass (kg)',
    'inertia': 'the mass distribution: its second moments Σm·x², Σm·y², Σm·z² about the CoG '
               '(Ixx = Sy + Sz, …) each scaled by its own factor, so the inertia stays physical',
    'arm_length': 'arm length L (m)',
    'rotor_time_constant': 'motor + ESC lag (s)',
    'servo_rate_max': 'servo rate limit (rad/s)',
}
#: Vehicle fields a sweep sets (absolute).
VEHICLE_VALUES = {'servo_deadband_us': 'servo dead band (µs)'}
#: MPU6050 fields a sweep may scale (relative).
IMU_SCALES = {
    'gyro_bias_sigma': 'gyro turn-on bias (rad/s, 1σ)',
    'accel_bias_sigma': 'accelerometer turn-on bias (m/s², 1σ)',
    'gyro_noise_density': 'gyro noise density',
    'accel_noise_density': 'accelerometer noise density',
}


@dataclass(frozen=True)
class Scenario:
    """One run. Times in s of sim time; ``wind_knots`` the fan's mean speed, switched on at
    ``wind_start``; ``measure_from`` the start of the RMSE window (to ``duration``); ``throttle``
    µs (constant, test bed); ``altitude`` m (flight: ``bicopter_control.altitude.AltitudeHold`` on
    the true height sets the throttle, as the flight profile does); ``arm_after`` s (the mixer
    arms then); ``estimator``: 'node' (the attitude_estimator node's core with its defaults) or
    'truth'.

    ``vehicle``: ((field, factor or value), …) applied to the profile (:data:`VEHICLE_SCALES`
    are factors, ``inertia`` takes three, :data:`VEHICLE_VALUES` are values); ``imu``:
    ((field, factor), …) for the MPU6050 (:data:`IMU_SCALES`). ``tag``: a free label.
    """

    wind_knots: float = 8.0
    seed: int = 1
    duration: float = 14.0
    wind_start: float = 4.0
    measure_from: float = 4.0
    profile: str = 'default'
    mode: str = 'testbed'
    throttle: float = 1650.0
    altitude: float = 1.0
    arm_after: float = 2.5
    estimator: str = 'node'
    vehicle: tuple = ()
    imu: tuple = ()
    tag: str = ''

    def __post_init__(self):
        if self.estimator not in ('node', 'truth'):
            raise ValueError(f"estimator must be 'node' or 'truth', got {self.estimator!r}")
        if not 0 <= self.measure_from < self.duration:
            raise ValueError('need 0 ≤ measure_from < duration')
        for name, _ in self.vehicle:
            if name not in VEHICLE_SCALES and name not in VEHICLE_VALUES:
                raise ValueError(f'unknown vehicle perturbation {name!r}')
        for name, _ in self.imu:
            if name not in IMU_SCALES:
                raise ValueError(f'unknown sensor perturbation {name!r}')

    def vehicle_params(self, base=None):
        """The perturbed :class:`~bicopter_sim.vehicle.VehicleParams` (``base``: the profile's,
        loaded if None). Raises ValueError if the result is not physical."""
        from bicopter_sim.vehicle import check_params, load_profile
        p = base if base is not None else load_profile(self.profile)
        changes = {}
        for name, value in self.vehicle:
            if name == 'inertia':
                changes[name] = scaled_inertia(p.inertia, value)
            elif name in VEHICLE_SCALES:
                changes[name] = getattr(p, name) * value
            else:
                changes[name] = float(value)
        p = replace(p, **changes)
        reason = check_params(p)
        if reason:
            raise ValueError(f'perturbed vehicle is not physical: {reason}')
        return p

    def imu_config(self):
        """The perturbed MPU6050 configuration as a dict of fields."""
        from bicopter_sim.mpu6050 import Mpu6050Config
        base = Mpu6050Config()
        return {name: getattr(base, name) * factor for name, factor in self.imu}

    def perturbation_columns(self):
        """``{column: value}`` of the perturbations, flat (inertia per axis), for tables."""
        out = {}
        for name, value in self.vehicle:
            if name == 'inertia':
                out.update({f'second_moment_{a}': v for a, v in zip('xyz', value)})
            else:
                out[name] = value
        out.update(dict(self.imu))
        return out


def scaled_inertia(inertia, factors):
    """(Ixx, Iyy, Izz) after scaling the second moments S = (Σm·x², Σm·y², Σm·z²) by
    ``factors``: Ixx = Sy + Sz, Iyy = Sx + Sz, Izz = Sx + Sy, so any positive factors give a
    physical body (triangle inequality)."""
    ixx, iyy, izz = inertia
    s = (max(0.0, (iyy + izz - ixx) / 2), max(0.0, (ixx + izz - iyy) / 2),
         max(0.0, (ixx + iyy - izz) / 2))
    sx, sy, sz = (v * f for v, f in zip(s, factors))
    return (sy + sz, sx + sz, sx + sy)


def paper_winds(seeds=(1, 2), winds=(8.0, 9.0, 10.0), **kw):
    """The scenarios of the robust objective: every wind × every seed."""
    return [Scenario(wind_knots=w, seed=s, **kw) for w in winds for s in seeds]


@dataclass(frozen=True)
class Spread:
    """How far a sweep perturbs: relative half-widths of uniform factors 1 ± x, the dead band
    range (µs), the wind range (kn). Zero leaves a quantity at its nominal value."""

    mass: float = 0.10
    inertia: float = 0.20
    arm_length: float = 0.05
    rotor_time_constant: float = 0.30
    servo_rate_max: float = 0.30
    servo_deadband_us: tuple = (0.0, 10.0)
    gyro_bias_sigma: float = 0.5
    accel_bias_sigma: float = 0.5
    gyro_noise_density: float = 0.5
    accel_noise_density: float = 0.5
    wind_knots: tuple = (8.0, 10.0)

    @classmethod
    def parse(cls, items):
        """From ``['mass=0.2', 'servo_deadband_us=0:8', …]`` (ranges with a colon)."""
        kw = {}
        names = {f.name: f for f in fields(cls)}
        for item in items:
            key, sep, text = item.partition('=')
            if not sep or key not in names:
                raise ValueError(f'--spread {item!r}: expected NAME=VALUE with NAME one of '
                                 f'{", ".join(names)}')
            try:
                if isinstance(names[key].default, tuple):
                    lo, _, hi = text.partition(':')
                    kw[key] = (float(lo), float(hi or lo))
                else:
                    kw[key] = float(text)
            except ValueError:
                raise ValueError(f'--spread {item!r}: not a number') from None
        return cls(**kw)


def sample_scenarios(n, spread, seed=0, **kw):
    """``n`` Monte-Carlo scenarios: wind uniform in ``spread.wind_knots``, a fresh simulator
    seed each, vehicle and sensor factors uniform in 1 ± spread. Run i depends only on (seed, i),
    so a larger sweep extends a smaller one."""
    out = []
    for i in range(n):
        rng = np.random.default_rng([int(seed), i])

        def factor(x):
            return float(1.0 + rng.uniform(-x, x)) if x > 0 else 1.0

        wind = float(rng.uniform(*spread.wind_knots))
        sim_seed = int(rng.integers(0, 2 ** 31 - 1))
        vehicle = [('mass', factor(spread.mass)),
                   ('inertia', tuple(factor(spread.inertia) for _ in range(3))),
                   ('arm_length', factor(spread.arm_length)),
                   ('rotor_time_constant', factor(spread.rotor_time_constant)),
                   ('servo_rate_max', factor(spread.servo_rate_max)),
                   ('servo_deadband_us', float(rng.uniform(*spread.servo_deadband_us)))]
        imu = [(name, factor(getattr(spread, name))) for name in IMU_SCALES]
        out.append(Scenario(wind_knots=round(wind, 6), seed=sim_seed, vehicle=tuple(vehicle),
                            imu=tuple(imu), tag=f'run {i}', **kw))
    return out
