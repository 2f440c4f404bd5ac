"""``bicopter sweep``: Monte-Carlo robustness of a gain set."""

import json
from pathlib import Path
import sys
import time

HELP = ('Monte-Carlo robustness of a gain set over wind, seed, vehicle (mass, inertia, arm, '
        'motor lag, servo dead band and rate) and IMU (bias, noise): table, plots, share of '
        'runs within an RMSE')


def add_arguments(parser):
    from . import tuning_args
    tuning_args.add_gains(parser, form_option=False)
    parser.add_argument('--runs', type=int, default=100, help='runs (default %(default)s)')
    parser.add_argument('--seed', type=int, default=0,
                        help='sweep seed: run i depends only on (seed, i) (default 0)')
    parser.add_argument('--within', type=float, default=6.0, metavar='DEG',
                        help='report the share of runs whose RMSE is within this (default 6)')
    parser.add_argument('--spread', nargs='*', default=[], metavar='NAME=VALUE',
                        help='perturbation half-widths (relative) or ranges (LOW:HIGH), e.g. '
                             'mass=0.2 servo_deadband_us=0:8 wind_knots=8:10; docs/tuning.md')
    parser.add_argument('--metric', choices=('estimate', 'truth'), default='estimate',
                        help="RMSE of the estimate (the paper's metric, default) or the truth")
    parser.add_argument('--out', default='sweep', metavar='DIR',
                        help='directory for sweep.csv, summary.md, summary.json, sweep.png '
                             '(default %(default)s)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    tuning_args.add_run(parser)
    tuning_args.add_executor(parser)


def main(args):
    from bicopter_common.params import ConfigError

    from bicopter_tools.tuning import sweep
    from bicopter_tools.tuning.evaluation import Objective
    from bicopter_tools.tuning.parallel import make_executor
    from bicopter_tools.tuning.scenarios import Spread, sample_scenarios
    from . import tuning_args
    if args.runs < 1:
        print(f'error: --runs must be ≥ 1, got {args.runs}', file=sys.stderr)
        return 2
    try:
        gains = tuning_args.load_gains(args.gains)
        spread = Spread.parse(args.spread)
        scenarios = sample_scenarios(args.runs, spread, args.seed, **tuning_args.run_kwargs(args))
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        executor = make_executor(args.workers, args.ray, args.ray_cpus, args.backend)
    except RuntimeError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f'sweep {gains.label}: {args.runs} runs of {args.duration:g} s on '
          f'{executor.description}')
    bar = None
    if not args.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=len(scenarios), unit='run', file=sys.stderr)
    t0 = time.monotonic()
    try:
        metrics = sweep.run_sweep(gains, scenarios, executor, bar.update if bar else None)
    except KeyboardInterrupt:
        print('\ninterrupted', file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
        executor.close()
    objective = Objective(metric=args.metric)
    summary = sweep.summary(metrics, args.within, objective)
    sweep.write_csv(metrics, out / 'sweep.csv')
    text = sweep.format_summary(summary)
    (out / 'summary.md').write_text('\n'.join([
        f'# sweep of {gains.label}', '',
        f'{args.runs} runs of {args.duration:g} s ({args.profile}/{args.mode}, fan on at '
        f'{args.wind_start:g} s, RMSE from {args.measure_from:g} s against the zero setpoint, '
        f'attitude source {args.estimator}), sweep seed {args.seed}, backend {args.backend}. '
        'Each run draws:', '', sweep.spread_table(spread), '',
        '## Distribution', '', text, '', '## The worst runs', '',
        sweep.worst_runs(metrics, objective), '', '![sweep](sweep.png)', '']))
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    try:
        sweep.plot(metrics, out / 'sweep.png', f'{gains.label}: {args.runs} runs', args.within,
                   objective)
    except ImportError:
        print('(matplotlib missing: no plot)', file=sys.stderr)
    print(text)
    print(f'{time.monotonic() - t0:.0f} s; wrote {out}/sweep.csv, summary.md, summary.json, '
          'sweep.png')
    return 0
