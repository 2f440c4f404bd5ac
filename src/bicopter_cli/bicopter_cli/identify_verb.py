"""``bicopter identify BAG… -o VEHICLE.yaml``: fit the vehicle to recorded runs."""

from pathlib import Path
import sys

HELP = ('fit inertia, rotor and servo lag, servo rate and the rig\'s friction to recorded runs '
        '(commands in, gyro out) and the IMU\'s bias and noise at rest; writes a vehicle profile '
        'YAML (-p profile:=PATH), an imu parameter file and a report')


def add_arguments(parser):
    from bicopter_tools.identification.parameters import DEFAULT_FIT, PARAMETERS
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bags recorded through the graph or the bridge: imu/data_raw, '
                             'actuators/command (or board/actuators), attitude (or '
                             'board/attitude), from before the motors start')
    parser.add_argument('-o', '--output', required=True, metavar='VEHICLE.yaml',
                        help='the identified vehicle profile (and VEHICLE.imu.yaml beside it)')
    parser.add_argument('--base', default='default', metavar='PROFILE',
                        help='profile the fit starts from and takes every other field from: a '
                             'name of bicopter_sim\'s config or a .yaml path (default '
                             '%(default)s)')
    parser.add_argument('--fit', nargs='+', default=list(DEFAULT_FIT), metavar='PARAM',
                        choices=list(PARAMETERS),
                        help='parameters to fit (default: all: ' + ', '.join(PARAMETERS) + ')')
    parser.add_argument('--segment', type=float, default=1.0, metavar='S',
                        help='replay segment length, s (default %(default)s)')
    parser.add_argument('--start', type=float, default=None, metavar='S',
                        help='start of the fit window, s from the first IMU sample (default: '
                             '1 s after the motors start)')
    parser.add_argument('--end', type=float, default=None, metavar='S',
                        help='end of the fit window, s (default: the end of the bag)')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S',
                        help='seconds from a command\'s stamp to when it acts (default 0: the '
                             'lockstep graph; docs/identification.md)')
    parser.add_argument('--tolerance', type=float, default=0.05,
                        help='largest relative 95 %% half-width of an identified parameter '
                             '(default %(default)s)')
    g = parser.add_argument_group('the disturbance: a run with the fan on')
    g.add_argument('--fan', nargs='+', default=[], metavar='BAG',
                   help='bags of the same vehicle with the fan on (no excitation needed): fit '
                        'the fan jet\'s intensity at the hubs (roll) and at the centre (pitch, '
                        'yaw); writes VEHICLE.plant.yaml')
    g.add_argument('--fan-knots', type=float, default=None, metavar='KN',
                   help='the fan\'s speed in those bags (required with --fan)')
    g.add_argument('--fan-start', type=float, default=None, metavar='S',
                   help='when the fan came on, s from the first IMU sample (required with '
                        '--fan)')
    g.add_argument('--fan-offset', type=float, default=0.0, metavar='M',
                   help='the vehicle\'s distance from the jet\'s axis (default 0)')
    parser.add_argument('--report', default=None, metavar='DIR',
                        help='write DIR/identification.md with plots')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')


def main(args):
    from bicopter_bags.errors import BagError
    from bicopter_common.params import ConfigError
    from bicopter_sim.vehicle import check_params, write_profile
    import yaml

    from bicopter_tools.identification.identify import (
        identify, identify_disturbance, imu_parameters, plant_parameters, profile_comments)
    from bicopter_tools.identification.report import parameter_table, write_report
    out = Path(args.output)
    if out.suffix not in ('.yaml', '.yml'):
        print(f'error: -o {out}: a vehicle profile file ends in .yaml', file=sys.stderr)
        return 2
    for name, value, low, high in (('--segment', args.segment, 0.05, 60.0),
                                   ('--tolerance', args.tolerance, 1e-4, 1.0)):
        if not low <= value <= high:
            print(f'error: {name} {value:g} is outside {low:g}…{high:g}', file=sys.stderr)
            return 2
    if args.fan and (args.fan_knots is None or args.fan_start is None):
        print('error: --fan needs --fan-knots and --fan-start', file=sys.stderr)
        return 2
    say = (lambda text: None) if args.quiet else (lambda text: print(text, flush=True))
    try:
        ident = identify(args.bags, args.base, args.fit, args.segment, args.tolerance,
                         delay=args.delay, start_s=args.start, end_s=args.end, progress=say)
        if args.fan:
            identify_disturbance(ident, args.fan, args.fan_knots, args.fan_start,
                                 args.fan_offset, delay=args.delay, progress=say)
    except (BagError, ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    reason = check_params(ident.vehicle)
    if reason:
        print(f'error: the fitted vehicle is not physical ({reason}); check the rig and the IMU '
              'mounting, or fit the three inertias together (--fit)', file=sys.stderr)
        return 1
    header, comments, order = profile_comments(ident)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_profile(ident.vehicle, out, header, comments, order)
    imu_path = out.with_name(f'{out.stem}.imu.yaml')
    imu_path.write_text('# bicopter identify: the MPU6050\'s noise at rest (imu node '
                        'parameters)\n' + yaml.safe_dump(imu_parameters(ident),
                                                         sort_keys=False))
    plant = plant_parameters(ident)
    if plant is not None:
        plant_path = out.with_name(f'{out.stem}.plant.yaml')
        plant_path.write_text('# bicopter identify: the fan jet\'s intensities (plant node '
                              'parameters; docs/identification.md)\n'
                              + yaml.safe_dump(plant, sort_keys=False))
        d = ident.disturbance
        print(f'fan at {d.wind_knots:g} kn: jet intensity at the hubs {d.jet_intensity:.3f} '
              f'(95 % {d.interval["jet_intensity"][0]:.3f}…{d.interval["jet_intensity"][1]:.3f}), '
              f'at the centre {d.intensity:.3f} ({d.interval["intensity"][0]:.3f}…'
              f'{d.interval["intensity"][1]:.3f}); wrote {plant_path}')
    print(parameter_table(ident))
    identified = [e.name for e in ident.fit.estimates if e.identifiable]
    print(f'identified {len(identified)} of {len(ident.fit.estimates)}: '
          f'{", ".join(identified) or "none"}')
    print(f'wrote {out} (bicopter launch … / -p profile:={out}, bicopter autotune --profile '
          f'{out}) and {imu_path}')
    if args.report:
        md = write_report(ident, args.report, out)
        print(f'wrote {md}')
    return 0
