"""``bicopter launch --record`` in lockstep: the plant waits for the recorder, so the bag holds
every loop topic and the ground truth from sim time 0 and nothing the recorder missed (issue 13:
under load the launcher started anyway after 20 s and the loop topics began at 0.22–0.48 s; the
ground truth, best effort then, lost 8 of 181 at load ≈ 8)."""

from bicopter_bags.info import bag_info
from bicopter_bags.reader import deserializer, iter_messages, open_bag
from bicopter_bringup.launcher import launch
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401

LOOP = ['/sim/state', '/imu/data_raw', '/imu/data', '/attitude', '/control/roll',
        '/control/pitch', '/control/yaw', '/actuators/command']


def test_lockstep_recording_starts_at_zero(ros_graph, tmp_path):  # noqa: F811
    lines = []
    result = launch('testbed', duration=0.5, clock='lockstep', record=tmp_path / 'bags',
                    domain_id=ros_graph.domain_id, log_dir=tmp_path / 'logs',
                    echo=lines.append, rmse_skip=0.1)
    assert result.ok, '\n'.join(lines)
    assert not any('anyway' in line for line in lines), lines
    (bag,) = (tmp_path / 'bags').iterdir()
    info = bag_info(bag)
    assert not set(LOOP) & set(info['before']), info['before']  # nothing before subscribing
    assert not set(LOOP) & set(info['missed']), info['missed']
    first = {}
    with open_bag(bag) as reader:
        decode = deserializer(reader)
        for conn, _, raw in iter_messages(reader, set(LOOP)):
            if conn.topic not in first:
                stamp = decode(raw, conn).header.stamp
                first[conn.topic] = stamp.sec * 10**9 + stamp.nanosec
    assert first == {topic: 0 for topic in LOOP}
