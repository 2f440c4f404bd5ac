"""On the loopback-only Fast DDS profile (bicopter_common.env) the recorder, the ground station
and ``bicopter topic echo`` started from another shell bind nothing but loopback and keep
working (issue 25: every process held UDP sockets on 0.0.0.0 and on eth0's address)."""

import json
import os
import re
import socket
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import Trigger

from bicopter_bags.reader import iter_messages, open_bag
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.qos import RELIABLE
from bicopter_common.sockets import process_sockets

# Publishes an attitude (Vector3Stamped, sensor QoS as the estimator does) at 50 Hz.
ATTITUDE = '''
import rclpy
from rclpy.node import Node
from geometry_msgs.msg import Vector3Stamped
from bicopter_common.qos import SENSOR
rclpy.init()
node = Node("attitude_source")
pub = node.create_publisher(Vector3Stamped, "attitude", SENSOR)
def tick():
    msg = Vector3Stamped()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.vector.x = 0.125
    pub.publish(msg)
node.create_timer(0.02, tick)
try:
    rclpy.spin(node)
except Exception:
    pass
'''


def another_shell(domain_id):
    """The environment of a new terminal: nothing of this test's ROS setup but the domain."""
    keep = ('PATH', 'HOME', 'LANG', 'TMPDIR', 'VIRTUAL_ENV')
    env = {k: v for k, v in os.environ.items() if k in keep}
    return {**env, 'ROS_DOMAIN_ID': str(domain_id)}


def not_loopback(pid):
    return [str(s) for s in process_sockets(pid) if not s.loopback]


def test_recorder_station_and_cli_work_on_loopback_only(ros_graph, tmp_path):  # noqa: F811
    probe = ros_graph.probe
    diags = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    source = ros_graph.start_command([sys.executable, '-c', ATTITUDE], label='attitude')
    recorder = ros_graph.start('bicopter_bags', 'recorder', '--ros-args',
                               '-p', f'output_dir:={tmp_path}', '-p', 'bag_name:=run',
                               '-p', 'topics:=[/attitude]')
    station = ros_graph.start('bicopter_ground_station', 'ground_station', '--ros-args',
                              '-p', 'port:=0', '-p', 'foxglove_port:=0')
    url = probe.wait_until(lambda: re.search(r'http://([\d.]+):(\d+)/', station.output()), 60,
                           what='the ground station to print its address')
    host, port = url.group(1), int(url.group(2))

    # bicopter topic echo, as a user types it in another terminal
    echo = subprocess.run([sys.executable, '-m', 'bicopter_cli.main', 'topic', 'echo',
                           '/attitude', '--once'], env=another_shell(ros_graph.domain_id),
                          capture_output=True, text=True, timeout=120)
    assert echo.returncode == 0 and 'x: 0.125' in echo.stdout, echo.stdout + echo.stderr

    # the page's stream carries the attitude
    tab = socket.create_connection((host, port), timeout=30)
    try:
        tab.sendall(f'GET /events?rate=10 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
        data = b''

        def attitude_shown():
            nonlocal data
            data += tab.recv(65536)
            frames = [json.loads(line[len(b'data: '):]) for line in data.split(b'\n')
                      if line.startswith(b'data: {"series"')]
            return any(f['series'].get('attitude') for f in frames)
        probe.wait_until(attitude_shown, 60, what='the attitude on the page')
    finally:
        tab.close()

    probe.wait_until(lambda: (tmp_path / 'run' / 'run.mcap').exists(), 60, what='the bag')

    def recorded_some():
        return any(s.name == 'recorder: recording' and
                   int({kv.key: kv.value for kv in s.values}.get('messages', 0)) > 0
                   for arr in diags for s in arr.status)
    probe.wait_until(recorded_some, 60, what='the recorder to take /attitude')
    for proc in (source, recorder, station):
        assert not_loopback(proc.pid) == [], (proc.argv, process_sockets(proc.pid))
    response = probe.call(Trigger, 'recorder/stop', Trigger.Request(), timeout=60)
    assert response.success, response.message
    with open_bag(tmp_path / 'run') as bag:
        recorded = [c.topic for c, _, _ in iter_messages(bag)]
    assert recorded and set(recorded) == {'/attitude'}


def test_topic_echo_binds_only_loopback(ros_graph):  # noqa: F811
    ros_graph.start_command([sys.executable, '-c', ATTITUDE], label='attitude')
    log = ros_graph.log_dir / 'echo.log'
    with open(log, 'wb') as out:
        echo = subprocess.Popen([sys.executable, '-m', 'bicopter_cli.main', 'topic',
                                 'echo', '/attitude'], env=another_shell(ros_graph.domain_id),
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        ros_graph.probe.wait_until(lambda: 'x: 0.125' in log.read_text(), 60,
                                   what='echo to print an attitude')
        assert process_sockets(echo.pid) and not_loopback(echo.pid) == []
    finally:
        echo.kill()
        echo.wait(30)
