"""``bicopter record [TOPIC …]``: ``ros2 bag record`` with the ``recorder`` node, in-process."""

import sys
from pathlib import Path

from bicopter_common.run import main as run_main

HELP = 'record topics to a rosbag2 bag (`ros2 bag record`); Ctrl-C closes the bag'


def add_arguments(parser):
    parser.add_argument('topics', nargs='*', help='topics to record (default: all); the bag '
                        'directory is -o')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic (default)')
    parser.add_argument('-e', '--regex', default='', help='record topics matching this regex')
    parser.add_argument('-x', '--exclude', default='', help='leave out topics matching this')
    parser.add_argument('-o', '--output', help='bag directory to create (default: '
                        'bags/bicopter_<UTC time>)')
    parser.add_argument('-s', '--storage', choices=['mcap', 'sqlite3'], default='mcap',
                        help='storage format of the bag (default %(default)s)')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='also record hidden topics (a name part starting with _)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='stamp messages with /clock time')
    parser.add_argument('--flush-interval', type=float, default=0.25,
                        help='seconds between flushes to disk (default %(default)s)')
    parser.add_argument('--start-paused', action='store_true',
                        help='wait for the recorder/start service before recording')


def recorder_ros_args(args):
    """The ``--ros-args`` that start the recorder node as ``args`` ask."""
    params = {'storage': args.storage, 'regex': args.regex, 'exclude': args.exclude,
              'include_hidden': str(args.include_hidden_topics).lower(),
              'use_sim_time': str(args.use_sim_time).lower(),
              'flush_interval': repr(float(args.flush_interval)),
              'autostart': str(not args.start_paused).lower()}
    if args.topics and not args.all:
        params['topics'] = '[' + ','.join(args.topics) + ']'
    if args.output:
        out = Path(args.output)
        params['output_dir'] = str(out.parent)
        params['bag_name'] = out.name
    argv = ['--ros-args']
    for key, value in params.items():
        argv += ['-p', f'{key}:={value}' if value != '' else f"{key}:=''"]
    return argv


def not_a_topic(name):
    """Why ``name`` cannot be a topic name (rclpy's rules), or '' when it can."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name
    try:
        validate_topic_name(name)
    except InvalidTopicNameException as exc:
        return str(exc).splitlines()[0].removeprefix('Invalid topic name: ').rstrip(':')
    return ''


def main(args):
    for name in args.topics:
        why = not_a_topic(name)
        if why:
            bag = f'{name}hover' if name.endswith('/') else name
            print(f'error: {name!r} is not a topic name ({why}); positional arguments are '
                  f'topics, as in ros2 bag record: name the bag directory with -o, e.g. -o {bag}',
                  file=sys.stderr)
            return 2
    if args.output and Path(args.output).exists():
        print(f'error: {args.output}: exists already, not overwriting', file=sys.stderr)
        return 1
    return run_main(['bicopter_bags', 'recorder', *recorder_ros_args(args)])
