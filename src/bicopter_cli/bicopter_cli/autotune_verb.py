"""``bicopter autotune``: gains that minimise the robust objective over winds and seeds."""

from pathlib import Path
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
    parser.add_argument('--sampler', choices=('tpe', 'cmaes'), default='tpe',
                        help="optuna's sampler: TPE or CMA-ES (default %(default)s)")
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
    parser.add_argument('--worst-weight', type=float, default=0.5,
                        help='objective: weight of the worst run\'s RMSE beside the mean RMSE '
                             '(default %(default)s)')
    parser.add_argument('--saturation-weight', type=float, default=0.05,
                        help='objective degrees per %% of samples saturated (default 0.05)')
    parser.add_argument('--oscillation-weight', type=float, default=1.0,
                        help='objective: weight of the fast (oscillating) part of the error, deg '
                             'per deg (default %(default)s)')
    parser.add_argument('--batch', type=int, default=None,
                        help='trials evaluated together (default: enough for every worker)')
    parser.add_argument('--shared-level', action='store_true',
                        help='one LEVEL P/I pair for roll and pitch, as a MultiWii board has '
                             '(needed for --apply board)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    g = parser.add_argument_group('the result without a new search')
    g = g.add_mutually_exclusive_group()
    g.add_argument('--no-search', action='store_true',
                   help="take the best trial of the existing study as it is (for --report or "
                        "--apply on a finished study)")
    g.add_argument('--tuned', metavar='FILE', default=None,
                   help='take this result file (a params file) as the tuned set instead')
    g = parser.add_argument_group('verification through the ROS graph and the report')
    g.add_argument('--report', metavar='DIR', default=None,
                   help='fly the paper\'s gains, MultiWii\'s defaults, the pole placement and the '
                        'tuned set through the ROS graph in lockstep and write DIR/report.md '
                        'with plots; runs already in DIR are not flown again')
    g.add_argument('--verify-winds', type=float, nargs='+', default=[8.0, 9.0, 10.0],
                   metavar='KN', help='of the paper\'s 8 9 10 kn (default: all)')
    g.add_argument('--verify-seed', type=int, default=1, help='seed of the graph runs (default 1)')
    g.add_argument('--verify-duration', type=float, default=28.0, metavar='S',
                   help='RMSE window of the graph runs, s (default: the paper\'s 28)')
    g.add_argument('--step-axes', nargs='*', choices=('roll', 'pitch', 'yaw'),
                   default=['pitch', 'roll'],
                   help='axes of the step-response runs (default: pitch roll; none: no steps)')
    g.add_argument('--verify-separate', action='store_true',
                   help='every node its own process (default: the loop nodes composed in one, '
                        'the same lockstep result, faster)')
    g = parser.add_argument_group('setting the gains')
    g.add_argument('--apply', choices=('nodes', 'board'), default=None,
                   help='set the tuned axes on the running pid_<axis> nodes, or on the board '
                        'behind serial_bridge (SET_PID, read back); one line per node')
    g.add_argument('--bridge', default='serial_bridge', metavar='NODE',
                   help='the bridge node of --apply board (default %(default)s)')
    g.add_argument('--apply-timeout', type=float, default=None, metavar='S',
                   help='seconds to wait for each node (default 10, board 15)')
    tuning_args.add_run(parser)
    tuning_args.add_executor(parser)


def main(args):
    from bicopter_common.params import ConfigError

    from bicopter_tools.tuning.evaluation import Objective
    from bicopter_tools.tuning.scenarios import paper_winds
    from . import tuning_args
    if args.trials < 1:
        print(f'error: --trials must be ≥ 1, got {args.trials}', file=sys.stderr)
        return 2
    try:
        base = tuning_args.load_gains(args.gains, args.form)
        scenarios = paper_winds(tuple(args.seeds), tuple(args.winds),
                                **tuning_args.run_kwargs(args))
        if args.shared_level and args.form != 'multiwii':
            raise ValueError('--shared-level is for the MultiWii form (its one LEVEL PID)')
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    objective = Objective(args.worst_weight, args.saturation_weight, args.oscillation_weight,
                          metric=args.metric)
    name = args.study_name or (f'{args.form}-{"-".join(args.axes)}'
                               + ('-shared-level' if args.shared_level else ''))
    executor = None
    try:
        if args.tuned or args.no_search:
            found = _stored(args, base, name, scenarios, objective)
            if isinstance(found, int):
                return found
            gains, context = found
        else:
            executor = _executor(args)
            if executor is None:
                return 2
            found = _search(args, base, name, scenarios, objective, executor)
            if isinstance(found, int):
                return found
            gains, context = found
        rc = 0
        if args.report:
            if executor is None:
                executor = _executor(args)
                if executor is None:
                    return 2
            rc = _report(args, gains, context, scenarios, objective, executor)
        if args.apply:
            rc = _apply(args, gains) or rc
        return rc
    finally:
        if executor is not None:
            executor.close()


def _executor(args):
    from bicopter_tools.tuning.parallel import make_executor
    try:
        return make_executor(args.workers, args.ray, args.ray_cpus, args.backend)
    except RuntimeError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return None


def _search(args, base, name, scenarios, objective, executor):
    """Run (or resume) the study and write the result files; (gains, context lines) or an
    exit code."""
    from bicopter_tools.tuning.autotune import result_header, tune
    storage = f'sqlite:///{args.study}'
    print(f'autotune {args.form} {"/".join(args.axes)} from {base.label}: {args.trials} trials '
          f'× {len(scenarios)} runs of {args.duration:g} s on {executor.description} '
          f'(backend {args.backend}); study {name!r} in {args.study}')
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
                      args.sampler, args.seed, objective, args.batch, progress,
                      args.shared_level)
    except KeyboardInterrupt:
        print('\ninterrupted: the study is saved; run the same command to resume',
              file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    header = result_header(result, base, scenarios, objective)
    singles = result.gains.dump_per_node(args.out, header)
    _print_result(result, args.axes, f'after {result.trials} trials, '
                                     f'{time.monotonic() - t0:.0f} s')
    print(f'wrote {args.out} (all nodes, for --params-file) and '
          f'{", ".join(str(p) for p in singles.values())} (one per running node: '
          '`bicopter param load pid_pitch FILE`, `ros2 param load /pid_pitch FILE`)')
    return result.gains, header.splitlines()[:3] + [f'backend {args.backend}']


def _stored(args, base, name, scenarios, objective):
    """The tuned set of ``--tuned FILE`` or of the existing study (``--no-search``)."""
    from bicopter_common.params import ConfigError

    from bicopter_tools.tuning.autotune import load_result, result_header
    from bicopter_tools.tuning.gains import GainSet
    if args.tuned:
        try:
            gains = GainSet.load(args.tuned, label='autotuned')
        except ConfigError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        print(f'tuned set from {args.tuned} ({gains.form})')
        return gains, [f'tuned set: {args.tuned}']
    if not Path(args.study).exists():
        print(f'error: --no-search: no study file {args.study}', file=sys.stderr)
        return 2
    try:
        result = load_result(base, f'sqlite:///{args.study}', name)
    except ValueError as exc:
        print(f'error: --no-search: {exc}', file=sys.stderr)
        return 2
    _print_result(result, args.axes, f'of {result.trials} trials in {args.study}')
    return result.gains, result_header(result, base, scenarios, objective).splitlines()[:3]


def _print_result(result, axes, where):
    d = result.details
    print(f'best objective {result.value:.4f} (mean {d["mean_deg"]:.3f}°, worst '
          f'{d["worst_deg"]:.3f}°, saturation {d["saturation_pct"]:.2f} %, oscillation '
          f'{d["oscillation_deg"]:.3f}°) {where}')
    for axis in axes:
        g = result.gains.axes[axis]
        print(f'  {axis}: ' + ', '.join(f'{k} {g[k]:g}' for k in sorted(g)
                                        if isinstance(g[k], float)))


def _report(args, gains, context, scenarios, objective, executor):
    """Verify the four sets through the ROS graph and write the report; 0, or 1 if a run
    failed."""
    from bicopter_tools.experiments import ProgressBar
    from bicopter_tools.tuning import report, verify
    out = Path(args.report)
    sets = verify.comparison_sets(gains)
    plan = verify.StepPlan()
    runs = len(args.verify_winds) + len(args.step_axes)
    print(f'verifying {len(sets)} gain sets through the ROS graph in lockstep: {runs} runs each '
          f'({", ".join(f"{w:g} kn" for w in args.verify_winds)} for '
          f'{args.verify_duration:g} s + 3 s, steps on {", ".join(args.step_axes) or "no axis"} '
          f'for {plan.duration:g} s); runs already in {out} are reused')
    try:
        print('the fast loop on the tuning scenarios …')
        model = verify.model_check(sets, scenarios, executor, objective)
        bar = ProgressBar()
        results = []
        for g in sets:
            results.append(verify.verify_set(
                g, out, args.verify_seed, args.verify_duration, tuple(args.verify_winds),
                tuple(args.step_axes), plan, bar,
                None if args.verify_separate else {'composed': 'loop'}))
    except KeyboardInterrupt:
        print(f'\ninterrupted: finished runs are kept in {out}/runs', file=sys.stderr)
        return 130
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    path, met = report.write_report(results, out, context, model, tuned_label=gains.label)
    print(report.rmse_table(results, 'estimate'))
    for line in report.bar_verdict(results, gains.label)[0]:
        print(line)
    failed = [f'{s["label"]} {w["wind_knots"]:g} kn: {w["message"]}' for s in results
              for w in s['winds'] if not w['ok']]
    failed += [f'{s["label"]} {st["axis"]} steps: {st["message"]}' for s in results
               for st in s['steps'] if not st['ok']]
    for line in failed:
        print(f'failed: {line}', file=sys.stderr)
    verdict = {True: 'met', False: 'NOT met'}.get(met, 'undecided')
    print(f'wrote {path} (bar: tuned beats MultiWii\'s defaults on pitch at every wind: '
          f'{verdict})')
    return 1 if failed else 0


def _apply(args, gains):
    from .apply_gains import apply
    outcomes = apply(args.apply, gains, args.axes, args.apply_timeout, args.bridge)
    for o in outcomes:
        print(o.line, file=sys.stdout if o.ok else sys.stderr)
    return 0 if all(o.ok for o in outcomes) else 1
