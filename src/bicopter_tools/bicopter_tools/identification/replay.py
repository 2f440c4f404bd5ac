"""The recorded commands replayed through the compiled plant and MPU6050, for many candidate
vehicles in one call: the model side of ``bicopter identify``.

A recording is cut into segments (multiple shooting): at the start of each segment the rigid
body's attitude and body rates are set to what was measured there (the attitude estimate and the
gyro, smoothed), then the plant runs open loop under the recorded commands until the next
segment. The actuators (rotor speeds, tilts) are never reset: they follow the commands alone,
so they run on from the start of the recording. Each period is the plant's and the MPU6050's
own kernel (``bicopter_sim.period_kernel.period``): nothing of the model is copied here.
The sensor runs without noise or bias (the measured bias is removed from the data instead).

:func:`replay` is the kernel (vehicle after vehicle, period after period); :class:`Replay` builds
its arrays for a :class:`~.recording.Recording` and a list of
:class:`~bicopter_sim.vehicle.VehicleParams`.
"""

import math

import numpy as np

from bicopter_common.jit import kernel
from bicopter_common.rotations import quat_from_rpy, rotate_t
from bicopter_sim.layout import Q_MOUNT, S_FILTER, X_OMEGA, X_QUAT
from bicopter_sim.period_kernel import period

MAX_PHYSICS_DT = 0.001  # s: the plant node's bound on imu_period / substeps


@kernel
def reset_body(x, s, q, qw, qx, qy, qz, wx, wy, wz):
    """Set the plant's attitude and body rates (rad/s, base_link) in ``x`` and the MPU6050's
    gyro filter in ``s`` to them (imu_link), as if the chip had long seen those rates."""
    x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3] = qw, qx, qy, qz
    x[X_OMEGA], x[X_OMEGA + 1], x[X_OMEGA + 2] = wx, wy, wz
    m = (q[Q_MOUNT], q[Q_MOUNT + 1], q[Q_MOUNT + 2], q[Q_MOUNT + 3], q[Q_MOUNT + 4],
         q[Q_MOUNT + 5], q[Q_MOUNT + 6], q[Q_MOUNT + 7], q[Q_MOUNT + 8])
    g0, g1, g2 = rotate_t(m, wx, wy, wz)
    j = S_FILTER + 6
    s[j], s[j + 1], s[j + 2], s[j + 3], s[j + 4], s[j + 5] = g0, g0, g1, g1, g2, g2


@kernel
def replay(X, P, S, Q, cmd, dts, subs, starts, quat, rate, PN, PI, scratch, truth, reading,
           out):
    """Replay ``cmd`` (N, 4) µs on every vehicle v: states X (V, NX), S (V, NS), parameters
    P (V, NP), Q (V, NQ); period k lasts ``dts[k]`` s in ``subs[k]`` substeps; where
    ``starts[k]`` ≠ 0 the body is first reset to ``quat[k]`` (w, x, y, z) and ``rate[k]`` (rad/s)
    (:func:`reset_body`). Turbulent wind reads normals from the rows PN (V, W) at PI (V,); the
    sensor's noise slots read ``scratch`` (zeros). ``out`` (V, N, 3) gets the gyro reading
    (imu_link, rad/s) at the end of each period; sample 0 is the initial state, before any
    period (its row is left as it is). ``truth``, ``reading`` (6,) are scratch."""
    for v in range(X.shape[0]):
        x, p, s, q = X[v], P[v], S[v], Q[v]
        pi = PI[v]
        for k in range(1, cmd.shape[0]):
            if starts[k] != 0.0:
                reset_body(x, s, q, quat[k, 0], quat[k, 1], quat[k, 2], quat[k, 3], rate[k, 0],
                           rate[k, 1], rate[k, 2])
            n = int(subs[k])
            pi, _, _, _ = period(x, p, s, q, cmd[k, 0], cmd[k, 1], cmd[k, 2], cmd[k, 3],
                                 dts[k] / n, n, PN[v], pi, scratch, 0, truth, reading)
            out[v, k, 0] = reading[3]
            out[v, k, 1] = reading[4]
            out[v, k, 2] = reading[5]
        PI[v] = pi


def substeps_for(dt):
    """Physics substeps of a period of ``dt`` s: the fewest that keep a substep ≤ 1 ms, at least
    4 (the plant node's default at 2.8 ms)."""
    return max(4, math.ceil(dt / MAX_PHYSICS_DT - 1e-9))


class Replay:
    """The arrays of :func:`replay` for one recording and its segments.

    ``recording``: :class:`~.recording.Recording`; ``starts``: sample indices where a segment
    starts; ``imu_config``: the :class:`~bicopter_sim.mpu6050.Mpu6050Config` of the chip
    (mounting and DLPF matter here; its noise, bias and quantisation are switched off);
    ``attitude`` (N, 4) quaternions and ``rates`` (N, 3) body rates (rad/s, base_link) at each
    sample: a segment starting with period k starts from sample k − 1's.
    """

    def __init__(self, recording, starts, imu_config, attitude, rates):
        from dataclasses import replace
        r = recording
        self.recording = r
        self.cmd = np.ascontiguousarray(r.command, dtype=float)
        self.dts = np.ascontiguousarray(r.intervals, dtype=float)
        self.subs = np.array([substeps_for(dt) for dt in self.dts], dtype=float)
        n = len(self.cmd)
        self.starts = np.zeros(n)
        self.starts[np.asarray(starts, dtype=int)] = 1.0
        # period k starts at sample k − 1: its reset takes that sample's state
        self.quat = np.ascontiguousarray(np.roll(attitude, 1, axis=0), dtype=float)
        self.rate = np.ascontiguousarray(np.roll(rates, 1, axis=0), dtype=float)
        self.imu_config = replace(imu_config, gyro_noise_density=0.0, accel_noise_density=0.0,
                                  gyro_bias_sigma=0.0, accel_bias_sigma=0.0, gyro_bias_walk=0.0,
                                  accel_bias_walk=0.0, quantize=False)
        self._scratch = np.zeros(6 * int(self.subs.max()) + 6)

    def arrays(self, vehicles, wind=None, seeds=None):
        """(X, P, S, Q, PN, PI) of ``vehicles`` (VehicleParams) in ``wind``
        (:class:`~bicopter_sim.wind.Wind`, still air if None); ``seeds``: one per vehicle for a
        turbulent wind."""
        from bicopter_sim.layout import NS, S_COEF_DT
        from bicopter_sim.mpu6050 import sensor_params
        from bicopter_sim.plant import Plant, pack_state, wind_normals
        xs, ps, rows = [], [], []
        turbulent = wind is not None and wind.turbulent
        for i, vp in enumerate(vehicles):
            rng = np.random.default_rng(seeds[i] if seeds is not None else 0)
            plant = Plant(vp, 'testbed', wind, rng if turbulent else None)
            xs.append(pack_state(plant.initial_state()))
            ps.append(plant.p)
            width = max(1, int(wind_normals(plant.p) * self.subs.sum()))
            rows.append(rng.standard_normal(width) if turbulent else np.zeros(width))
        V = len(vehicles)
        S = np.zeros((V, NS))
        S[:, S_COEF_DT] = np.nan
        Q = np.tile(sensor_params(self.imu_config), (V, 1))
        return (np.stack(xs), np.stack(ps), S, Q, np.stack(rows), np.zeros(V, dtype=np.int64))

    def run(self, vehicles, wind=None, seeds=None):
        """The gyro readings (V, N, 3) (imu_link, rad/s) of every vehicle under the recorded
        commands."""
        X, P, S, Q, PN, PI = self.arrays(vehicles, wind, seeds)
        out = np.zeros((len(vehicles), len(self.cmd), 3))
        replay(X, P, S, Q, self.cmd, self.dts, self.subs, self.starts, self.quat, self.rate, PN,
               PI, self._scratch, np.zeros(6), np.zeros(6), out)
        return out


def quaternions_from_rpy(rpy):
    """(n, 4) unit quaternions [w, x, y, z] of (n, 3) ZYX roll, pitch, yaw (rad)."""
    return np.array([quat_from_rpy(*(float(v) for v in row)) for row in rpy])
