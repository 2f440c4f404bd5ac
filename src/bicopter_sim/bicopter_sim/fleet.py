"""Many simulated bicopters (plant + MPU6050) stepped together by one compiled call.

Each vehicle keeps its own parameters (vehicle, wind, sensor) and its own random streams, so
vehicle v of a :class:`Fleet` gives exactly the samples of the :class:`~bicopter_sim.
simulated_bicopter.SimulatedBicopter` it was made from: seeds, winds and perturbed parameters
are just rows of the arrays. The vehicle loop runs inside :mod:`.period_kernel`.
"""

from typing import NamedTuple

import numpy as np

from . import period_kernel
from .layout import X_OMEGA, X_QUAT
from .plant import wind_normals

NOISE_PERIODS = 256  # periods of random numbers drawn per refill


class NoiseRows:
    """Standard normals for V vehicles as a (V, W) array with a read index per row.

    ``streams``: one :class:`~bicopter_sim.noise.NormalStream` per vehicle (None for a vehicle
    that draws none); their unread values come first, then fresh draws from their generators,
    so each row continues its stream exactly.
    """

    def __init__(self, streams, block):
        self.streams = list(streams)
        self.block = int(block)
        rows = [s.unread() if s is not None else np.empty(0) for s in self.streams]
        self._fill(rows)

    def _fill(self, rows):
        width = max([len(r) for r in rows] + [1])
        self.buffer = np.zeros((len(rows), width))
        for v, r in enumerate(rows):
            self.buffer[v, :len(r)] = r
        self.length = np.array([len(r) for r in rows], dtype=np.int64)
        self.index = np.zeros(len(rows), dtype=np.int64)

    def reserve(self, n):
        """Make sure every row with a stream has at least ``n`` unread values."""
        left = self.length - self.index
        if all(s is None or left[v] >= n for v, s in enumerate(self.streams)):
            return
        rows = []
        for v, s in enumerate(self.streams):
            row = self.buffer[v, self.index[v]:self.length[v]]
            if s is not None and len(row) < n:
                row = np.concatenate((row, s.rng.standard_normal(max(self.block, n - len(row)))))
            rows.append(row)
        self._fill(rows)


class FleetSample(NamedTuple):
    """One period's outcome for every vehicle (arrays with a leading vehicle axis V).

    time (s); acc, gyro (V, 3): MPU6050 readings, imu_link (m/s², rad/s); quaternion (V, 4):
    true attitude base_link→world; omega (V, 3): true body rates (rad/s); specific_force (V, 3):
    true, base_link (m/s²).
    """

    time: float
    acc: np.ndarray
    gyro: np.ndarray
    quaternion: np.ndarray
    omega: np.ndarray
    specific_force: np.ndarray


class Fleet:
    """V bicopters with their MPU6050s, stepped one IMU period at a time in one call.

    ``sims``: :class:`~bicopter_sim.simulated_bicopter.SimulatedBicopter` objects with the same
    ``imu_period`` and ``substeps``; the fleet takes over their states and random streams (do not
    step them afterwards). ``counts`` (V, 2): bad command values per vehicle (nonfinite,
    clamped).
    """

    def __init__(self, sims):
        sims = list(sims)
        if not sims:
            raise ValueError('a fleet needs at least one vehicle')
        first = sims[0]
        if any(s.imu_period != first.imu_period or s.substeps != first.substeps for s in sims):
            raise ValueError('all vehicles of a fleet need the same imu_period and substeps')
        self.imu_period, self.substeps, self.dt = first.imu_period, first.substeps, first.dt
        self.X = np.stack([s.x for s in sims])
        self.P = np.stack([s.plant.p for s in sims])
        self.S = np.stack([s.imu.s for s in sims])
        self.Q = np.stack([s.imu.q for s in sims])
        n = self.substeps
        # normals per physics step: the most any vehicle reads (3 Dryden, 5 with the fan jet)
        self._per_step = max([wind_normals(s.plant.p) for s in sims] + [3])
        self._plant_noise = NoiseRows([s.plant.noise for s in sims],
                                      self._per_step * n * NOISE_PERIODS)
        self._imu_noise = NoiseRows([s.imu.noise for s in sims], (6 * n + 6) * NOISE_PERIODS)
        self.counts = np.zeros((len(sims), 2), dtype=np.int64)
        self.k = first.k
        self._truth = np.zeros((len(sims), 6))
        self._reading = np.zeros((len(sims), 6))

    def __len__(self):
        return self.X.shape[0]

    @property
    def time(self):
        """Simulated time (s) of the last sample."""
        return self.k * self.imu_period

    def reserve(self, periods):
        """Make sure every vehicle has the random numbers of ``periods`` more periods drawn."""
        n = self.substeps
        self._plant_noise.reserve(self._per_step * n * periods)
        self._imu_noise.reserve((6 * n + 6) * periods)

    def step(self, pwm):
        """One period for every vehicle under ``pwm`` (V, 4) µs (or one 4-vector for all);
        the :class:`FleetSample` at its end."""
        cmd = np.broadcast_to(np.asarray(pwm, dtype=float), (len(self), 4))
        self.reserve(1)
        pn, sn = self._plant_noise, self._imu_noise
        period_kernel.fleet_period(self.X, self.P, self.S, self.Q, np.ascontiguousarray(cmd),
                                   self.dt, self.substeps, pn.buffer, pn.index, sn.buffer,
                                   sn.index, self._truth, self._reading, self.counts)
        self.k += 1
        return FleetSample(self.time, self._reading[:, :3].copy(), self._reading[:, 3:].copy(),
                           self.X[:, X_QUAT:X_QUAT + 4].copy(),
                           self.X[:, X_OMEGA:X_OMEGA + 3].copy(), self._truth[:, :3].copy())

    def run(self, pwm, periods):
        """``periods`` periods under constant commands ``pwm`` (V, 4) µs (or one 4-vector);
        returns (readings (V, periods, 6): accel and gyro, imu_link; attitude (V, periods, 4):
        the true quaternion at the end of each period)."""
        cmd = np.ascontiguousarray(np.broadcast_to(np.asarray(pwm, dtype=float), (len(self), 4)))
        readings = np.zeros((len(self), periods, 6))
        attitude = np.zeros((len(self), periods, 4))
        self.reserve(periods)
        pn, sn = self._plant_noise, self._imu_noise
        period_kernel.fleet_run(self.X, self.P, self.S, self.Q, cmd, self.dt, self.substeps,
                                periods, pn.buffer, pn.index, sn.buffer, sn.index, readings,
                                attitude, self.counts, self._truth[0])
        self.k += periods
        return readings, attitude
