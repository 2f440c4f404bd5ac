"""Helpers of the bag tests: a small bag written with the writer, and reading one back."""

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from bicopter_bags.reader import deserializer, iter_messages, open_bag
from bicopter_bags.writer import BagWriter
from bicopter_common.msgtypes import message_definition

QOS = [{'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
        'durability': 'volatile', 'deadline': {'sec': 0, 'nsec': 0},
        'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
        'avoid_ros_namespace_conventions': False}]


def _write_bag(path, storage='mcap', n=100, flush_every=None, close=True):
    writer = BagWriter(path, storage)
    chatter = writer.add_topic('/chatter', 'std_msgs/msg/String',
                               *message_definition('std_msgs/msg/String'), QOS)
    imu = None
    for i in range(n):
        writer.write(chatter, 1_000_000_000 + i * 10_000_000,
                     serialize_message(String(data=f'm{i}')), i + 1)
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


def _read_all(path):
    with open_bag(path) as bag:
        decode = deserializer(bag)
        return [(c.topic, t, decode(raw, c)) for c, t, raw in iter_messages(bag)]



@pytest.fixture
def write_bag():
    """``write_bag(path, storage='mcap', n=100, flush_every=None, close=True)``: ``n`` messages
    on ``/chatter`` (sequence numbers 1…n) and, from message n/2 on, ``/imu/data_raw``."""
    return _write_bag


@pytest.fixture
def read_all():
    """``read_all(path)`` → ``[(topic, stamp ns, decoded message)]`` in time order."""
    return _read_all
