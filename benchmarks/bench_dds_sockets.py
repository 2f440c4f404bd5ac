"""Which Fast DDS configuration keeps a ROS process on loopback, and does discovery still work?

    .venv/bin/python benchmarks/bench_dds_sockets.py [--graph] [--timeout 30]

For each configuration a participant (a plain rclpy node publishing ``/chatter``) is started on a
private domain; printed are its sockets (UDP/TCP, and how many are not on a loopback address,
from /proc: ``bicopter_common.sockets``) and whether two listeners receive its messages within
``--timeout`` s: one on our environment (``ros_environment``: the loopback profile) and one with
rmw_fastrtps's stock ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (what a user's own ``ros2`` has
in a shell set up for local discovery). Nothing is sent beyond loopback: no configuration here
uses multicast discovery on a network interface.

``--graph`` also starts ``bicopter launch testbed`` (every node its own process, 8 s) twice,
with our environment and with rmw's stock LOCALHOST (a user profile file that configures
nothing turns ours off), and counts the sockets of each of its processes halfway through.
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from bicopter_common.env import PROFILE, PROFILE_VARIABLE, RANGE_VARIABLE, ros_environment
from bicopter_common.sockets import process_sockets
from bicopter_testing.harness import DomainLease

TALKER = '''
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
rclpy.init()
node = Node('talker')
pub = node.create_publisher(String, 'chatter', 10)
node.create_timer(0.05, lambda: pub.publish(String(data='x')))
print('READY', flush=True)
try:
    rclpy.spin(node)
except Exception:
    pass
'''

LISTENER = '''
import sys, time
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
rclpy.init()
node = Node('listener')
got = []
node.create_subscription(String, 'chatter', got.append, 10)
start = time.monotonic()
while not got and time.monotonic() - start < float(sys.argv[1]):
    rclpy.spin_once(node, timeout_sec=0.05)
print(f'{time.monotonic() - start:.2f}' if got else 'none')
'''

# A profile file of the user's that changes nothing (a participant profile that is not the
# default): ros_environment keeps it and LOCALHOST, which gives rmw_fastrtps's stock setup.
EMPTY_PROFILE = ('<?xml version="1.0" encoding="UTF-8" ?><dds xmlns="http://www.eprosima.com/'
                 'XMLSchemas/fastRTPS_Profiles"><profiles><participant profile_name="unused">'
                 '<rtps/></participant></profiles></dds>')


def configurations(domain_id, empty_profile):
    ours = ros_environment(domain_id=domain_id)
    stock = {**ours, RANGE_VARIABLE: 'LOCALHOST', PROFILE_VARIABLE: str(empty_profile)}
    return {
        'LOCALHOST, rmw_fastrtps stock': stock,
        'LOCALHOST + FASTDDS_BUILTIN_TRANSPORTS=SHM': {**stock,
                                                       'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'},
        'LOCALHOST + loopback profile': {**stock, PROFILE_VARIABLE: str(PROFILE)},
        'SYSTEM_DEFAULT + FASTDDS_BUILTIN_TRANSPORTS=SHM': {
            **stock, RANGE_VARIABLE: 'SYSTEM_DEFAULT', 'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'},
        'SYSTEM_DEFAULT + loopback profile (ours)': ours,
    }


def count(sockets):
    udp = sum(s.protocol.startswith('udp') for s in sockets)
    tcp = sum(s.protocol.startswith('tcp') for s in sockets)
    return udp, tcp, [str(s) for s in sockets if not s.loopback]


def listen(env, timeout):
    done = subprocess.run([sys.executable, '-c', LISTENER, str(timeout)], env=env,
                          capture_output=True, text=True, timeout=timeout + 60)
    lines = done.stdout.strip().splitlines()
    return f'{lines[-1]} s' if lines and lines[-1] != 'none' else 'NO'


def participants(args, configs, listeners):
    print(f'{"configuration":48} {"UDP":>4} {"TCP":>4} {"not loopback":>12}  '
          + '  '.join(f'{name:>14}' for name in listeners) + '  non-loopback sockets')
    for name, env in configs.items():
        talker = subprocess.Popen([sys.executable, '-c', TALKER], env=env, text=True,
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        try:
            talker.stdout.readline()
            time.sleep(1.0)  # the participant's sockets are all open once it runs
            udp, tcp, outside = count(process_sockets(talker.pid))
            heard = [listen(listener, args.timeout) for listener in listeners.values()]
        finally:
            talker.kill()
            talker.wait()
        print(f'{name:48} {udp:4d} {tcp:4d} {len(outside):12d}  '
              + '  '.join(f'{h:>14}' for h in heard) + '  ' + ' '.join(outside))


def descendants(pid):
    """Every process below ``pid`` (children, their children …)."""
    found, todo = [], [pid]
    while todo:
        parent = todo.pop()
        for task in Path(f'/proc/{parent}/task').glob('*'):
            try:
                children = [int(c) for c in (task / 'children').read_text().split()]
            except OSError:
                continue
            found += children
            todo += children
    return found


def graph(label, env, seconds=8.0):
    launcher = subprocess.Popen([sys.executable, '-m', 'bicopter_cli.main', 'launch',
                                 'testbed', '--duration', str(seconds)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in launcher.stdout:
            if line.startswith('graph running'):
                break
        time.sleep(seconds / 2)
        rows = []
        for pid in [launcher.pid] + descendants(launcher.pid):
            try:
                name = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
            except OSError:
                continue
            udp, tcp, outside = count(process_sockets(pid))
            if udp or tcp:
                rows.append((' '.join(a.decode() for a in name[3:5]) or 'launcher', udp,
                             len(outside)))
        ended = [line for line in launcher.communicate(timeout=300)[0].splitlines()
                 if 'ended:' in line or line.startswith('error')]
    finally:
        launcher.kill()
        launcher.wait()
    print(f'{label}: {len(rows)} processes with sockets, {sum(r[1] for r in rows)} UDP sockets, '
          f'{sum(r[2] for r in rows)} not on loopback; {" ".join(ended) or "no summary line"}')
    for name, udp, outside in rows:
        print(f'    {name:40} UDP {udp:2d}  not loopback {outside}')


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--timeout', type=float, default=30.0,
                   help='seconds a listener waits for the first message (default %(default)s)')
    p.add_argument('--graph', action='store_true', help='also count the sockets of a launch')
    args = p.parse_args(argv)
    lease = DomainLease()
    try:
        print(f'load average {os.getloadavg()[0]:.1f}; ROS_DOMAIN_ID {lease.domain_id}; '
              f'rmw {os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")}')
        with tempfile.TemporaryDirectory() as tmp:
            empty = Path(tmp) / 'unused_profile.xml'
            empty.write_text(EMPTY_PROFILE)
            configs = configurations(lease.domain_id, empty)
            listeners = {'ours hears': configs['SYSTEM_DEFAULT + loopback profile (ours)'],
                         'stock hears': configs['LOCALHOST, rmw_fastrtps stock']}
            participants(args, configs, listeners)
            if args.graph:
                graph('bicopter launch, our environment', configs[
                    'SYSTEM_DEFAULT + loopback profile (ours)'])
                graph('bicopter launch, rmw stock LOCALHOST', configs[
                    'LOCALHOST, rmw_fastrtps stock'])
        print(f'load average {os.getloadavg()[0]:.1f} at the end')
    finally:
        lease.release()


if __name__ == '__main__':
    main()
