"""A bag's YAML is hostile input: a ``metadata.yaml`` (or a channel's QoS text) that the YAML
loader chokes on gives one line naming the file, never a traceback (issue 25: a deeply nested
``metadata.yaml`` gave a 2 995-line ``RecursionError``)."""

import pytest

from bicopter_bags.errors import BagError
from bicopter_bags.info import bag_info
from bicopter_bags.metadata import MAX_METADATA_BYTES, MetadataError, parse_yaml, qos_list
from bicopter_bags.reader import open_bag
from bicopter_bags.repair import repair

NESTED = '[' * 100_000 + ']' * 100_000
HOSTILE = {
    'nested lists': NESTED,
    'nested mappings': 'rosbag2_bagfile_information: ' + '{a: ' * 50_000 + '1' + '}' * 50_000,
    'bad hex int': 'rosbag2_bagfile_information: {message_count: !!int 0x}',
    'bad boolean': 'rosbag2_bagfile_information: {ros_distro: !!bool maybe}',
    'bad date': 'rosbag2_bagfile_information: {ros_distro: !!timestamp 2001-02-30}',
    'syntax error': 'rosbag2_bagfile_information: {version: [9',
    'not a mapping': '- 1\n- 2\n',
    'empty': '',
    'wrong field type': 'rosbag2_bagfile_information: {ros_distro: [a, b]}',
    'aliases': ('a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n'
                'c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\n'
                'rosbag2_bagfile_information: {custom_data: {k: *c}}'),
}


def hostile_bag(tmp_path, write_bag, text):
    write_bag(tmp_path / 'bag', n=10)
    meta = tmp_path / 'bag' / 'metadata.yaml'
    if isinstance(text, bytes):
        meta.write_bytes(text)
    else:
        meta.write_text(text)
    return tmp_path / 'bag'


@pytest.mark.parametrize('text', list(HOSTILE.values()), ids=list(HOSTILE))
def test_unusable_metadata_is_one_line_naming_the_file(tmp_path, write_bag, read_all, text):
    bag = hostile_bag(tmp_path, write_bag, text)
    with pytest.raises(BagError) as err:
        bag_info(bag)
    message = str(err.value)
    assert '\n' not in message and len(message) < 400, message
    assert message.startswith(f'{bag / "metadata.yaml"}: ') and 'bag repair' in message


@pytest.mark.parametrize('text', [b'\xff\xfe\x00garbage' * 100, b'x' * (MAX_METADATA_BYTES + 1)],
                         ids=['random bytes', 'too large'])
def test_unreadable_metadata_bytes_are_one_line(tmp_path, write_bag, read_all, text):
    bag = hostile_bag(tmp_path, write_bag, text)
    with pytest.raises(BagError, match='metadata.yaml: (not UTF-8|larger than)') as err:
        bag_info(bag)
    assert '\n' not in str(err.value)


def test_repair_rewrites_unusable_metadata_from_the_file(tmp_path, write_bag, read_all):
    bag = hostile_bag(tmp_path, write_bag, NESTED)
    report = repair(bag)
    assert report.messages == 15 and 'nested too deeply' in str(report)
    info = bag_info(bag)
    assert info['message_count'] == 15 and info['ros_distro'] == 'jazzy'


def test_metadata_beside_a_bare_storage_file_is_optional(tmp_path, write_bag, read_all):
    """A storage file given on its own may sit in any directory: a metadata.yaml there that
    cannot be used is left out, the file is read."""
    bag = hostile_bag(tmp_path, write_bag, NESTED)
    assert bag_info(bag / 'bag.mcap')['message_count'] == 15
    assert len(read_all(bag / 'bag.mcap')) == 15


def test_loader_errors_become_one_metadata_error():
    for text in HOSTILE.values():
        try:
            parse_yaml(text)
        except MetadataError as exc:
            assert '\n' not in str(exc)
    assert parse_yaml('a: [1, 2]') == {'a': [1, 2]}


def test_hostile_qos_text_in_the_storage_file_is_left_out(tmp_path):
    """The offered QoS of each channel is YAML inside the MCAP file: a deeply nested one gives
    no QoS for that topic (replay then offers its default), not a crash."""
    from mcap.writer import Writer
    path = tmp_path / 'x.mcap'
    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        channel = writer.register_channel('/chatter', 'cdr', schema,
                                          metadata={'offered_qos_profiles': NESTED})
        writer.add_message(channel, log_time=1, data=b'\x00\x01\x00\x00\x02\x00\x00\x00a\x00',
                           publish_time=1)
        writer.finish()
    assert qos_list(NESTED) == [] and qos_list(None) == []
    with open_bag(path) as bag:
        assert [(c.topic, c.offered_qos, c.msgcount) for c in bag.connections] == \
            [('/chatter', [], 1)]
