"""``bicopter autotune``: gains that minimise the robust objective over winds and seeds."""

import sys
import time

HELP = ('search PID gains (MultiWii board units or textbook) against winds 8/9/10 kn and '
        'several seeds with optuna; resumable; writes a params YAML')


def add_arguments(parser):
    from . import tuning_args
    parser.add_argument('--form', choices=('multiwii', 'textbook'), default='multiwii',
                        help='PID form to tune (default %(default)s)')
    tuning_args.add_gains(parser)
    parser.add_argument('--axes', nargs='+', choices=('roll', 'pitch', 'yaw'),
                        default=['roll', 'pitch'], help='axes to tune (default: roll pitch)')
    parser.add_argument('--trials', type=int, default=200,
                        help='complete trials the study should hold (default %(default)s)')
    parser.add_argument('--sampler', choices=('tpe', 'cmaes'), default='tpe')
    parser.add_argument('--seed', type=int, default=0, help='sampler seed (default 0)')
    parser.add_argument('--winds', type=float, nargs='+', default=[8.0, 9.0, 10.0],
                        metavar='KN', help='wind speeds (default: 8 9 10)')
    parser.add_argument('--seeds', type=int, nargs='+', default=[1, 2],
                        help='simulator seeds per wind (default: 1 2)')
    parser.add_argument('--study', default='autotune.db', metavar='FILE',
                        help='SQLite file of the study; run again to resume '
                             '(default %(default)s)')
    parser.add_argument('--study-name', default=None,
                        help='study name in the file (default: from form and axes)')
    parser.add_argument('--out', default='autotuned.yaml', metavar='FILE',
                        help='result params file (default %(default)s)')
    parser.add_argument('--metric', choices=('estimate', 'truth'), default='estimate',
                        help="RMSE of the estimate (the paper's metric, default) or the truth")
    parser.add_argument('--worst-weight', type=float, default=0.5)
    parser.add_argument('--saturation-weight', type=float, default=0.05,
                        help='objective degrees per %% of samples saturated (default 0.05)')
    parser.add_argument('--oscillation-weight', type=float, default=1.0)
    parser.add_argument('--batch', type=int, default=None,
                        help='trials evaluated together (default: enough for every worker)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    tuning_args.add_run(parser)
    tuning_args.add_executor(parser)


def main(args):
    from bicopter_common.params import ConfigError

    from ..tuning.autotune import result_header, tune
    from ..tuning.evaluation import Objective
    from ..tuning.executors import make_executor
    from ..tuning.scenarios import paper_winds
    from . import tuning_args
    if args.trials < 1:
        print(f'error: --trials must be ≥ 1, got {args.trials}', file=sys.stderr)
        return 2
    try:
        base = tuning_args.load_gains(args.gains, args.form)
        scenarios = paper_winds(tuple(args.seeds), tuple(args.winds),
                                **tuning_args.run_kwargs(args))
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    objective = Objective(args.worst_weight, args.saturation_weight, args.oscillation_weight,
                          metric=args.metric)
    name = args.study_name or f'{args.form}-{"-".join(args.axes)}'
    storage = f'sqlite:///{args.study}'
    try:
        executor = make_executor(args.workers, args.ray, args.ray_cpus, args.backend)
    except RuntimeError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(f'autotune {args.form} {"/".join(args.axes)} from {base.label}: {args.trials} trials '
          f'× {len(scenarios)} runs of {args.duration:g} s on {executor.description}; study '
          f'{name!r} in {args.study}')
    bar = None
    if not args.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=args.trials, unit='trial', file=sys.stderr)

    def progress(done, total, best):
        if bar is not None:
            bar.n = done
            bar.set_postfix(best=f'{best:.3f}')
            bar.refresh()

    t0 = time.monotonic()
    try:
        result = tune(base, args.axes, scenarios, executor, args.trials, storage, name,
                      args.sampler, args.seed, objective, args.batch, progress)
    except KeyboardInterrupt:
        print('\ninterrupted: the study is saved; run the same command to resume',
              file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
        executor.close()
    singles = result.gains.dump_per_node(args.out, result_header(result, base, scenarios,
                                                                 objective))
    d = result.details
    print(f'best objective {result.value:.4f} (mean {d["mean_deg"]:.3f}°, worst '
          f'{d["worst_deg"]:.3f}°, saturation {d["saturation_pct"]:.2f} %, oscillation '
          f'{d["oscillation_deg"]:.3f}°) after {result.trials} trials, '
          f'{time.monotonic() - t0:.0f} s')
    for axis in args.axes:
        g = result.gains.axes[axis]
        print(f'  {axis}: ' + ', '.join(f'{k} {g[k]:g}' for k in sorted(g)
                                        if isinstance(g[k], float)))
    print(f'wrote {args.out} (all nodes, for --params-file) and '
          f'{", ".join(str(p) for p in singles.values())} (one per running node: '
          '`bicopter param load pid_pitch FILE`, `ros2 param load /pid_pitch FILE`)')
    return 0
