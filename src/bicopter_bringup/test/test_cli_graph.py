"""``bicopter param|topic|node`` against a real node process (not one of ours: a plain rclpy node)."""

import os
import sys

import pytest

from bicopter_common.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_bringup.cli.main import main as cli_main
from bicopter_bringup.cli.param_verb import coerce, file_parameters
from bicopter_bringup.cli.topic_verb import RateMeter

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


def run(capsys, *argv):
    capsys.readouterr()
    rc = cli_main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_param_verbs(talker, capsys, tmp_path):
    rc, out, _ = run(capsys, 'param', 'list', 'talker', '--param-type')
    assert rc == 0 and 'gain (type: double)' in out and 'pid.kp' in out
    assert run(capsys, 'param', 'get', '/talker', 'gain')[1] == 'Double value is: 1.5\n'
    # an integer typed for a double is converted, not refused
    rc, out, err = run(capsys, 'param', 'set', 'talker', 'gain', '3')
    assert (rc, out) == (0, 'Set parameter successful\n'), err
    assert run(capsys, 'param', 'get', 'talker', 'gain', '--hide-type')[1] == '3.0\n'
    # rejections print the node's reason
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'gain', '30')
    assert rc == 1 and 'out of range' in err
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'label', 'bad')
    assert rc == 1 and 'label must not be bad' in err
    rc, _, err = run(capsys, 'param', 'set', 'talker', 'count', '2.5')  # lossy: not converted
    assert rc == 1 and 'type' in err.lower()
    # dump → edit → load round trip, nested names as ros2 writes them
    dump = tmp_path / 'talker.yaml'
    assert run(capsys, 'param', 'dump', 'talker', '-o', str(dump))[0] == 0
    text = dump.read_text()
    assert '/talker:' in text and 'ros__parameters' in text and 'kp: 2.0' in text
    dump.write_text(text.replace('kp: 2.0', 'kp: 4'))
    rc, out, err = run(capsys, 'param', 'load', 'talker', str(dump))
    assert rc == 0, err
    assert 'Set parameter pid.kp successful' in out
    assert run(capsys, 'param', 'get', 'talker', 'pid.kp')[1] == 'Double value is: 4.0\n'
    rc, _, err = run(capsys, 'param', 'get', 'nobody', 'x', '--timeout', '1')
    assert rc == 1 and 'Node not found' in err


def test_topic_and_node_verbs(talker, capsys):
    rc, out, _ = run(capsys, 'node', 'list')
    assert rc == 0 and '/talker' in out.split() and '_bicopter_cli' not in out
    rc, out, _ = run(capsys, 'topic', 'list', '-t', '--spin-time', '2')
    assert '/chatter [std_msgs/msg/String]' in out
    assert '/imu/data_raw [sensor_msgs/msg/Imu]' in out
    # best-effort publisher: echo must pick a matching QoS to hear it
    rc, out, _ = run(capsys, 'topic', 'echo', 'imu/data_raw', '--once')
    assert rc == 0
    assert 'frame_id: imu_link' in out and 'z: 9.81' in out and out.endswith('---\n')
    rc, out, _ = run(capsys, 'topic', 'echo', '/chatter', '-n', '2', '--field', 'data')
    assert out == 'hi\n---\nhi\n---\n'
    rc, out, _ = run(capsys, 'topic', 'hz', 'chatter', '--duration', '2.2')
    assert 'average rate:' in out and 'std dev:' in out
    rate = float(out.split('average rate:')[-1].split()[0])
    assert 25 < rate < 75  # published at 50 Hz; a loaded machine jitters
    rc, _, err = run(capsys, 'topic', 'echo', 'no_such_topic', '--timeout', '3')
    assert rc == 1 and "Unknown topic '/no_such_topic'" in err and '/chatter' in err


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
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
