"""One IMU period of plant + MPU6050, compiled, for one vehicle or a batch of vehicles.

A period is N physics substeps of ``dt`` under one sanitised command, each substep's true
specific force and rate fed to the MPU6050, and the chip read at the end — the order of the
``plant`` and ``imu`` nodes in lockstep. :class:`~bicopter_sim.simulated_bicopter.
SimulatedBicopter` calls :func:`period`; :class:`~bicopter_sim.fleet.Fleet` calls
:func:`fleet_period` and :func:`fleet_run` on arrays with a leading vehicle axis.
"""

from bicopter_common.jit import kernel

from .layout import X_QUAT, X_TILT
from .mpu6050_kernel import read, update
from .plant_kernel import (advance, body, ideal_imu_given, rig_of, sanitize, step_coefficients,
                           tilt_trig)


@kernel
def period(x, p, s, q, c0, c1, c2, c3, dt, substeps, pnoise, pi, inoise, ii, truth, reading):
    """Run one period in place on the plant state ``x`` and sensor state ``s`` under the command
    (c0..c3) µs (bad values held or clamped once). ``truth`` (6) gets the last substep's true
    specific force and rates (base_link), ``reading`` (6) the chip's accel and gyro (imu_link).
    Returns (plant noise index, sensor noise index, nonfinite count, clamped count)."""
    m0, m1, s0, s1, bad, clamped = sanitize(p, x, c0, c1, c2, c3)
    f0 = f1 = f2 = w0 = w1 = w2 = 0.0
    # what one substep knows of the next one's start state: its tilts' sines and its rig torques
    trig = tilt_trig(x[X_TILT], x[X_TILT + 1])
    rig = rig_of(p, body(x))
    coefficients = step_coefficients(p, dt)
    for _ in range(substeps):
        pi, inp, trig = advance(x, p, m0, m1, s0, s1, dt, coefficients, pnoise, pi, x, trig, rig)
        rig = rig_of(p, body(x))
        f0, f1, f2, w0, w1, w2 = ideal_imu_given(x, p, inp, rig)
        ii = update(s, q, f0, f1, f2, w0, w1, w2, dt, inoise, ii)
    ii = read(s, q, inoise, ii, reading)
    truth[0], truth[1], truth[2], truth[3], truth[4], truth[5] = f0, f1, f2, w0, w1, w2
    return pi, ii, bad, clamped


@kernel
def fleet_period(X, P, S, Q, cmd, dt, substeps, PN, PI, SN, SI, truth, reading, counts):
    """:func:`period` for every vehicle v of a batch: states X (V, NX), S (V, NS), parameters
    P (V, NP), Q (V, NQ), commands ``cmd`` (V, 4) µs, noise rows PN/SN with read indices PI/SI
    (V,), outputs ``truth``/``reading`` (V, 6) and bad-command ``counts`` (V, 2) accumulated."""
    for v in range(X.shape[0]):
        pi, si, bad, clamped = period(X[v], P[v], S[v], Q[v], cmd[v, 0], cmd[v, 1], cmd[v, 2],
                                      cmd[v, 3], dt, substeps, PN[v], PI[v], SN[v], SI[v],
                                      truth[v], reading[v])
        PI[v] = pi
        SI[v] = si
        counts[v, 0] += bad
        counts[v, 1] += clamped


@kernel
def fleet_run(X, P, S, Q, cmd, dt, substeps, periods, PN, PI, SN, SI, readings, attitude,
              counts, truth):
    """``periods`` periods of every vehicle under the constant commands ``cmd`` (V, 4):
    ``readings`` (V, periods, 6) gets each period's MPU6050 reading, ``attitude`` (V, periods, 4)
    the true quaternion at its end; ``truth`` (6,) is scratch. Vehicle-major: each vehicle runs
    all its periods in turn."""
    for v in range(X.shape[0]):
        x, p, s, q = X[v], P[v], S[v], Q[v]
        pi, si = PI[v], SI[v]
        for k in range(periods):
            pi, si, bad, clamped = period(x, p, s, q, cmd[v, 0], cmd[v, 1], cmd[v, 2],
                                          cmd[v, 3], dt, substeps, PN[v], pi, SN[v], si, truth,
                                          readings[v, k])
            for j in range(4):
                attitude[v, k, j] = x[X_QUAT + j]
            counts[v, 0] += bad
            counts[v, 1] += clamped
        PI[v] = pi
        SI[v] = si
