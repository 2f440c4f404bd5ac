"""Bag writer, reader errors, info and repair on files written here (no ROS graph)."""

import shutil

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from bicopter_bags.bagfile import (BagError, BagWriter, bag_info, check_topics, deserializer,
                                     format_info, iter_messages, open_bag, repair)
from bicopter_bags.recorder import Recording, TopicSelector, unique_bag_path
from bicopter_common.msgtypes import message_definition

QOS = [{'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
        'durability': 'volatile', 'deadline': {'sec': 0, 'nsec': 0},
        'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
        'avoid_ros_namespace_conventions': False}]


def write_bag(path, storage='mcap', n=100, flush_every=None, close=True):
    writer = BagWriter(path, storage)
    chatter = writer.add_topic('/chatter', 'std_msgs/msg/String',
                               *message_definition('std_msgs/msg/String'), QOS)
    imu = None
    for i in range(n):
        writer.write(chatter, 1_000_000_000 + i * 10_000_000,
                     serialize_message(String(data=f'm{i}')))
        if i == n // 2:  # a topic that appears while recording
            imu = writer.add_topic('/imu/data_raw', 'sensor_msgs/msg/Imu',
                                   *message_definition('sensor_msgs/msg/Imu'))
        if imu is not None:
            msg = Imu()
            msg.linear_acceleration.z = 9.81
            writer.write(imu, 1_000_000_000 + i * 10_000_000 + 1, serialize_message(msg))
        if flush_every and i % flush_every == flush_every - 1:
            writer.flush()
    if close:
        writer.close()
    return writer


def read_all(path):
    with open_bag(path) as reader:
        decode = deserializer(reader)
        return [(c.topic, t, decode(raw, c)) for c, t, raw in iter_messages(reader)]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_written_bag_reads_back_with_definitions(tmp_path, storage):
    write_bag(tmp_path / 'bag', storage)
    msgs = read_all(tmp_path / 'bag')
    chatter = [m for m in msgs if m[0] == '/chatter']
    imu = [m for m in msgs if m[0] == '/imu/data_raw']
    assert [m[2].data for m in chatter] == [f'm{i}' for i in range(100)]
    assert len(imu) == 50 and imu[0][2].linear_acceleration.z == 9.81
    with open_bag(tmp_path / 'bag') as reader:
        conn = next(c for c in reader.connections if c.topic == '/imu/data_raw')
        assert conn.msgdef.data.startswith('std_msgs/Header header')
        assert 'MSG: geometry_msgs/Quaternion' in conn.msgdef.data
        chat = next(c for c in reader.connections if c.topic == '/chatter')
        assert chat.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
    info = bag_info(tmp_path / 'bag')
    assert info['message_count'] == 150 and info['storage'] == storage
    assert info['duration_ns'] == 990_000_001
    text = format_info(info)
    assert 'Topic: /chatter | Type: std_msgs/msg/String | Count: 100' in text
    assert 'Storage id:        ' + storage in text


def test_mcap_is_complete_after_every_flush(tmp_path):
    """What a SIGKILL leaves: the file as of the last flush, readable without repair."""
    writer = write_bag(tmp_path / 'bag', n=60, flush_every=25, close=False)  # 50 flushed
    snapshot = tmp_path / 'killed'
    shutil.copytree(tmp_path / 'bag', snapshot)  # the disk right now; 10 messages pending
    writer.close()
    msgs = read_all(snapshot)
    assert len([m for m in msgs if m[0] == '/chatter']) == 50
    assert bag_info(snapshot)['message_count'] == 50 + 20  # imu from message 30 on


def test_repair_recovers_torn_file(tmp_path):
    write_bag(tmp_path / 'bag', n=100, flush_every=10)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])  # power loss in the middle of a chunk
    with pytest.raises(BagError, match=r'bag.mcap.*truncated.*bicopter bag repair'):
        read_all(mcap)
    report = repair(tmp_path / 'bag')
    assert report.messages > 30 and 'stopped at' in str(report)
    msgs = read_all(tmp_path / 'bag')
    chatter = [m[2].data for m in msgs if m[0] == '/chatter']
    assert chatter == [f'm{i}' for i in range(len(chatter))]  # a prefix, in order, intact
    assert (tmp_path / 'bag' / 'bag.mcap.orig').exists()
    assert bag_info(tmp_path / 'bag')['message_count'] == report.messages


def test_repair_rebuilds_missing_metadata(tmp_path):
    write_bag(tmp_path / 'bag', 'sqlite3', n=20)
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match='no metadata.yaml.*repair'):
        bag_info(tmp_path / 'bag')
    assert repair(tmp_path / 'bag').messages == 20 + 10
    assert bag_info(tmp_path / 'bag')['message_count'] == 30


def test_corrupt_chunk_is_not_trusted(tmp_path):
    write_bag(tmp_path / 'bag', n=100, flush_every=50)
    mcap = tmp_path / 'bag' / 'bag.mcap'
    data = bytearray(mcap.read_bytes())
    pos = data.rfind(b'm70')  # inside the second chunk
    data[pos:pos + 3] = b'XXX'
    mcap.write_bytes(bytes(data))
    with pytest.raises(BagError, match='bag: corrupt data.*checksum'):
        read_all(tmp_path / 'bag')
    report = repair(tmp_path / 'bag')
    assert 'CRC' in report.problem
    chatter = [m for m in read_all(tmp_path / 'bag') if m[0] == '/chatter']
    assert len(chatter) == 50


def test_foreign_and_missing_files_get_one_line(tmp_path):
    junk = tmp_path / 'notes.mcap'
    junk.write_bytes(b'hello, this is not a bag')
    for path, pattern in [(junk, 'notes.mcap: not a ROS 2 MCAP file'),
                          (tmp_path / 'nope', 'nope: no such file'),
                          (tmp_path, 'not a rosbag2 bag')]:
        with pytest.raises(BagError, match=pattern) as err:
            bag_info(path)
        assert '\n' not in str(err.value)
    with pytest.raises(BagError, match='not an MCAP file'):
        repair(junk)


def test_unknown_topic_lists_the_topics(tmp_path):
    write_bag(tmp_path / 'bag', n=5)
    with open_bag(tmp_path / 'bag') as reader:
        with pytest.raises(BagError, match=r'no topic /nope.*topics: /chatter, /imu/data_raw'):
            check_topics(reader, ['/nope'])


def test_topic_selection():
    everything = TopicSelector()
    assert everything.wants('/imu/data_raw') and not everything.wants('/_hidden/x')
    chosen = TopicSelector(topics=['imu/data_raw'], regex='^/control/', exclude='terms')
    assert chosen.wants('/imu/data_raw') and chosen.wants('/control/roll')
    assert not chosen.wants('/control/roll/terms') and not chosen.wants('/sim/state')
    with pytest.raises(ValueError, match='bad regular expression'):
        TopicSelector(regex='(')


def test_recording_flushes_on_schedule(tmp_path):
    now = [0.0]
    rec = Recording(tmp_path / 'bag', flush_interval=0.5, clock=lambda: now[0], fsync=False)
    topic = rec.add_topic('/chatter', 'std_msgs/msg/String',
                          *message_definition('std_msgs/msg/String'))
    for i in range(10):
        now[0] = i * 0.1
        rec.write(topic, i, serialize_message(String(data=str(i))))
    assert rec.flushes == 1  # at t = 0.5 s
    assert bag_info(tmp_path / 'bag')['message_count'] == 6
    rec.close()
    assert bag_info(tmp_path / 'bag')['message_count'] == 10
    assert unique_bag_path(tmp_path, 'bag').name == 'bag_2'


def test_long_recording_stops_rewriting_the_summary(tmp_path, monkeypatch):
    import bicopter_bags.bagfile as bagfile
    monkeypatch.setattr(bagfile, 'SUMMARY_REWRITE_LIMIT', 600)  # a few chunk indexes
    writer = write_bag(tmp_path / 'bag', n=100, flush_every=5, close=False)
    shutil.copytree(tmp_path / 'bag', tmp_path / 'killed')
    writer.close()
    assert len(read_all(tmp_path / 'bag')) == 150  # close writes the summary
    with pytest.raises(BagError, match='truncated or unfinished'):
        read_all(tmp_path / 'killed')
    assert repair(tmp_path / 'killed').messages == 150  # every flushed chunk is there
