"""``bicopter experiment paper``: the paper's test-bed and flight runs, recorded and tabled."""

import json
from pathlib import Path
import sys

HELP = "run the paper's experiments in lockstep, record them, print our RMSE beside the paper's"


def add_arguments(parser):
    parser.add_argument('name', choices=['paper'], help='which experiment set (paper)')
    parser.add_argument('--out', default='experiments/paper',
                        help='directory for bags, plots and results (default %(default)s)')
    parser.add_argument('--duration', type=float, default=28.0,
                        help='measured seconds of sim time per run (default %(default)s, the '
                        "paper's 28 s)")
    parser.add_argument('--skip', type=float,
                        help="seconds before the window (default: the profile's rmse_skip)")
    parser.add_argument('--seed', type=int, default=1, help='seed of every run')
    parser.add_argument('--only', nargs='+', metavar='RUN',
                        help='run only these (testbed_8kn testbed_9kn testbed_10kn flight '
                        'testbed_8kn_jet testbed_9kn_jet testbed_10kn_jet)')
    parser.add_argument('--no-plots', action='store_true', help='do not draw the figures')
    parser.add_argument('--json', action='store_true', help='print the results as JSON')


def command(args):
    """The command line of ``args``, every option spelt out (what results.json records)."""
    words = ['bicopter', 'experiment', args.name, '--out', args.out, '--duration',
             f'{args.duration:g}', '--seed', str(args.seed)]
    if args.skip is not None:
        words += ['--skip', f'{args.skip:g}']
    if args.only:
        words += ['--only', *args.only]
    return words + (['--no-plots'] if args.no_plots else [])


def main(args):
    from bicopter_common.params import ConfigError
    from bicopter_tools.experiments import (ProgressBar, outcomes_json, provenance,
                                            results_table, run_paper)
    if not args.duration > 0:
        print('error: --duration must be > 0', file=sys.stderr)
        return 2
    made = provenance(command(args))
    try:
        outcomes = run_paper(args.out, args.duration, args.seed, args.only, args.skip,
                             progress=ProgressBar(), plots=not args.no_plots)
    except (ValueError, ConfigError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    out = Path(args.out)
    data = outcomes_json(outcomes, args.duration, args.seed, made)
    table = results_table(data)
    (out / 'results.md').write_text(table, encoding='utf-8')
    (out / 'results.json').write_text(json.dumps(data, indent=2), encoding='utf-8')
    print(json.dumps(data, indent=2) if args.json else table, end='' if not args.json else '\n')
    if not args.json:
        print(f'\nbags, plots and results in {out}/')
    return 0 if all(o.ok for o in outcomes) else 1
