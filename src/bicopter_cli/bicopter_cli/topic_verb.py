"""``bicopter topic list|info|echo|hz``: ``ros2 topic`` on rclpy's graph API.

``echo`` and ``hz`` subscribe with a QoS that matches the topic's publishers (best effort as soon
as one publisher is, so sensor topics are heard), find the type from the graph when it is not
given, and answer an unknown topic with the list of topics that exist.
"""

import math
import sys
import time

from bicopter_common.msgtypes import message_class, qos_matching_publishers

from .node_verb import DEFAULT_SPIN_TIME, CliNode, absolute, not_found

HELP = 'list, inspect, print or time the topics of the running graph (`ros2 topic`)'

#: Seconds ``echo`` and ``hz`` wait for a publisher: a graph starting on a busy machine takes
#: tens of seconds (ros2 waits until Ctrl-C).
TOPIC_TIMEOUT = 60.0


def add_arguments(parser):
    sub = parser.add_subparsers(dest='topic_verb', metavar='{list,info,echo,hz}')
    p = sub.add_parser('list', help='list the topics of the graph')
    p.add_argument('-t', '--show-types', action='store_true', help='print each topic\'s type')
    p.add_argument('-c', '--count-topics', action='store_true', help='print only the count')
    p.add_argument('-a', '--include-hidden-topics', action='store_true')
    p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_TIME,
                   help='at most this many seconds waiting for the graph to settle '
                        '(default %(default)s)')
    p = sub.add_parser('info', help='type and publisher/subscriber counts of a topic')
    p.add_argument('topic_name')
    p.add_argument('-v', '--verbose', action='store_true', help='list every endpoint and QoS')
    p.add_argument('--spin-time', type=float, default=DEFAULT_SPIN_TIME,
                   help='at most this many seconds waiting for the topic and the graph to '
                        'settle (default %(default)s)')
    p = sub.add_parser('echo', help='print the messages of a topic as YAML')
    p.add_argument('topic_name')
    p.add_argument('message_type', nargs='?', help='e.g. sensor_msgs/msg/Imu (default: from '
                   'the graph)')
    p.add_argument('--once', action='store_true', help='print one message and exit')
    p.add_argument('-n', '--times', type=int, help='print this many messages and exit')
    p.add_argument('--field', help='print only this field, e.g. header.stamp')
    p.add_argument('--no-arr', action='store_true', help='do not print array fields')
    p.add_argument('--no-str', action='store_true', help='do not print string fields')
    p.add_argument('-l', '--truncate-length', type=int, default=128,
                   help='cut arrays and strings longer than this (default %(default)s)')
    p.add_argument('-f', '--full-length', action='store_true', help='do not cut anything')
    p.add_argument('--flow-style', action='store_true', help='YAML flow style')
    p.add_argument('--qos-reliability', choices=['reliable', 'best_effort'],
                   help='override the QoS chosen from the publishers')
    p.add_argument('--timeout', type=float, default=TOPIC_TIMEOUT,
                   help='seconds to wait for a publisher of the topic (default %(default)s)')
    p = sub.add_parser('hz', help='print the publishing rate of a topic')
    p.add_argument('topic_name')
    p.add_argument('-w', '--window', type=int, default=10000,
                   help='number of intervals to average over (default %(default)s)')
    p.add_argument('--duration', type=float,
                   help='stop this many seconds after the first message (default: until '
                        'Ctrl-C)')
    p.add_argument('--timeout', type=float, default=TOPIC_TIMEOUT,
                   help='seconds to wait for a publisher of the topic, and again for its first '
                        'message (default %(default)s)')


def main(args):
    if args.topic_verb is None:
        print('usage: bicopter topic {list,info,echo,hz} …', file=sys.stderr)
        return 2
    with CliNode() as cli:
        try:
            return globals()[f'_{args.topic_verb}'](cli, args)
        except (LookupError, ValueError, AttributeError) as exc:
            print(exc, file=sys.stderr)
            return 1


def _list(cli, args):
    cli.settle(args.spin_time)
    topics = cli.topics(args.include_hidden_topics)
    if args.count_topics:
        print(len(topics))
        return 0
    for name in sorted(topics):
        print(name + (f' [{", ".join(topics[name])}]' if args.show_types else ''))
    return 0


def resolve_topic(cli, name, timeout, publisher=True):
    """``(absolute name, type name)`` once the topic has a publisher (with ``publisher``, else
    any endpoint), waiting up to ``timeout`` s; a LookupError listing what exists after that. A
    topic appears with its first endpoint, perhaps a subscription, and echo and hz choose their
    QoS from the publishers. A graph that settles without the topic may still be starting, so
    that only prints one line (the topics like it) and the wait goes on."""
    topic = absolute(name)
    end = time.monotonic() + timeout
    if publisher:
        def present():
            return cli.node.get_publishers_info_by_topic(topic)
    else:
        def present():
            return cli.topics(True).get(topic)
    if not cli.appear(present, timeout):
        left = end - time.monotonic()
        if left > 0:
            print(not_found(f'Waiting up to {left:.0f} s for', topic, sorted(cli.topics())),
                  file=sys.stderr, flush=True)
            cli.wait_until(present, left)
    types = cli.topics(True).get(topic)
    if not types:
        raise LookupError(not_found('Unknown topic', topic, sorted(cli.topics())))
    if not present():
        raise LookupError(f"Topic '{topic}' has no publisher (waited {timeout:g} s)")
    if len(types) > 1:
        raise LookupError(f"Topic '{topic}' has several types ({', '.join(types)}); "
                          'give one as the message_type argument')
    return topic, types[0]


def _info(cli, args):
    topic, type_name = resolve_topic(cli, args.topic_name, args.spin_time, publisher=False)
    cli.settle(args.spin_time)  # count the endpoints once every one is known
    pubs = cli.node.get_publishers_info_by_topic(topic)
    subs = cli.node.get_subscriptions_info_by_topic(topic)
    print(f'Type: {type_name}')
    print(f'Publisher count: {len(pubs)}')
    if args.verbose:
        _endpoints(pubs)
    print(f'Subscription count: {len(subs)}')
    if args.verbose:
        _endpoints(subs)
    return 0


def _endpoints(infos):
    for i in infos:
        q = i.qos_profile
        print(f'  Node name: {i.node_name}\n  Node namespace: {i.node_namespace}\n'
              f'  Endpoint type: {i.endpoint_type.name}\n'
              f'  Reliability: {q.reliability.name}\n  Durability: {q.durability.name}\n'
              f'  History (Depth): {q.history.name} ({q.depth})\n')


def subscription_qos(cli, topic, reliability=None, depth=10):
    """QoS for listening to ``topic``: matched to its publishers unless overridden."""
    from rclpy.qos import ReliabilityPolicy
    qos = qos_matching_publishers(cli.node.get_publishers_info_by_topic(topic), depth)
    if reliability:
        qos.reliability = ReliabilityPolicy.__members__[reliability.upper()]
    return qos


def _echo(cli, args):
    from .introspection import field_of, message_to_yaml, value_to_yaml  # numpy, yaml
    if args.message_type:
        topic = absolute(args.topic_name)
        cls = message_class(args.message_type)
        cli.wait_until(lambda: cli.node.get_publishers_info_by_topic(topic), args.timeout)
    else:
        topic, type_name = resolve_topic(cli, args.topic_name, args.timeout)
        cls = message_class(type_name)
    limit = 1 if args.once else args.times
    truncate = None if args.full_length else args.truncate_length
    if args.field:
        field_of(cls(), args.field)  # an unknown field is an error before anything arrives
    printed = [0]

    def show(msg):
        if limit is not None and printed[0] >= limit:
            return
        if args.field:
            text = value_to_yaml(field_of(msg, args.field), truncate)
        else:
            text = message_to_yaml(msg, truncate, args.no_arr, args.no_str, args.flow_style)
        sys.stdout.write(text + '---\n')
        sys.stdout.flush()
        printed[0] += 1

    cli.node.create_subscription(cls, topic, show,
                                 subscription_qos(cli, topic, args.qos_reliability))
    while limit is None or printed[0] < limit:
        cli.spin(0.1)
    return 0


class RateMeter:
    """Intervals between arrivals over a window: what ``ros2 topic hz`` prints."""

    def __init__(self, window):
        self.window = window
        self.last = None
        self.intervals = []

    def tick(self, now):
        if self.last is not None:
            self.intervals.append(now - self.last)
            if len(self.intervals) > self.window:
                del self.intervals[:len(self.intervals) - self.window]
        self.last = now

    def report(self):
        """The two lines ros2 prints, or None before two messages arrived."""
        n = len(self.intervals)
        if n == 0:
            return None
        mean = sum(self.intervals) / n
        std = math.sqrt(sum((d - mean) ** 2 for d in self.intervals) / n)
        rate = 1.0 / mean if mean > 0 else float('inf')
        return (f'average rate: {rate:.3f}\n\tmin: {min(self.intervals):.3f}s '
                f'max: {max(self.intervals):.3f}s std dev: {std:.5f}s window: {n}')


def _hz(cli, args):
    topic, type_name = resolve_topic(cli, args.topic_name, args.timeout)
    meter = RateMeter(args.window)
    cli.node.create_subscription(message_class(type_name), topic,
                                 lambda _raw: meter.tick(time.monotonic()),
                                 subscription_qos(cli, topic, depth=100), raw=True)
    # a publisher of a starting graph may not send yet: the duration runs from the first message
    if not cli.wait_until(lambda: meter.last is not None, args.timeout):
        raise LookupError(f"No message on '{topic}' in {args.timeout:g} s")
    start = time.monotonic()
    next_report = start + 1.0
    while args.duration is None or time.monotonic() - start < args.duration:
        cli.spin(0.01)
        if time.monotonic() >= next_report:
            next_report += 1.0
            text = meter.report()
            print(text if text else 'no new messages', flush=True)
    return 0
