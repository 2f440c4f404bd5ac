"""Simulated bicopter recordings for bench_estimation.py (``bicopter_sim`` + ``bicopter_control``).

The loop is closed on the *true* attitude (MultiWii PIDs and BI mixer, the cores of
``bicopter_control``), so every estimator sees the same flight; the MPU6050 model's readings
(noise, bias, DLPF, quantisation at ±2000 °/s and ±8 g) are what the estimators get. Scenarios:

- ``testbed 10 kn``: the paper's test bed (rotation about the pivot) in a 10-knot Dryden wind;
- ``flight 5 kn``: free flight, an altitude hold on the true height (1 m), 5-knot wind.

Each run starts with the vehicle resting, disarmed, for ``rest`` s (3 s: the estimator node's
start-up calibration takes 2 s of it), then arms and flies; after arming it is 28 s (10 000
samples at 2.8 ms, the paper's run length). Errors count from 2 s after arming.
"""

import numpy as np

from estimation_data import ImuRecording

SCENARIOS = {
    'testbed 10 kn': dict(mode='testbed', wind_knots=10.0),
    'flight 5 kn': dict(mode='flight', wind_knots=5.0),
}


def simulate(name, seconds=28.0, seed=7, rest=3.0):
    """One scenario as an :class:`ImuRecording` (sensor = base_link, mounting zero)."""
    from bicopter_common.board_units import MAXTHROTTLE, MINTHROTTLE
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_tools.closed_loop import make_pids, run

    kw = SCENARIOS[name]
    hover = SimulatedBicopter('default', kw['mode'], seed=seed, turbulence='none').hover_pwm()
    sim = SimulatedBicopter('default', kw['mode'], wind_knots=kw['wind_knots'], seed=seed)
    samples = []

    def truth(sample):
        samples.append(sample)
        return sample.rpy, sample.omega

    if kw['mode'] == 'flight':
        def throttle(t, s):
            z, vz = s.position[2], s.velocity[2]
            return min(MAXTHROTTLE, max(MINTHROTTLE, hover + 150.0 * (1.0 - z) - 80.0 * vz))
    else:
        throttle = hover
    run(sim, make_pids('multiwii', 'testbed' if kw['mode'] == 'testbed' else 'flight'),
        throttle, rest + seconds, attitude=truth, arm_after=rest)
    t = np.array([s.time for s in samples])
    return ImuRecording(
        name=name, gyro=np.array([s.gyro for s in samples], dtype=float),
        acc=np.array([s.acc for s in samples], dtype=float),
        truth=np.array([s.quaternion for s in samples], dtype=float),
        mask=t >= rest + 2.0, dt=sim.imu_period, group='sim')
