"""``bicopter bag info|repair|record|play``: ``ros2 bag`` for the project's bags (and others)."""

import json
import sys

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info, format_info
from bicopter_bags.repair import repair

from . import record_verb, replay_verb

HELP = 'inspect, repair, record or play rosbag2 bags (`ros2 bag info|record|play`)'


def add_arguments(parser):
    sub = parser.add_subparsers(dest='bag_verb', metavar='{info,repair,record,play}')
    p = sub.add_parser('info', help='what is in a bag, as ros2 bag info prints it')
    p.add_argument('bag', help='bag directory, .mcap or .db3 file')
    p.add_argument('--json', action='store_true', help='machine-readable output')
    p = sub.add_parser('repair', help='make a bag whole after a crash or SIGKILL')
    p.add_argument('bag', help='bag directory, .mcap or .db3 file')
    record_verb.add_arguments(sub.add_parser('record', help=record_verb.HELP))
    replay_verb.add_arguments(sub.add_parser('play', help=replay_verb.HELP))


def main(args):
    if args.bag_verb is None:
        print('usage: bicopter bag {info,repair,record,play} …', file=sys.stderr)
        return 2
    if args.bag_verb == 'record':
        return record_verb.main(args)
    if args.bag_verb == 'play':
        return replay_verb.main(args)
    try:
        if args.bag_verb == 'info':
            info = bag_info(args.bag)
            print(json.dumps(info, indent=2) if args.json else format_info(info))
        else:
            print(repair(args.bag))
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    return 0
