"""``bicopter replay BAG``: ``ros2 bag play`` with the ``replay`` node, in this process."""

import sys

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info
from bicopter_bags.lock import check_not_recorded
from bicopter_bags.replay import REFUSAL
from bicopter_common.run import main as run_main

HELP = 'play a bag back with its timing and /clock (`ros2 bag play`)'


def add_arguments(parser):
    parser.add_argument('bag', help='bag directory, .mcap or .db3 file')
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='speed factor')
    parser.add_argument('--start-offset', type=float, default=0.0,
                        help='seconds to skip from the start of the bag')
    parser.add_argument('--topics', nargs='+', default=[], help='replay only these topics')
    parser.add_argument('-l', '--loop', action='store_true', help='start again at the end')
    parser.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    parser.add_argument('--clock-frequency', type=float, default=100.0,
                        help='/clock rate in Hz (default %(default)s)')
    parser.add_argument('--include-recorded-clock', action='store_true',
                        help='also replay a /clock topic recorded in the bag')
    parser.add_argument('-d', '--delay', type=float, default=1.0,
                        help='seconds to wait for subscribers before playing')


def replay_ros_args(args):
    """The ``--ros-args`` that start the replay node as ``args`` ask."""
    params = {'bag': str(args.bag), 'rate': repr(float(args.rate)),
              'start_offset': repr(float(args.start_offset)),
              'loop': str(args.loop).lower(), 'clock': str(not args.no_clock).lower(),
              'clock_frequency': repr(float(args.clock_frequency)),
              'include_recorded_clock': str(args.include_recorded_clock).lower(),
              'delay': repr(float(args.delay))}
    if args.topics:
        params['topics'] = '[' + ','.join(args.topics) + ']'
    argv = ['--ros-args']
    for key, value in params.items():
        argv += ['-p', f'{key}:={value}']
    return argv


def main(args):
    try:
        bag_info(args.bag)  # a broken or recorded bag is one line here, before any node starts
        check_not_recorded(args.bag, REFUSAL)
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    return run_main(['bicopter_bags', 'replay', *replay_ros_args(args)])
