"""A kernel gives the same numbers, bit for bit, as its Python source, machine code or not, and
when a node switches from one to the other in the middle of a run (``deferred`` mode,
:mod:`bicopter_common.jit`): nodes run ``pid`` and ``mixer`` as Python and the plant, the IMU and
the estimator as Python until their machine code is loaded, while tuning, the virtual board and
the benchmarks run the same kernels compiled; a lockstep run is reproducible only if neither
the mode nor the moment of the switch changes a bit."""

import json
import os
import subprocess
import sys

# the loop's cores through their Python faces, on inputs that reach their edges (saturation,
# integrator limits, a rejected accelerometer, a NaN command); prints every output as JSON
# (floats round-trip exactly). argv[1]: 'eager', 'interpreted', or 'switch' (deferred: the
# first half as Python, then the machine code loaded in the background, then the second half)
RUN = '''
import json, math, sys
from bicopter_common import jit
mode = sys.argv[1]
jit.set_mode('deferred' if mode == 'switch' else mode)
from bicopter_control.mixer import MixerConfig, mix, load_kernels as mixer_kernels
from bicopter_control.pid import MultiWiiSI, TextbookPid, load_kernels as pid_kernels
from bicopter_estimation.estimator import AttitudeEstimator, EstimatorConfig
from bicopter_estimation.estimator import load_kernels as estimator_kernels
from bicopter_sim.plant import load_kernels as plant_kernels
from bicopter_sim.simulated_bicopter import SimulatedBicopter
from bicopter_control.mixer import mix_kernel
from bicopter_control.pid import multiwii_si_update
from bicopter_sim.period_kernel import period as sim_kernel

N = 400
sim = SimulatedBicopter(wind_knots=9.0, seed=3, wind_start=0.1)
est = {m: AttitudeEstimator(EstimatorConfig(method=m))
       for m in ('quaternion', 'multiwii', 'complementary')}
pids = [MultiWiiSI('roll'), MultiWiiSI('yaw'), TextbookPid()]
mixer = MixerConfig()
hp = sim.hover_pwm()
out = []


def warm():
    plant_kernels(); estimator_kernels(); pid_kernels('multiwii'); pid_kernels('textbook')
    mixer_kernels()
    for m in est:
        estimator_kernels(EstimatorConfig(method=m))
    throwaway = SimulatedBicopter(seed=0)
    throwaway.step((hp, hp, 1500, 1500))


for k in range(N):
    if mode == 'switch' and k == N // 2:
        assert not any(k.uses_machine_code for k in jit._kernels)
        jit.load_in_background(warm).join()
        assert all(k.uses_machine_code for k in (sim_kernel, mix_kernel, multiwii_si_update))
    s = sim.step((hp + 60 * math.sin(k / 7), hp - 40, 1500 + 300 * math.sin(k / 5),
                  float('nan') if k == 30 else 1460))
    acc = tuple(a * (3.0 if 200 < k < 220 else 1.0) for a in s.acc)
    row = [list(s.acc), list(s.gyro), list(s.quaternion)]
    for e in est.values():
        status, r = e.process(k * 2_800_000, s.gyro, acc)
        row.append([status] + ([list(r.quaternion), list(r.orientation_covariance)]
                               if r is not None else []))
    angle = 0.6 * math.sin(k / 11)
    for p in pids[:2]:
        row.append(list(vars(p.update(angle, 0.0, s.gyro[0], 1000.0 + 3 * k)).values()))
    row.append(list(vars(pids[2].update(angle, 0.1, 0.0028, s.gyro[1])).values()))
    row.append(list(mix(mixer, 1100 + 2 * k, 400 * math.sin(k / 3), 300.0, -50.0 + k,
                        k % 50 != 0).as_tuple()))
    out.append(row)
print(json.dumps(out, default=lambda o: o.item() if hasattr(o, 'item') else repr(o)))
'''


def _run(mode):
    env = dict(os.environ)
    if mode == 'interpreted':
        env['NUMBA_DISABLE_JIT'] = '1'
    done = subprocess.run([sys.executable, '-c', RUN, mode], env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def test_machine_code_python_and_a_switch_midway_give_the_same_bits():
    eager = _run('eager')
    assert _run('interpreted') == eager
    assert _run('switch') == eager
