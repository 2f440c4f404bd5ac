"""``bicopter analyze BAG``: RMSE, step metrics, PID terms and saturation of a recorded run."""

from pathlib import Path
import sys

from bicopter_bags.errors import BagError
from bicopter_bringup.profiles import RMSE_SKIP_S

HELP = 'RMSE, step response, PID terms and saturation of a recorded run; tables and plots'


def add_arguments(parser):
    parser.add_argument('bag', help='bag directory, .mcap or .db3 file')
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument('--json', action='store_true', help='print JSON (for scripts)')
    fmt.add_argument('--csv', action='store_true', help='print CSV rows')
    parser.add_argument('--start', type=float, default=RMSE_SKIP_S,
                        help='leave out the first seconds of the run, as bicopter launch does '
                        '(default %(default)s)')
    parser.add_argument('--end', type=float, help='stop at this time (s from the start)')
    parser.add_argument('--origin', type=float,
                        help='stamp (s) that counts as t = 0 (default: the first estimate '
                        'sample; 0 = sim time of a lockstep run)')
    parser.add_argument('--plot', metavar='PNG|DIR/',
                        help='write the roll/pitch/yaw figure to this file, or as '
                        'BAG_attitude.png into this directory (default: beside the bag)')
    parser.add_argument('--no-plot', action='store_true', help='do not draw the figure')
    parser.add_argument('--attitude-topic', default='attitude',
                        help='the estimate, Vector3Stamped roll/pitch/yaw in rad '
                        '(default %(default)s)')
    parser.add_argument('--truth-topic', default='sim/state',
                        help='ground truth, Odometry (default %(default)s)')
    parser.add_argument('--setpoint-topic', default='setpoint/attitude',
                        help='attitude setpoint, Vector3Stamped rad (default %(default)s)')


def main(args):
    from bicopter_tools.analysis import metrics, report
    from bicopter_tools.analysis.series import load_run
    try:
        run = load_run(args.bag, args.attitude_topic, args.truth_topic, args.setpoint_topic,
                       origin=args.origin)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    result = metrics.analyze(run, args.start, args.end)
    if not args.no_plot:
        from bicopter_tools.analysis.plots import plot_attitude
        bag = Path(args.bag)
        png = Path(args.plot or bag.parent)
        if not args.plot or args.plot.endswith('/') or png.is_dir():
            png = png / f'{bag.name}_attitude.png'
        result['plot'] = str(plot_attitude(run, png))
    if args.json:
        print(report.to_json(result))
    elif args.csv:
        print(report.to_csv(result), end='')
    else:
        print(report.markdown(result), end='')
        if 'plot' in result:
            print(f'\nplot: {result["plot"]}')
    return 0
