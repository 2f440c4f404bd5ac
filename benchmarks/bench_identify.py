"""Identification: the fitting method measured, the recovery bar on five perturbed vehicles
recorded through the ROS graph, and the payoff of gains tuned on the identified model.

Run: ``.venv/bin/python benchmarks/bench_identify.py [--methods] [--recovery] [--payoff]
[--vehicles 5] [--seconds 30] [--trials 100] [--out DIR]`` (none of the three: all).
A vehicle identified by an earlier run into the same ``--out`` is reused, not flown again.
Prints numbers, asserts nothing; the machine may be shared, so CPU times are printed beside
wall times, and the load average at the start and the end.

- ``--methods``: one perturbed vehicle recorded in process (``identification.synthetic``, 30 s of
  the excitation), fitted by: scipy ``least_squares`` TRF with the batched finite-difference
  Jacobian at 1 % steps (what ``bicopter identify`` does) and at 0.1 % steps, LM with the batched
  Jacobian, TRF with scipy's own serial ``2-point`` Jacobian (one replay per column), and
  Nelder–Mead on the sum of squares; CPU time, replays and the largest error of the five
  well-excited parameters (inertias, rotor and servo lag).
- ``--recovery``: ``--vehicles`` vehicles, each of inertia (its three second moments), rotor lag,
  servo lag and rig friction (viscous and Coulomb, all axes) scaled by its own factor drawn
  uniform in 0.6–1.6 (seeded), flown through the graph (lockstep, ``graph_run``), identified
  with every parameter (``bicopter identify``'s defaults); each fitted parameter against the
  truth, identified or not. The bar: every identified one within 10 %.
- ``--payoff``: on each vehicle, ``bicopter autotune``'s search (MultiWii roll and pitch,
  winds 8/9/10 kn × seeds 1, 2, 14 s runs, TPE seed 0, ``--trials``) on the true, the identified
  and the default model; each tuned set then flown on the true vehicle (compiled loop, seeds 3
  and 4, the three winds): pitch RMSE (estimate, the paper's metric). The bar: identified within
  10 % of true, never worse than default (better where default loses more than 10 %).
"""

import argparse
from dataclasses import replace
import json
import math
import os
from pathlib import Path
import tempfile
import time

import numpy as np

WELL_EXCITED = ('inertia_x', 'inertia_y', 'inertia_z', 'rotor_time_constant',
                'servo_time_constant')


def perturbed(i, base):
    """Vehicle i of the study and its factors (inertia ×3, rotor lag, servo lag, friction)."""
    from bicopter_tools.tuning.scenarios import scaled_inertia
    rng = np.random.default_rng([28, i])
    f = rng.uniform(0.6, 1.6, 6)
    v = replace(base, inertia=scaled_inertia(base.inertia, tuple(f[:3])),
                rotor_time_constant=base.rotor_time_constant * f[3],
                servo_time_constant=base.servo_time_constant * f[4],
                rig_viscous=tuple(x * f[5] for x in base.rig_viscous),
                rig_coulomb=tuple(x * f[5] for x in base.rig_coulomb))
    return v, f


def load():
    return ' '.join(f'{x:.1f}' for x in os.getloadavg())


# ---------------------------------------------------------------------------------- methods
def methods(seconds):
    from scipy.optimize import least_squares, minimize
    from bicopter_control.setpoints import Excitation
    from bicopter_tools.identification import fit, parameters, synthetic
    from bicopter_tools.identification.prepare import rest_of, segment
    from bicopter_sim.mpu6050 import Mpu6050Config
    from bicopter_sim.vehicle import load_profile
    base = load_profile('default')
    true, _ = perturbed(0, base)
    rec = synthetic.record(true, seconds, Excitation(start=4.0), seed=5)
    seg = segment(rec, Mpu6050Config(), rest_of(rec))
    names = [n for n in parameters.PARAMETERS if n != 'servo_rate_max']
    truth = np.log(parameters.values(true, names) / parameters.values(base, names))
    idx = [names.index(n) for n in WELL_EXCITED]
    print(f'methods: one vehicle, {seconds:g} s in process, {len(names)} parameters '
          f'(load {load()})')
    print(f'{"method":44s} {"CPU s":>8s} {"replays":>8s} {"cost":>10s} {"max error %":>12s}')

    def run(label, solve):
        problem = fit.Problem([seg], base, names)
        t0 = time.process_time()
        x = solve(problem)
        cpu = time.process_time() - t0
        r = problem.residuals(x)[0]
        err = 100 * np.max(np.abs(np.expm1(x[idx] - truth[idx])))
        print(f'{label:44s} {cpu:8.1f} {problem.evaluations:8d} {r @ r / 2:10.1f} {err:12.2f}')

    def batched(method, step):
        def solve(problem):
            cache = {}

            def fun(t):
                cache['t'], cache['r'] = t.copy(), problem.residuals(t)[0]
                return cache['r']

            def jac(t):
                return problem.jacobian(t, cache['r'] if np.array_equal(cache['t'], t) else None,
                                        step=step)
            kw = {'bounds': (-3.0, 3.0)} if method == 'trf' else {}
            return least_squares(fun, np.zeros(len(names)), jac=jac, method=method,
                                 x_scale='jac', max_nfev=200, **kw).x
        return solve

    run('least_squares TRF, batched Jacobian, 1 % steps', batched('trf', 1e-2))
    run('least_squares TRF, batched Jacobian, 0.1 % steps', batched('trf', 1e-3))
    run('least_squares LM, batched Jacobian, 1 % steps', batched('lm', 1e-2))
    run('least_squares TRF, scipy 2-point (serial)', lambda p: least_squares(
        lambda t: p.residuals(t)[0], np.zeros(len(names)), jac='2-point', diff_step=1e-2,
        method='trf', bounds=(-3.0, 3.0), x_scale=1.0, max_nfev=60).x)
    run('Nelder-Mead on the sum of squares (2000 replays)', lambda p: minimize(
        lambda t: float(np.sum(p.residuals(t)[0] ** 2)), np.zeros(len(names)),
        method='Nelder-Mead', options={'maxfev': 2000, 'xatol': 1e-4, 'fatol': 1e-3}).x)


# --------------------------------------------------------------------------------- recovery
def recovery(n, seconds, out):
    from bicopter_tools.identification import parameters
    from bicopter_tools.identification.graph_run import record_excitation
    from bicopter_tools.identification.identify import identify, profile_comments
    from bicopter_sim.vehicle import load_profile, write_profile
    base = load_profile('default')
    rows, worst, results = [], 0.0, []
    print(f'recovery: {n} vehicles, {seconds:g} s of excitation each through the graph '
          f'(lockstep; load {load()})')
    for i in range(n):
        true, f = perturbed(i, base)
        if (out / f'identified_{i}.yaml').exists():  # an earlier run into the same --out
            print(f'vehicle {i}: factors {", ".join(f"{x:.2f}" for x in f)}; identified before, '
                  f'{out / f"identified_{i}.yaml"} reused (not in the recovery table)')
            results.append((true, out / f'identified_{i}.yaml', out / f'true_{i}.yaml'))
            continue
        truth_path = write_profile(true, out / f'true_{i}.yaml', header=f'vehicle {i}: factors '
                                   + ', '.join(f'{x:.3f}' for x in f))
        t0 = time.monotonic()
        bag, run = record_excitation(truth_path, out / 'bags', seconds, f'vehicle_{i}')
        t1 = time.monotonic()
        ident = identify([bag], 'default')
        wall_fit = time.monotonic() - t1
        header, comments, order = profile_comments(ident)
        write_profile(ident.vehicle, out / f'identified_{i}.yaml', header, comments, order)
        print(f'vehicle {i}: factors {", ".join(f"{x:.2f}" for x in f)}; recorded in '
              f'{t1 - t0:.0f} s wall ({run.sim_per_wall:.2f}× real time), fitted in '
              f'{wall_fit:.0f} s wall / {ident.fit.cpu_s:.0f} s CPU; residual '
              f'{" / ".join(f"{math.degrees(v):.3f}" for v in ident.fit.rms_end)} °/s')
        for e in ident.fit.estimates:
            t = parameters.PARAMETERS[e.name].get(true)
            err = e.value / t - 1
            state = 'identified' if e.identifiable else (
                'effective' if math.isfinite(e.relative) else 'fixed')
            if e.identifiable:
                worst = max(worst, abs(err))
            rows.append({'vehicle': i, 'name': e.name, 'true': t, 'fitted': e.value,
                         'error': err, 'ci': e.relative, 'state': state, 'why': e.reason})
            print(f'  {e.name:22s} true {t:10.4g} fitted {e.value:10.4g} {100 * err:+7.2f} %  '
                  f'{state}' + (f' ±{100 * e.relative:.2f} %' if math.isfinite(e.relative)
                                else '') + ('' if e.identifiable else f'  ({e.reason})'))
        results.append((true, out / f'identified_{i}.yaml', truth_path))
    counts = {}
    for r in rows:
        counts.setdefault(r['name'], [0, 0])
        counts[r['name']][0] += r['state'] == 'identified'
        counts[r['name']][1] += r['state'] == 'identified' and abs(r['error']) < 0.10
    fitted = len({r['vehicle'] for r in rows})
    if not fitted:
        print(f'recovery: every vehicle reused, none identified in this run (load {load()})')
        return results
    print('identified (within 10 %) of', fitted, 'per parameter: ' + ', '.join(
        f'{k} {v[0]} ({v[1]})' for k, v in counts.items()))
    print(f'recovery bar (every identified parameter within 10 %): '
          f'{"met" if worst < 0.10 else "NOT met"}; largest error {100 * worst:.2f} % '
          f'(load {load()})')
    (out / 'recovery.json').write_text(json.dumps(rows, indent=1))
    return results


# ----------------------------------------------------------------------------------- payoff
def payoff(vehicles, trials, out):
    from bicopter_tools.tuning.autotune import tune
    from bicopter_tools.tuning.evaluation import Objective
    from bicopter_tools.tuning.parallel import make_executor
    from bicopter_tools.tuning.gains import GainSet
    from bicopter_tools.tuning.scenarios import paper_winds
    base = GainSet.preset('testbed')
    executor = make_executor()
    print(f'payoff: {len(vehicles)} vehicles × 3 models, {trials} trials each, on '
          f'{executor.description} (load {load()})')
    verdicts = []
    try:
        for i, (true, identified, truth_path) in enumerate(vehicles):
            models = {'true': str(truth_path), 'identified': str(identified),
                      'default': 'default'}
            tuned = {}
            for label, profile in models.items():
                t0 = time.monotonic()
                storage = f'sqlite:///{out}/payoff_{i}_{label}.db'
                result = tune(base, ('roll', 'pitch'), paper_winds(profile=profile), executor,
                              trials, storage, f'v{i}-{label}')
                tuned[label] = result.gains
                print(f'  vehicle {i}, tuned on {label}: objective {result.value:.3f} in '
                      f'{time.monotonic() - t0:.0f} s wall')
            check = paper_winds(seeds=(3, 4), profile=str(truth_path))
            pitch = {}
            for label, gains in tuned.items():
                runs = executor.evaluate([(gains, s) for s in check])
                pitch[label] = float(np.mean([m.rmse['pitch'] for m in runs]))
                pitch[label + '_obj'] = Objective()(runs)[0]
            ratio = pitch['identified'] / pitch['true']
            default_loss = pitch['default'] / pitch['true'] - 1
            ok = ratio <= 1.10 and pitch['identified'] <= pitch['default']
            verdicts.append(ok)
            print(f'vehicle {i}: pitch RMSE on the true vehicle (seeds 3, 4; 8/9/10 kn) — tuned '
                  f'on true {pitch["true"]:.3f}°, identified {pitch["identified"]:.3f}° '
                  f'({100 * (ratio - 1):+.1f} %), default {pitch["default"]:.3f}° '
                  f'({100 * default_loss:+.1f} %): {"met" if ok else "NOT met"}')
    finally:
        executor.close()
    print(f'payoff bar: met on {sum(verdicts)} of {len(verdicts)} vehicles (load {load()})')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--methods', action='store_true')
    ap.add_argument('--recovery', action='store_true')
    ap.add_argument('--payoff', action='store_true')
    ap.add_argument('--vehicles', type=int, default=5)
    ap.add_argument('--seconds', type=float, default=30.0)
    ap.add_argument('--trials', type=int, default=100)
    ap.add_argument('--out', default=None)
    args = ap.parse_args()
    every = not (args.methods or args.recovery or args.payoff)
    out = Path(args.out or tempfile.mkdtemp(prefix='bench_identify_'))
    out.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.monotonic(), time.process_time()
    print(f'bench_identify: out {out}, load {load()}')
    if every or args.methods:
        methods(args.seconds)
    vehicles = None
    if every or args.recovery or args.payoff:
        vehicles = recovery(args.vehicles, args.seconds + 4.0, out)
    if every or args.payoff:
        payoff(vehicles, args.trials, out)
    print(f'total {time.monotonic() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU in '
          f'this process; load {load()}')


if __name__ == '__main__':
    main()
