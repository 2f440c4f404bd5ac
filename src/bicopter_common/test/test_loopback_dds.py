"""DDS on loopback and shared memory only (issue 25: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
every process of the graph still held UDP sockets on 0.0.0.0 and on eth0's address). What
:func:`bicopter_common.env.ros_environment` gives a process, and what a node started with it
binds; discovery still reaches a participant with rmw's own LOCALHOST configuration."""

import os
import subprocess
import sys

from std_msgs.msg import String

from bicopter_common.env import (PROFILE, PROFILE_VARIABLE, RANGE_VARIABLE,
                                 loopback_profile_applies, ros_environment)
from bicopter_common.qos import RELIABLE
from bicopter_common.sockets import Socket, process_sockets

CLEAN = {'PATH': '/usr/bin:/bin'}

# Publishes "<name> <n>" on /chatter (reliable) at 20 Hz and prints whatever /echo brings.
PARTICIPANT = '''
import sys
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
from bicopter_common.qos import RELIABLE
rclpy.init()
node = Node(sys.argv[1])
pub = node.create_publisher(String, 'chatter', RELIABLE)
node.create_subscription(String, 'echo', lambda m: print('heard', m.data, flush=True), RELIABLE)
count = [0]
def tick():
    count[0] += 1
    pub.publish(String(data=f'{sys.argv[1]} {count[0]}'))
node.create_timer(0.05, tick)
try:
    rclpy.spin(node)
except Exception:
    pass
'''


def test_the_profile_replaces_localhost_unless_the_user_chose_otherwise():
    env = ros_environment(CLEAN)
    assert env[PROFILE_VARIABLE] == str(PROFILE) and PROFILE.is_file()
    assert env[RANGE_VARIABLE] == 'SYSTEM_DEFAULT'
    assert ros_environment({**CLEAN, RANGE_VARIABLE: 'LOCALHOST'})[PROFILE_VARIABLE] == \
        str(PROFILE)
    assert ros_environment(env) == env  # applying it twice changes nothing
    # the network switch, and the user's own choices, are kept
    subnet = ros_environment({**CLEAN, RANGE_VARIABLE: 'SUBNET'})
    assert subnet[RANGE_VARIABLE] == 'SUBNET' and PROFILE_VARIABLE not in subnet
    own = ros_environment({**CLEAN, PROFILE_VARIABLE: '/etc/my_dds.xml'})
    assert own[PROFILE_VARIABLE] == '/etc/my_dds.xml' and own[RANGE_VARIABLE] == 'LOCALHOST'
    cyclone = ros_environment({**CLEAN, 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'})
    assert PROFILE_VARIABLE not in cyclone and cyclone[RANGE_VARIABLE] == 'LOCALHOST'
    assert ros_environment({**CLEAN, 'ROS_DOMAIN_ID': '12'})['ROS_DOMAIN_ID'] == '12'
    assert not loopback_profile_applies({RANGE_VARIABLE: 'OFF'})


def test_profile_is_shipped_as_package_data():
    setup = (PROFILE.parent.parent / 'setup.py').read_text()
    assert PROFILE.name in setup and 'package_data' in setup


def test_socket_listing_tells_loopback_from_the_rest():
    assert Socket('udp', '127.0.0.1', 1).loopback and Socket('udp6', '::1', 1).loopback
    assert Socket('udp6', '::ffff:127.0.0.1', 1).loopback
    assert not Socket('udp', '0.0.0.0', 1).loopback
    assert not Socket('udp', '192.0.2.2', 1).loopback and not Socket('udp6', '::', 1).loopback
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
        assert Socket('udp', '127.0.0.1', port) in process_sockets(os.getpid())


def stock_localhost_env(domain_id):
    """What a user's own ``ros2`` in a shell with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST has:
    rmw_fastrtps's own configuration, none of ours."""
    env = ros_environment(domain_id=domain_id)
    env.pop(PROFILE_VARIABLE)
    env[RANGE_VARIABLE] = 'LOCALHOST'
    return env


def test_a_node_binds_only_loopback_and_still_meets_a_stock_participant(ros_graph):
    probe = ros_graph.probe
    chatter = probe.collect(String, 'chatter', RELIABLE)
    ours = ros_graph.start_command([sys.executable, '-c', PARTICIPANT, 'ours'], label='ours')
    probe.wait_until(lambda: any(m.data.startswith('ours') for m in chatter), 60,
                     what='a message from the node started with our environment')
    sockets = process_sockets(ours.pid)
    assert any(s.protocol == 'udp' for s in sockets), sockets
    assert [str(s) for s in sockets if not s.loopback] == [], sockets

    log = ros_graph.log_dir / 'stock.log'
    with open(log, 'wb') as out:
        stock = subprocess.Popen([sys.executable, '-c', PARTICIPANT, 'stock'],
                                 env=stock_localhost_env(ros_graph.domain_id), stdout=out,
                                 stderr=subprocess.STDOUT, start_new_session=True)
    try:
        probe.wait_until(lambda: any(m.data.startswith('stock') for m in chatter), 60,
                         what='a message from the stock LOCALHOST participant')
        pub = probe.node.create_publisher(String, 'echo', RELIABLE)
        probe.wait_until(lambda: pub.get_subscription_count() >= 2, 60,
                         what='both participants subscribed to /echo')
        pub.publish(String(data='from the probe'))
        probe.wait_until(lambda: 'heard from the probe' in log.read_text(), 60,
                         what='the stock participant to hear it')
        probe.wait_until(lambda: 'heard from the probe' in ours.output(), 60,
                         what='our node to hear it')
    finally:
        stock.kill()
        stock.wait(30)
