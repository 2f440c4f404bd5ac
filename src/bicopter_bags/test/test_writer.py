"""Bag writer, reader and info on files written here (no ROS graph), checked against the real
readers: rosbags' rosbag2 reader, mcap's own reader and its ROS 2 decoder."""

import shutil

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String
import yaml

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info, format_info
from bicopter_bags.reader import check_topics, open_bag
from bicopter_bags.recorder import Recording, TopicSelector, unique_bag_path
from bicopter_common.msgtypes import message_definition

@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_written_bag_reads_back_with_definitions(tmp_path, storage, write_bag, read_all):
    write_bag(tmp_path / 'bag', storage)
    msgs = read_all(tmp_path / 'bag')
    chatter = [m for m in msgs if m[0] == '/chatter']
    imu = [m for m in msgs if m[0] == '/imu/data_raw']
    assert [m[2].data for m in chatter] == [f'm{i}' for i in range(100)]
    assert len(imu) == 50 and imu[0][2].linear_acceleration.z == 9.81
    with open_bag(tmp_path / 'bag') as bag:
        conn = next(c for c in bag.connections if c.topic == '/imu/data_raw')
        assert conn.msgdef.startswith('std_msgs/Header header')
        assert 'MSG: geometry_msgs/Quaternion' in conn.msgdef
        chat = next(c for c in bag.connections if c.topic == '/chatter')
        assert chat.offered_qos[0]['reliability'] == 'reliable'
    info = bag_info(tmp_path / 'bag')
    assert info['message_count'] == 150 and info['storage'] == storage
    assert info['duration_ns'] == 990_000_001
    text = format_info(info)
    assert 'Topic: /chatter | Type: std_msgs/msg/String | Count: 100' in text
    assert 'Storage id:        ' + storage in text


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_rosbags_reads_the_bag_as_rosbag2_jazzy(tmp_path, storage, write_bag, read_all):
    """The reference reader: rosbags' rosbag2 Reader and its Jazzy typestore."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    write_bag(tmp_path / 'bag', storage)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == 150
        assert {c.topic: c.msgcount for c in reader.connections} == {'/chatter': 100,
                                                                    '/imu/data_raw': 50}
        chat = next(c for c in reader.connections if c.topic == '/chatter')
        assert chat.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
        texts = [store.deserialize_cdr(raw, c.msgtype).data
                 for c, _, raw in reader.messages([chat])]
    assert texts == [f'm{i}' for i in range(100)]
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert list(info) == ['version', 'storage_identifier', 'duration', 'starting_time',
                          'message_count', 'topics_with_message_count', 'compression_format',
                          'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                          'ros_distro']
    assert info['version'] == 9 and info['ros_distro'] == 'jazzy'


def test_mcap_decodes_with_mcap_ros2(tmp_path, write_bag, read_all):
    """mcap's own reader with its ROS 2 decoder (what Foxglove-style tools use)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    write_bag(tmp_path / 'bag')
    with open(tmp_path / 'bag' / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        decoded = [(c.topic, m.sequence, d) for _, c, m, d in reader.iter_decoded_messages()]
        summary = reader.get_summary()
        metadata = {m.name for m in reader.iter_metadata()}
    chatter = [(seq, d.data) for t, seq, d in decoded if t == '/chatter']
    assert chatter == [(i + 1, f'm{i}') for i in range(100)]  # publisher sequence numbers
    imu = [d for t, _, d in decoded if t == '/imu/data_raw']
    assert len(imu) == 50 and imu[0].linear_acceleration.z == pytest.approx(9.81)
    assert summary.statistics.message_count == 150
    assert 'rosbag2' in metadata


def test_mcap_is_readable_after_every_flush(tmp_path, write_bag, read_all):
    """What a SIGKILL leaves: the file as of the last flush, readable without repair."""
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory
    writer = write_bag(tmp_path / 'bag', n=60, flush_every=25, close=False)  # 50 flushed
    snapshot = tmp_path / 'killed'
    shutil.copytree(tmp_path / 'bag', snapshot)  # the disk right now; 10 messages pending
    writer.close()
    msgs = read_all(snapshot)
    assert [m[2].data for m in msgs if m[0] == '/chatter'] == [f'm{i}' for i in range(50)]
    info = bag_info(snapshot)
    assert info['message_count'] == 50 + 20 and not info['finished']  # imu from message 30
    assert 'unfinished' in format_info(info) and 'bag repair' in format_info(info)
    with open(snapshot / 'bag.mcap', 'rb') as f:  # mcap's reader streams it as well
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        count = 0
        try:
            for _ in reader.iter_decoded_messages(log_time_order=False):
                count += 1
        except Exception as exc:  # the stream simply ends after the last flushed chunk
            assert type(exc).__name__ == 'EndOfFile', exc
    assert count == 70


def test_info_counts_the_file_not_a_stale_metadata_yaml(tmp_path, write_bag, read_all):
    """A recorder killed between writing a chunk and metadata.yaml: ``bag info`` shows what is
    in the file (issue 14: 42 080 shown vs 45 303 in the file)."""
    writer = write_bag(tmp_path / 'bag', n=40, flush_every=20, close=False)
    stale = (tmp_path / 'bag' / 'metadata.yaml').read_text()  # as of the first flush
    writer.write(writer.topics['/chatter'], 3_000_000_000, serialize_message(String(data='x')))
    writer.flush()
    (tmp_path / 'bag' / 'metadata.yaml').write_text(stale)
    killed = tmp_path / 'killed'
    shutil.copytree(tmp_path / 'bag', killed)  # the disk as a kill leaves it: nobody holds it
    held = len(read_all(killed))
    info = bag_info(killed)
    assert info['message_count'] == held == 40 + 20 + 1
    assert 'metadata.yaml says' in format_info(info)
    counts = {t['name']: t['count'] for t in info['topics']}
    assert counts == {'/chatter': 41, '/imu/data_raw': 20}


def test_foreign_and_missing_files_get_one_line(tmp_path, write_bag, read_all):
    junk = tmp_path / 'notes.mcap'
    junk.write_bytes(b'hello, this is not a bag')
    for path, pattern in [(junk, 'notes.mcap: not a ROS 2 MCAP file'),
                          (tmp_path / 'nope', 'nope: no such file'),
                          (tmp_path, 'not a rosbag2 bag')]:
        with pytest.raises(BagError, match=pattern) as err:
            bag_info(path)
        assert '\n' not in str(err.value)


def test_unknown_topic_lists_the_topics(tmp_path, write_bag, read_all):
    write_bag(tmp_path / 'bag', n=5)
    with open_bag(tmp_path / 'bag') as bag:
        with pytest.raises(BagError, match=r'no topic /nope.*topics: /chatter, /imu/data_raw'):
            check_topics(bag, ['/nope'])


def test_topic_selection():
    everything = TopicSelector()
    assert everything.wants('/imu/data_raw') and not everything.wants('/_hidden/x')
    chosen = TopicSelector(topics=['imu/data_raw'], regex='^/control/', exclude='terms')
    assert chosen.wants('/imu/data_raw') and chosen.wants('/control/roll')
    assert not chosen.wants('/control/roll/terms') and not chosen.wants('/sim/state')
    with pytest.raises(ValueError, match='bad regular expression'):
        TopicSelector(regex='(')


def test_recording_queues_messages_until_a_flush(tmp_path, write_bag, read_all):
    rec = Recording(tmp_path / 'bag', fsync=False,
                    custom_data=lambda: {'missed_messages': '{"/chatter": 2}'})
    topic = rec.add_topic('/chatter', 'std_msgs/msg/String',
                          *message_definition('std_msgs/msg/String'))
    for i in range(6):
        rec.write(topic, i, serialize_message(String(data=str(i))), i + 1)
    assert bag_info(tmp_path / 'bag')['message_count'] == 0  # queued, not on disk yet
    rec.flush()
    assert bag_info(tmp_path / 'bag')['message_count'] == 6 and rec.flushes == 1
    for i in range(6, 10):
        rec.write(topic, i, serialize_message(String(data=str(i))), i + 1)
    rec.close()
    info = bag_info(tmp_path / 'bag')
    assert info['message_count'] == 10 and info['finished']
    assert info['missed'] == {'/chatter': 2}
    assert 'Missed:            2 messages' in format_info(info)
    assert unique_bag_path(tmp_path, 'bag').name == 'bag_2'
