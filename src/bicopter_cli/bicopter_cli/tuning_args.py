"""Command-line arguments ``bicopter autotune`` and ``bicopter sweep`` share."""

from bicopter_tools.tuning.evaluation import BACKENDS, DEFAULT_BACKEND


def add_gains(parser, form_option=True):
    """``--gains``; ``form_option``: the verb has ``--form``, which picks the default preset."""
    default = ('testbed, or textbook with --form textbook' if form_option else 'testbed')
    parser.add_argument('--gains', default=None, metavar='FILE_OR_PRESET',
                        help='gain set: a ros2 params file with pid_roll/pid_pitch/pid_yaw '
                             'sections, or a preset of bicopter_control: testbed (the paper\'s '
                             'test-bed table = MultiWii 2.4 defaults), flight, textbook '
                             f'(default: {default})')


def add_run(parser, duration=14.0):
    g = parser.add_argument_group('runs')
    g.add_argument('--profile', default='default', help='vehicle profile (default: default)')
    g.add_argument('--mode', default='testbed', choices=('testbed', 'flight'),
                   help='the simulated rig: test-bed pivot or free flight (default %(default)s)')
    g.add_argument('--duration', type=float, default=duration,
                   help='sim seconds per run (default %(default)s)')
    g.add_argument('--wind-start', type=float, default=4.0,
                   help='fan switch-on time, s (default %(default)s)')
    g.add_argument('--measure-from', type=float, default=4.0,
                   help='start of the RMSE window, s (default %(default)s)')
    g.add_argument('--throttle', type=float, default=1650.0,
                   help='test bed: throttle µs (default %(default)s)')
    g.add_argument('--altitude', type=float, default=1.0,
                   help='flight: height the altitude hold keeps, m (default %(default)s)')
    g.add_argument('--estimator', choices=('node', 'truth'), default='node',
                   help="attitude the PIDs see: the attitude_estimator node's core on the "
                        'MPU6050 (default) or the true attitude')


def add_executor(parser):
    g = parser.add_argument_group('where the runs go')
    g.add_argument('--workers', type=int, default=None,
                   help='local processes (default: the CPUs this process may use; 1 = this '
                        'process)')
    g.add_argument('--ray', metavar='ADDRESS', default=None,
                   help="run on a Ray cluster: 'auto' (the cluster of this machine), "
                        "HOST:PORT, ray://HOST:10001, or 'local' (start one here)")
    g.add_argument('--ray-cpus', type=int, default=None,
                   help="CPUs of a 'local' Ray instance (default: all)")
    g.add_argument('--backend', choices=sorted(BACKENDS), default=DEFAULT_BACKEND,
                   help='closed-loop implementation (default %(default)s)')


def run_kwargs(args):
    return dict(profile=args.profile, mode=args.mode, duration=args.duration,
                wind_start=args.wind_start, measure_from=args.measure_from,
                throttle=args.throttle, altitude=args.altitude, estimator=args.estimator)


def load_gains(spec, form=None):
    """A GainSet from a preset name or a file; raises ConfigError with one line."""
    from pathlib import Path

    from bicopter_tools.tuning.gains import GainSet
    spec = spec or ('textbook' if form == 'textbook' else 'testbed')
    if not Path(spec).exists() and spec.replace('_', '').isalnum():
        gains = GainSet.preset(spec)
    else:
        gains = GainSet.load(spec)
    if form and gains.form != form:
        from bicopter_common.params import ConfigError
        raise ConfigError(f'{spec} holds {gains.form} gains, not {form}')
    return gains
