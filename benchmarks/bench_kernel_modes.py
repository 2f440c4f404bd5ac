"""The work per message of each loop node's core, as Python and as machine code: what decides
each node's kernel mode (bicopter_common.jit, <package>/executables.py).

    .venv/bin/python benchmarks/bench_kernel_modes.py

Runs itself twice, as machine code (``eager``) and with ``NUMBA_DISABLE_JIT=1`` (the Python the
nodes in ``interpreted`` mode run), and prints µs per message of: the plant's period (N = 4
substeps and the ideal IMU sample of each), the IMU's period (4 updates, one read), one
estimator sample (quaternion filter), one PID update (MultiWii form) and one mix. CPU time of
this process (``time.process_time``), so a busy machine inflates it less than wall time would.
"""

import json
import os
import subprocess
import sys
import time

CASES = ('plant period', 'imu period', 'estimator sample', 'pid update', 'mix')


def _cost(fn, n):
    fn()  # a first call: compiles or loads the kernel outside the timing
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n * 1e6


def measure():
    """{case: µs per message} in this process's mode."""
    import numpy as np

    from bicopter_common.physics import GRAVITY, PAPER_GRAVITY
    from bicopter_control.mixer import MixerConfig, mix
    from bicopter_control.pid import MultiWiiSI
    from bicopter_estimation.estimator import AttitudeEstimator
    from bicopter_sim.mpu6050 import Mpu6050, Mpu6050Config
    from bicopter_sim.plant import Plant
    from bicopter_sim.vehicle import load_profile

    plant = Plant(load_profile('default'), 'testbed', None, np.random.default_rng(0))
    state = [plant.initial_state()]

    def period():
        for _ in range(4):
            state[0] = plant.step(state[0], state[0].pwm, 0.0007)
            plant.ideal_imu(state[0])

    chip = Mpu6050(Mpu6050Config(), np.random.default_rng(0))

    def imu():
        for _ in range(4):
            chip.update((0.0, 0.0, PAPER_GRAVITY), (0.01, 0.0, 0.0), 0.0007)
        chip.read()

    est, k = AttitudeEstimator(None), [0]

    def sample():
        k[0] += 1
        est.process(k[0] * 2_800_000, (0.01, 0.0, 0.0), (0.0, 0.0, GRAVITY))

    pid, config = MultiWiiSI('roll'), MixerConfig()
    runs = {'plant period': (period, 100), 'imu period': (imu, 300),
            'estimator sample': (sample, 2000), 'pid update': (lambda: pid.update(
                0.01, 0.0, 0.1, 1500.0), 5000),
            'mix': (lambda: mix(config, 1500, 10.0, 5.0, 1.0, True), 5000)}
    return {case: _cost(*runs[case]) for case in CASES}


def main():
    if len(sys.argv) > 1 and sys.argv[1] == '--measure':
        print(json.dumps(measure()))
        return
    got = {}
    for label, extra in (('machine code', {}), ('Python', {'NUMBA_DISABLE_JIT': '1'})):
        out = subprocess.run([sys.executable, __file__, '--measure'], capture_output=True,
                             text=True, check=True, env={**os.environ, **extra}).stdout
        got[label] = json.loads(out)
    print(f'µs of CPU per message (load {os.getloadavg()[0]:.1f})')
    print(f'{"":18s} {"machine code":>13s} {"Python":>9s}')
    for case in CASES:
        print(f'{case:18s} {got["machine code"][case]:13.1f} {got["Python"][case]:9.1f}')


if __name__ == '__main__':
    main()
