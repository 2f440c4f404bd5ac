"""``bicopter launch PROFILE``: start a profile's nodes, run, print roll and pitch RMSE."""

import shlex
import sys

from bicopter_common.params import ConfigError

HELP = 'run a launch profile (testbed, flight, …) as a node graph and print the attitude RMSE'


def add_arguments(parser):
    parser.add_argument('profile', nargs='?', help='profile name or YAML path (testbed, flight)')
    parser.add_argument('--wind', type=float, default=None, metavar='KN',
                        help='mean wind speed in knots (default: the profile\'s)')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help='run length in seconds (sim time in lockstep)')
    parser.add_argument('--seed', type=int, default=None, metavar='N',
                        help='random seed of wind and sensor noise')
    parser.add_argument('--clock', choices=('realtime', 'lockstep'), default=None,
                        help='real time (wall clock) or lockstep (plant owns time, reproducible)')
    parser.add_argument('--record', metavar='DIR', default=None,
                        help='also start the recorder, writing a bag under DIR')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='override a node parameter, e.g. --set pid_roll.kp=2.5 (repeatable)')
    parser.add_argument('--composed', nargs='?', const='control', default=None,
                        choices=('control', 'loop'),
                        help='share one process and executor: "control" (the default of the '
                             'bare flag) = pid_roll, pid_pitch, pid_yaw and mixer; "loop" = '
                             'every loop node, plant to mixer')
    parser.add_argument('--cpus', default='auto', metavar='auto|all|LIST',
                        help='CPUs of the loop processes: auto (default) = one CPU in lockstep, '
                             'where a step\'s round trip is fastest without cross-core wake-ups, '
                             'unpinned in real time; all = unpinned; or a list like 1 or 0-1')
    parser.add_argument('--priority', default='auto', metavar='auto|normal|nice:N',
                        help='priority of the loop processes (in lockstep: of every process '
                             'of the run): auto (default) = nice:-10, ahead '
                             'of other work where the OS permits (root or CAP_SYS_NICE; '
                             'otherwise one line says so); normal; or nice:N, N from -20 to 19')
    parser.add_argument('--strict', action='store_true',
                        help='exit 1 also when the loop ran out of plan (the summary\'s "loop '
                             'degraded" line: command rate, latency, missed samples or '
                             'saturation, from the mixer\'s loop health)')
    parser.add_argument('--log-dir', default=None, help='keep node logs here')
    parser.add_argument('--list', action='store_true', help='list the profiles and exit')
    parser.add_argument('--print', dest='print_only', action='store_true',
                        help='print the node commands instead of running them')


def _value(text):
    import yaml
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def main(args):
    from bicopter_bringup.launcher import launch, plan
    from bicopter_bringup.profiles import available_profiles, load_profile
    if args.list or not args.profile:
        names = available_profiles()
        width = max(map(len, names), default=0)
        for name in names:
            print(f'{name:{width}s}  {load_profile(name).description}')
        return 0 if args.list else 2
    overrides = {}
    for item in args.set:
        key, sep, val = item.partition('=')
        if not sep or '.' not in key:
            print(f'error: --set {item!r}: write NODE.PARAM=VALUE', file=sys.stderr)
            return 2
        overrides[key] = _value(val)
    try:
        if args.print_only:
            _, settings, commands = plan(args.profile, args.wind, args.duration, args.seed,
                                         args.clock, args.record, overrides, args.composed,
                                         args.cpus, args.priority)
            for name, argv in commands:
                pin = (f'BICOPTER_CPUS={settings["cpus"]} ' if name in settings['pinned']
                       else '')
                if name in settings['prioritized'] and settings['priority']:
                    pin += f'BICOPTER_PRIORITY={settings["priority"]} '

                print(f'# {name}\n' + pin + shlex.join(argv))
            return 0
        result = launch(args.profile, args.wind, args.duration, args.seed, args.clock,
                        args.record, overrides, log_dir=args.log_dir, echo=print,
                        composed=args.composed, cpus=args.cpus, priority=args.priority)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    print(result.summary())
    if result.failed_node or result.error:
        return 1
    if result.samples == 0:
        print('error: no attitude samples arrived', file=sys.stderr)
        return 1
    if args.strict and result.degraded:
        print('error: --strict: the loop ran out of plan (loop degraded, above)', file=sys.stderr)
        return 1
    return 0
