"""Replay: the timeline core, and the ``replay`` node as a process (filter, offset, /clock)."""

import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from bicopter_bags.errors import BagError
from bicopter_bags.writer import BagWriter
from bicopter_bags.replay import BagSource, Timeline
from bicopter_common.msgtypes import message_definition
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE
from bicopter_common.stamps import from_sec, to_sec

START = 100 * 10**9  # bag time of the first message


def make_bag(path):
    """/chatter at 20 Hz for 1 s, /other, and a recorded /clock that must not be replayed."""
    w = BagWriter(path, fsync=False)
    reliable = [{'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
                 'durability': 'volatile'}]
    chatter = w.add_topic('/chatter', 'std_msgs/msg/String',
                          *message_definition('std_msgs/msg/String'), reliable)
    other = w.add_topic('/other', 'std_msgs/msg/String',
                        *message_definition('std_msgs/msg/String'), reliable)
    clock = w.add_topic('/clock', 'rosgraph_msgs/msg/Clock',
                        *message_definition('rosgraph_msgs/msg/Clock'), reliable)
    for i in range(20):
        t = START + i * 50_000_000
        w.write(chatter, t, serialize_message(String(data=str(i))))
        w.write(other, t, serialize_message(String(data='x')))
        w.write(clock, t, serialize_message(Clock(clock=from_sec(999.0))))
    w.close()
    return path


def test_timeline_maps_bag_time_to_wall_time():
    tl = Timeline(START, rate=2.0, start_offset=0.5, wall_start=10.0)
    assert tl.first_ns == START + 500_000_000
    assert tl.due(START + 500_000_000) == 10.0
    assert tl.due(START + 1_500_000_000) == pytest.approx(10.5)  # 1 s of bag at rate 2
    assert tl.bag_time(10.25) == START + 1_000_000_000
    with pytest.raises(ValueError, match='rate'):
        Timeline(START, rate=0.0)


def test_source_filters_topics_and_recorded_clock(tmp_path):
    bag = make_bag(tmp_path / 'bag')
    assert set(BagSource(bag).topics) == {'/chatter', '/other'}
    assert set(BagSource(bag, include_clock=True).topics) == {'/chatter', '/other', '/clock'}
    src = BagSource(bag, topics=['chatter'])
    msgs = list(src.messages(START + 500_000_000))
    assert [m[0] for m in msgs] == ['/chatter'] * 10 and src.duration_ns == 950_000_000
    with pytest.raises(BagError, match=r'no topic /nope.*topics: /chatter, /clock, /other'):
        BagSource(bag, topics=['/nope'])


def test_replay_node_publishes_with_filter_offset_and_clock(ros_graph, tmp_path):  # noqa: F811
    bag = make_bag(tmp_path / 'bag')
    probe = ros_graph.probe
    chatter = probe.collect(String, 'chatter', RELIABLE)
    other = probe.collect(String, 'other', RELIABLE)
    clock = probe.collect(Clock, '/clock', RELIABLE)
    proc = ros_graph.start('bicopter_bags', 'replay', '--ros-args', '-p', f'bag:={bag}',
                           '-p', 'topics:=[/chatter]', '-p', 'start_offset:=0.5',
                           '-p', 'rate:=2.0', '-p', 'delay:=0.0', '-p', 'wait_for_subscribers:=1')
    probe.wait_until(lambda: len(chatter) >= 10, timeout=30, what='10 replayed messages')
    probe.wait_until(lambda: not proc.alive(), timeout=30, what='replay to exit when done')
    assert proc.proc.returncode == 0, ros_graph.logs()
    assert [m.data for m in chatter] == [str(i) for i in range(10, 20)], ros_graph.logs()
    assert other == []
    times = [to_sec(c.clock) for c in clock]
    assert times, 'no /clock published'
    assert all(100.5 <= t <= 100.95 + 1e-9 for t in times)  # bag time, not the recorded 999 s
    assert times == sorted(times)


def test_replay_of_a_broken_bag_is_one_line(ros_graph, tmp_path):  # noqa: F811
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 20)
    proc = ros_graph.start('bicopter_bags', 'replay', '--ros-args', '-p', f'bag:={bad}')
    assert proc.proc.wait(30) == 2
    out = proc.output().strip()
    assert out.startswith('error: ') and 'bad.mcap' in out and 'Traceback' not in out


def test_replay_loops(ros_graph, tmp_path):  # noqa: F811
    bag = make_bag(tmp_path / 'bag')
    chatter = ros_graph.probe.collect(String, 'chatter', RELIABLE)
    proc = ros_graph.start('bicopter_bags', 'replay', '--ros-args', '-p', f'bag:={bag}',
                           '-p', 'topics:=[/chatter]', '-p', 'loop:=true', '-p', 'rate:=4.0',
                           '-p', 'clock:=false', '-p', 'delay:=0.0',
                           '-p', 'wait_for_subscribers:=1')
    ros_graph.probe.wait_until(lambda: len(chatter) >= 45, timeout=60, what='three passes')
    assert proc.alive()  # looping: not done
    # wait_for_subscribers: the replay starts once this subscription is matched, so nothing is
    # published before it listens
    assert [m.data for m in chatter[:45]] == [str(i % 20) for i in range(45)]
    assert proc.stop() == 0
