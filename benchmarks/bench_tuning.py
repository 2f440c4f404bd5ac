"""Tuning speed: objective evaluations per second per loop backend, and a 200-evaluation tune.

Run: ``.venv/bin/python benchmarks/bench_tuning.py [--backends python …] [--evaluations 8]
[--tune-trials 200] [--tune-backend NAME] [--tune-workers 2] [--no-tune]``.
Prints numbers, asserts nothing. The machine may be shared: wall rates count the other
processes too, so CPU-time rates (the CPU seconds the runs took in their workers, summed) are
printed beside them.

- one *evaluation* = one gain set on the robust objective's runs: winds 8 / 9 / 10 kn × seeds
  1, 2, 14 s each (``bicopter autotune``'s defaults); each backend of
  ``bicopter_tools.tuning.evaluation.BACKENDS`` (or ``--backends``) in this process (1 core)
  and on a local pool of 2 processes (2 cores), after a warm-up that starts the workers and
  loads any compiled code;
- the wall time of a ``--tune-trials`` (200) trial tune: optuna TPE on the MultiWii roll and
  pitch gains, a fresh SQLite study, the default backend on a pool of ``--tune-workers``.
"""

import argparse
import os
import tempfile
import time


class Counting:
    """An executor that also sums the CPU seconds its runs report."""

    def __init__(self, inner):
        self.inner = inner
        self.workers = inner.workers
        self.description = inner.description
        self.cpu_s = 0.0
        self.runs = 0

    def evaluate(self, pairs, on_result=None):
        out = self.inner.evaluate(pairs, on_result)
        self.cpu_s += sum(m.cpu_s for m in out)
        self.runs += len(out)
        return out

    def close(self):
        self.inner.close()


def candidates(n):
    """``n`` different MultiWii gain sets (distinct pitch gains), as a tune would ask."""
    from bicopter_tools.tuning.gains import GainSet
    base = GainSet.preset('testbed')
    return [base.replace(label=f'g{i}', **{'pitch.kp': (30 + i) / 10,
                                           'pitch.level_kp': (90 + 5 * i) / 10})
            for i in range(n)]


def bench_evaluations(backend, workers, n):
    """(evaluations per wall second, per CPU second of the runs) of ``n`` evaluations."""
    from bicopter_tools.tuning.parallel import PoolExecutor, SerialExecutor
    from bicopter_tools.tuning.scenarios import paper_winds
    scenarios = paper_winds()
    ex = Counting(SerialExecutor(backend) if workers == 1 else PoolExecutor(workers, backend))
    try:
        warm = [(g, scenarios[0]) for g in candidates(max(2, 2 * workers))]
        ex.evaluate(warm)
        ex.cpu_s = 0.0
        pairs = [(g, s) for g in candidates(n) for s in scenarios]
        t0 = time.monotonic()
        ex.evaluate(pairs)
        wall = time.monotonic() - t0
    finally:
        ex.close()
    return n / wall, n / ex.cpu_s


def bench_tune(backend, workers, trials):
    """(wall s, CPU s of the runs, CPU s of this process: optuna and the study) of a tune."""
    from bicopter_tools.tuning.autotune import tune
    from bicopter_tools.tuning.gains import GainSet
    from bicopter_tools.tuning.parallel import make_executor
    from bicopter_tools.tuning.scenarios import paper_winds
    ex = Counting(make_executor(workers, None, None, backend))
    with tempfile.TemporaryDirectory(prefix='bench_tuning_') as tmp:
        try:
            ex.evaluate([(g, paper_winds()[0]) for g in candidates(max(2, 2 * workers))])
            ex.cpu_s = 0.0
            t0, c0 = time.monotonic(), time.process_time()
            result = tune(GainSet.preset('testbed'), ['roll', 'pitch'], paper_winds(), ex,
                          trials, f'sqlite:///{tmp}/study.db', 'bench', seed=0)
            wall, own = time.monotonic() - t0, time.process_time() - c0
        finally:
            ex.close()
    own -= ex.cpu_s if workers == 1 else 0.0  # in-process runs are counted once, as runs
    return wall, ex.cpu_s, own, result


def main(argv=None):
    from bicopter_tools.tuning.evaluation import BACKENDS, DEFAULT_BACKEND
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--backends', nargs='+', default=sorted(BACKENDS), choices=sorted(BACKENDS))
    ap.add_argument('--evaluations', type=int, default=8,
                    help='evaluations per measurement (default %(default)s)')
    ap.add_argument('--tune-trials', type=int, default=200)
    ap.add_argument('--tune-backend', default=DEFAULT_BACKEND, choices=sorted(BACKENDS))
    ap.add_argument('--tune-workers', type=int, default=2)
    ap.add_argument('--no-tune', action='store_true', help='skip the tune')
    args = ap.parse_args(argv)
    print('load average %.1f %.1f %.1f on %d CPUs (%d usable)' % (
        *os.getloadavg(), os.cpu_count(), len(os.sched_getaffinity(0))))
    print('\nObjective evaluations (one gain set on 8/9/10 kn × seeds 1, 2, six 14 s runs):')
    for backend in args.backends:
        for workers in (1, 2):
            wall, cpu = bench_evaluations(backend, workers, args.evaluations)
            print(f'  {backend:10s} {workers} core(s): {wall:7.3f} evaluations/s wall, '
                  f'{cpu:7.3f} per CPU second of the runs ({cpu * 6 * 14:6.0f}× real time '
                  f'per core)', flush=True)
    if args.no_tune:
        return
    print(f'\nA {args.tune_trials}-trial tune (TPE, MultiWii roll + pitch, six 14 s runs per '
          f'trial, backend {args.tune_backend}, {args.tune_workers} worker(s)) …', flush=True)
    wall, runs_cpu, own, result = bench_tune(args.tune_backend, args.tune_workers,
                                             args.tune_trials)
    print(f'  best objective {result.value:.3f}; runs {runs_cpu:.0f} CPU s, optuna and the '
          f'study {own:.0f} CPU s in this process; load average now %.1f' % os.getloadavg()[0])
    print(f'{args.tune_trials}-evaluation tune: {wall:.0f} s wall on {args.tune_workers} '
          f'worker(s), backend {args.tune_backend}')


if __name__ == '__main__':
    main()
