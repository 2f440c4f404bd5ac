"""``bicopter msp budget|decode``: MSP poll-plan byte budgets, and offline re-decoding of the
bytes ``serial_bridge`` recorded on ``board/raw`` (docs/bridge.md)."""

import sys

HELP = 'MSP link budget of a poll plan; re-decode board/raw bytes from a bag'


def add_arguments(parser):
    from bicopter_msp.plan import PLAN_NAMES
    sub = parser.add_subparsers(dest='msp_verb', metavar='{budget,decode}')
    p = sub.add_parser('budget', help='bytes/s and frames/s of a poll plan on a UART, against '
                                      'the dialect\'s pace')
    p.add_argument('--plan', choices=sorted(PLAN_NAMES), default=None,
                   help='one plan (default all)')
    p.add_argument('--baud', type=int, default=115200,
                   help='serial line speed, bit/s (default %(default)s)')
    p.add_argument('--dialect', choices=('multiwii', 'betaflight'), default='multiwii',
                   help='MSP dialect of the board (default %(default)s)')
    p.add_argument('--rc-rate', type=float, default=25.0, help='SET_RAW_RC keep-alive (Hz)')
    p = sub.add_parser('decode', help='parse the MSP bytes of board/raw in a bag')
    p.add_argument('bag', help='bag directory, .mcap or .db3 file')
    p.add_argument('--topic', default='/board/raw',
                   help='topic of the recorded MSP bytes (default %(default)s)')
    p.add_argument('--dialect', choices=('multiwii', 'betaflight'), default='multiwii',
                   help='MSP dialect of the board (default %(default)s)')
    p.add_argument('--dump', action='store_true', help='print every decoded frame')


def _budget(args):
    from bicopter_msp.plan import PLANS, budget, plan_refusal
    plans = PLANS[args.dialect]
    names = [args.plan] if args.plan else sorted(plans)
    print(f'{args.dialect}: {args.baud} baud = {args.baud / 10:.0f} B/s each way; SET_RAW_RC '
          f'{args.rc_rate:g} Hz')
    print('| plan | board→host B/s | host→board B/s | link load | frames/s | of the pace | fits |')
    print('|---|---|---|---|---|---|---|')
    for name in names:
        b = budget(plans[name], args.dialect, args.baud, args.rc_rate)
        reason = plan_refusal(plans[name], args.dialect, args.baud, args.rc_rate)
        print(f'| {name} | {b["down"]:.0f} | {b["up"]:.0f} | {100 * b["load"]:.0f}% | '
              f'{b["frames"]:.0f} | {100 * b["frame_load"]:.0f}% of {b["pace"]:.0f} | '
              f'{reason or "yes"} |')
    return 0


def _decode(args):
    from bicopter_bags.errors import BagError
    from bicopter_bags.reader import check_topics, deserializer, iter_messages, open_bag
    from bicopter_msp import payloads as m
    from bicopter_msp.parser import StreamParser
    parser = StreamParser(max_payload=65535, timeout=None)  # bag time is not byte time
    counts = {}
    bad = 0
    try:
        with open_bag(args.bag) as reader:
            topic = args.topic if args.topic.startswith('/') else '/' + args.topic
            check_topics(reader, [topic])
            decode = deserializer(reader)
            t0 = None
            for conn, t_ns, raw in iter_messages(reader, [topic]):
                data = bytes(decode(raw, conn).data)
                t = t_ns * 1e-9
                t0 = t if t0 is None else t0
                for f in parser.feed(data, t):
                    name = m.NAMES.get(f.cmd, str(f.cmd)) + ('!' if f.is_error else '')
                    counts[name] = counts.get(name, 0) + 1
                    if args.dump:
                        try:
                            msg = None if f.is_error else m.decode(f, args.dialect)
                        except m.PayloadError as exc:
                            bad += 1
                            msg = f'undecodable: {exc}'
                        print(f'{t - t0:10.4f} {name:<12} {msg if msg is not None else ""}')
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    print('| frame | count |')
    print('|---|---|')
    for name, n in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f'| {name} | {n} |')
    print('parser:', ', '.join(f'{k} {v}' for k, v in parser.counts().items()),
          f'undecodable {bad}' if args.dump else '')
    return 0


def main(args):
    if args.msp_verb == 'budget':
        return _budget(args)
    if args.msp_verb == 'decode':
        return _decode(args)
    print('usage: bicopter msp {budget,decode} …', file=sys.stderr)
    return 2
