"""``bicopter param|topic|node`` against a real node process (not one of ours: a plain rclpy
node), and ``topic echo`` on every message type of docs/interfaces.md."""

import os
from pathlib import Path
import re
import sys
import time

import pytest
import yaml

from bicopter_cli.introspection import message_class, message_to_yaml
from bicopter_cli.main import main as cli_main
from bicopter_cli.node_verb import not_found
from bicopter_cli.param_verb import coerce, file_parameters
from bicopter_cli.topic_verb import RateMeter
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401

INTERFACES = Path(__file__).resolve().parents[3] / 'docs' / 'interfaces.md'

TALKER = '''
import rclpy
from rclpy.node import Node
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from bicopter_common.qos import RELIABLE, SENSOR
rclpy.init()
n = Node("talker")
n.declare_parameter("gain", 1.5, ParameterDescriptor(
    floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)]))
n.declare_parameter("label", "abc")
n.declare_parameter("count", 3)
n.declare_parameter("pid.kp", 2.0)
n.add_on_set_parameters_callback(lambda ps: SetParametersResult(
    successful=all(p.name != "label" or p.value != "bad" for p in ps),
    reason="label must not be bad"))
chatter = n.create_publisher(String, "chatter", RELIABLE)
imu = n.create_publisher(Imu, "imu/data_raw", SENSOR)
def tick():
    chatter.publish(String(data="hi"))
    m = Imu()
    m.header.frame_id = "imu_link"
    m.linear_acceleration.z = 9.81
    imu.publish(m)
n.create_timer(0.02, tick)
try:
    rclpy.spin(n)
except KeyboardInterrupt:
    pass
'''


@pytest.fixture
def talker(ros_graph, monkeypatch):  # noqa: F811
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_graph.domain_id))
    proc = ros_graph.start_command([sys.executable, '-c', TALKER], label='talker')
    ros_graph.probe.wait_until(
        lambda: ('talker', '/') in ros_graph.probe.node.get_node_names_and_namespaces(),
        timeout=30, what='the talker node')
    return proc


#: A deadline for a command's wait on the graph (service, topic): it returns as soon as the
#: condition holds, so a generous value only matters on a slow machine.
WAIT = ('--timeout', '60')


def run(capsys, *argv):
    capsys.readouterr()
    rc = cli_main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def until(capsys, accept, *argv, deadline=120.0):
    """Run a command again until ``accept(stdout)`` (it exited 0); its stdout."""
    end = time.monotonic() + deadline
    while True:
        rc, out, err = run(capsys, *argv)
        if rc == 0 and accept(out):
            return out
        assert time.monotonic() < end, f'{argv}: rc {rc}\n{out}\n{err}'


def test_param_verbs(talker, capsys, tmp_path):
    rc, out, _ = run(capsys, 'param', 'list', 'talker', '--param-type', *WAIT)
    assert rc == 0 and 'gain (type: double)' in out and 'pid.kp' in out
    assert run(capsys, 'param', 'get', '/talker', 'gain', *WAIT)[1] == 'Double value is: 1.5\n'
    # an integer typed for a double is converted, not refused
    rc, out, err = run(capsys, 'param', 'set', 'talker', 'gain', '3', *WAIT)
    assert (rc, out) == (0, 'Set parameter successful\n'), err
    assert run(capsys, 'param', 'get', 'talker', 'gain', '--hide-type', *WAIT)[1] == '3.0\n'
    # rejections print the node's reason
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'gain', '30', *WAIT)
    assert rc == 1 and 'out of range' in err
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'label', 'bad', *WAIT)
    assert rc == 1 and 'label must not be bad' in err
    # lossy: not converted
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'count', '2.5', *WAIT)
    assert rc == 1 and 'type' in err.lower()
    # dump → edit → load round trip, nested names as ros2 writes them
    dump = tmp_path / 'talker.yaml'
    assert run(capsys, 'param', 'dump', 'talker', '-o', str(dump), *WAIT)[0] == 0
    text = dump.read_text()
    assert '/talker:' in text and 'ros__parameters' in text and 'kp: 2.0' in text
    dump.write_text(text.replace('kp: 2.0', 'kp: 4'))
    rc, out, err = run(capsys, 'param', 'load', 'talker', str(dump), *WAIT)
    assert rc == 0, err
    assert 'Set parameter pid.kp successful' in out
    assert run(capsys, 'param', 'get', 'talker', 'pid.kp', *WAIT)[1] == 'Double value is: 4.0\n'
    rc, _, err = run(capsys, 'param', 'get', 'nobody', 'x', '--timeout', '1')
    assert rc == 1 and 'Node not found' in err
    # a misspelt node: answered once the graph settled without it, naming the near ones
    rc, _, err = run(capsys, 'param', 'get', 'talkr', 'gain', *WAIT)
    assert rc == 1 and err == 'Node not found: /talkr (like it: /talker)\n', err


def test_topic_and_node_verbs(talker, capsys):
    # discovery: each command is a fresh participant; repeat it until the graph shows up in it
    out = until(capsys, lambda out: '/talker' in out.split(), 'node', 'list')
    assert '_bicopter_cli' not in out
    out = until(capsys, lambda out: '/chatter [std_msgs/msg/String]' in out
                and '/imu/data_raw [sensor_msgs/msg/Imu]' in out, 'topic', 'list', '-t')
    # best-effort publisher: echo must pick a matching QoS to hear it
    rc, out, _ = run(capsys, 'topic', 'echo', 'imu/data_raw', '--once', *WAIT)
    assert rc == 0
    assert 'frame_id: imu_link' in out and 'z: 9.81' in out and out.endswith('---\n')
    rc, out, _ = run(capsys, 'topic', 'echo', '/chatter', '-n', '2', '--field', 'data', *WAIT)
    assert out == 'hi\n---\nhi\n---\n'
    # hz reports once two messages arrived (how fast is RateMeter's, below: no timing here)
    out = until(capsys, lambda out: 'average rate:' in out, 'topic', 'hz', 'chatter',
                '--duration', '2', *WAIT)
    assert 'std dev:' in out and float(out.split('average rate:')[-1].split()[0]) > 0
    rc, _, err = run(capsys, 'topic', 'echo', 'no_such_topic', '--timeout', '3')
    assert rc == 1 and 'Unknown topic: /no_such_topic' in err and '/chatter' in err


def test_not_found_names_the_near_names_or_all():
    names = ['/pid_pitch', '/pid_roll', '/pid_yaw', '/plant']
    assert not_found('Node not found', '/pid_rol', names) == \
        'Node not found: /pid_rol (like it: /pid_roll, /pid_yaw)'
    assert not_found('Node not found', '/x', names) == \
        'Node not found: /x (there are: /pid_pitch, /pid_roll, /pid_yaw, /plant)'
    assert not_found('Unknown topic', '/x', []) == 'Unknown topic: /x (there are: none)'


def test_coerce_never_loses_information():
    assert coerce(3, 3) == 3.0 and isinstance(coerce(3, 3), float)
    assert coerce(2.0, 2) == 2 and coerce(2.5, 2) == 2.5
    assert coerce(True, 3) is True  # a bool is not a number to convert
    assert coerce(5, 4, '05') == '05'
    assert coerce([1, 2.5], 8) == [1.0, 2.5]
    assert coerce([1, 2.5], 7) == [1, 2.5]


def test_params_file_sections():
    data = {'/**': {'ros__parameters': {'use_sim_time': True}},
            '/pid_roll': {'ros__parameters': {'kp': 1, 'limits': {'max': 2.0}}}}
    assert file_parameters(data, '/pid_roll') == [('use_sim_time', True), ('kp', 1),
                                                  ('limits.max', 2.0)]
    assert file_parameters(data, '/pid_roll', use_wildcard=False)[0] == ('kp', 1)
    with pytest.raises(ValueError, match='no section for /mixer'):
        file_parameters(data, '/mixer', use_wildcard=False)


def test_rate_meter():
    meter = RateMeter(window=3)
    assert meter.report() is None
    for t in (0.0, 0.1, 0.2, 0.3, 0.5):
        meter.tick(t)
    report = meter.report()
    assert report.startswith('average rate: 7.500')  # last 3 intervals 0.1, 0.1, 0.2
    assert 'min: 0.100s max: 0.200s' in report and 'window: 3' in report


def test_cli_uses_loopback_discovery():
    from bicopter_common.env import PROFILE
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(PROFILE)
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'


def interface_table_types():
    """The message types of docs/interfaces.md's table (services left out)."""
    rows = [line.split('|') for line in INTERFACES.read_text().splitlines()
            if line.startswith('| `')]
    types = {row[2].strip() for row in rows if row[5].strip() != 'service'}
    assert types and all(re.fullmatch(r'\w+/\w+', t) for t in types), types
    return sorted(types)


SCALARS = {'double': 1.5, 'float': 0.25, 'boolean': True, 'string': 'text', 'octet': b'\x01',
           'byte': b'\x02', 'char': 3}
INTEGERS = {f'{u}int{n}' for u in ('', 'u') for n in (8, 16, 32, 64)}


def filled(type_name):
    """A message of ``type_name`` with every field set (two elements in every sequence)."""
    msg = message_class(type_name)()
    for name, field_type in msg.get_fields_and_field_types().items():
        setattr(msg, name, sample(field_type))
    return msg


def sample(field_type):
    seq = re.fullmatch(r'sequence<(.+?)(, \d+)?>', field_type)
    if seq:
        return [sample(seq.group(1)), sample(seq.group(1))]
    fixed = re.fullmatch(r'(.+)\[(\d+)\]', field_type)
    if fixed:
        return [sample(fixed.group(1))] * int(fixed.group(2))
    if '/' in field_type:
        pkg, name = field_type.split('/')
        return filled(f'{pkg}/msg/{name}')
    base = re.sub(r'<=\d+$', '', field_type)
    if base in INTEGERS:
        return 7
    return SCALARS[base]


@pytest.mark.parametrize('type_name', interface_table_types())
def test_echo_prints_every_type_of_the_interface_table(type_name):
    """What a subscription delivers (serialized and back: rclpy gives ``array.array`` for
    ``float64[]``/``float32[]``/``uint8[]`` sequences, numpy arrays for fixed-size ones, bytes
    for octets) prints as YAML that parses back to the values sent."""
    from rclpy.serialization import deserialize_message, serialize_message
    cls = message_class(type_name.replace('/', '/msg/'))
    received = deserialize_message(serialize_message(filled(type_name.replace('/', '/msg/'))),
                                   cls)
    printed = yaml.safe_load(message_to_yaml(received))

    def check(value, field_type, path):
        seq = re.fullmatch(r'sequence<(.+?)(, \d+)?>|(.+)\[(\d+)\]', field_type)
        if seq:
            inner = seq.group(1) or seq.group(3)
            assert isinstance(value, list) and len(value) == (int(seq.group(4) or 0) or 2), path
            for i, item in enumerate(value):
                check(item, inner, f'{path}[{i}]')
        elif '/' in field_type:
            pkg, name = field_type.split('/')
            fields = message_class(f'{pkg}/msg/{name}').get_fields_and_field_types()
            assert list(value) == list(fields), path
            for key, sub in fields.items():
                check(value[key], sub, f'{path}.{key}')
        else:
            expected = sample(field_type)
            if isinstance(expected, bytes):
                expected = expected.decode('latin-1')
            assert value == pytest.approx(expected) if isinstance(expected, float) \
                else value == expected, (path, value, expected)

    check(printed, type_name, type_name)
