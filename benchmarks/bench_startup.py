"""Start-up cost: each node's CPU seconds from exec to ready, and the graph's wall time to running.

    .venv/bin/python benchmarks/bench_startup.py [--runs 3] [--busy 4] [--nodes plant,pid,…]
        [--no-launch]

A node is **ready** when every topic it publishes has reached a subscription and every topic it
subscribes to has been reached by a publisher: a probe (its own process) holds, before the node
starts, a subscription to each topic the node publishes and a publisher to each topic it
subscribes to, with the node's own QoS, and ready is the moment all of them report a match. The
node's endpoints are learnt once from a first, unmeasured start (after it has been up for 3 s).
The CPU is the node process's user + system time (``/proc/<pid>/stat``) at that moment, so it
counts whatever the process did meanwhile (its kernels load in the background from the moment it
spins). Warm cache: the kernels are compiled first (``python -m bicopter_bringup.kernels``).

Then the wall time from ``bicopter launch testbed`` to its ``graph running`` line, on a quiet
machine and beside ``--busy`` busy loops (``python3 -c 'while True: pass'``). The last line reads
``slowest node ready in <X> s CPU`` (bar: ≤ 1.5 s).
"""

import argparse
import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time

import rclpy
import rclpy.exceptions
import rclpy.executors
from rclpy.node import Node

from bicopter_common.env import apply_ros_environment
from bicopter_common.qos import like
from bicopter_testing.harness import DomainLease, RosProcess, node_command

NODES = {
    'plant': ('bicopter_sim', 'plant'),
    'imu': ('bicopter_sim', 'imu'),
    'attitude_estimator': ('bicopter_estimation', 'attitude_estimator'),
    'pid': ('bicopter_control', 'pid'),
    'mixer': ('bicopter_control', 'mixer'),
    'setpoint': ('bicopter_control', 'setpoint'),
    'recorder': ('bicopter_bags', 'recorder'),
    'ground_station': ('bicopter_ground_station', 'ground_station'),
}
IGNORED = {'/rosout', '/parameter_events'}  # every node's, matched by rclpy's own machinery
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    """User + system CPU time (s) of process ``pid`` so far."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rpartition(')')[2].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def message_class(type_name):
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class Probe:
    """An rclpy node on the node's domain: learns endpoints, holds their counterparts."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('startup_probe', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def endpoints(self, name):
        """``[(kind, topic, type, qos)]`` of node ``name``: kind 'pub' = the node publishes."""
        out = []
        if name not in self.node.get_node_names():
            return out
        try:
            pubs = self.node.get_publisher_names_and_types_by_node(name, '/')
            subs = self.node.get_subscriber_names_and_types_by_node(name, '/')
        except rclpy.exceptions.NodeNameNonExistentError:  # left the graph meanwhile
            return out
        for kind, listing, info in (('pub', pubs, self.node.get_publishers_info_by_topic),
                                    ('sub', subs, self.node.get_subscriptions_info_by_topic)):
            for topic, types in listing:
                if topic in IGNORED:
                    continue
                qos = next(i.qos_profile for i in info(topic) if i.node_name == name)
                out.append((kind, topic, types[0], qos))
        return sorted(out, key=lambda e: (e[0], e[1]))

    def counterparts(self, endpoints):
        """For each endpoint, the probe's matching entity; returns a ready() predicate."""
        made = []
        for kind, topic, type_name, qos in endpoints:
            cls = message_class(type_name)
            profile = like(qos, 10)
            if kind == 'pub':
                made.append(self.node.create_subscription(cls, topic, lambda _m: None, profile)
                            .get_publisher_count)
            else:
                made.append(self.node.create_publisher(cls, topic, profile)
                            .get_subscription_count)
        return lambda: all(count() >= 1 for count in made)

    def spin(self, seconds=0.005):
        self.executor.spin_once(timeout_sec=seconds)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def learn(name, package, exe, domain, log_dir):
    """The endpoints of a node that has been up for 3 s (an unmeasured start)."""
    probe = Probe()
    proc = RosProcess(node_command(package, exe), domain, f'{log_dir}/{name}_learn.log')
    try:
        seen, stable_since = None, None
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            probe.spin(0.05)
            now = probe.endpoints(name)
            if now != seen:
                seen, stable_since = now, time.monotonic()
            elif now and time.monotonic() - stable_since > 3.0:
                return now
        raise RuntimeError(f'{name} never showed stable endpoints:\n{proc.output()[-2000:]}')
    finally:
        proc.stop()
        probe.close()


def measure(name, package, exe, endpoints, domain, log_dir, run):
    """``(cpu_s, wall_s)`` from exec to ready of one start."""
    probe = Probe()
    ready = probe.counterparts(endpoints)
    for _ in range(20):
        probe.spin(0.01)
    t0 = time.monotonic()
    proc = RosProcess(node_command(package, exe), domain, f'{log_dir}/{name}_{run}.log')
    try:
        deadline = t0 + 300
        while time.monotonic() < deadline:
            probe.spin(0.002)
            if ready():
                return cpu_seconds(proc.pid), time.monotonic() - t0
            if not proc.alive():
                break
        raise RuntimeError(f'{name} not ready:\n{proc.output()[-2000:]}')
    finally:
        proc.stop()
        probe.close()


def launch_to_running(busy):
    """Wall seconds from ``bicopter launch testbed`` to its ``graph running`` line."""
    loops = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(busy)]
    try:
        bicopter = os.path.join(os.path.dirname(sys.executable), 'bicopter')
        t0 = time.monotonic()
        proc = subprocess.Popen([bicopter, 'launch', 'testbed', '--duration', '4'],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        running = None
        for line in proc.stdout:
            if line.startswith('graph running') and running is None:
                running = time.monotonic() - t0
        proc.wait()
        return running, os.getloadavg()[0]
    finally:
        for p in loops:
            p.kill()
            p.wait()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=3, help='measured starts per node')
    parser.add_argument('--busy', type=int, default=4,
                        help='busy loops beside the loaded launch (default 4)')
    parser.add_argument('--nodes', default=','.join(NODES),
                        help='comma-separated node names (default: all)')
    parser.add_argument('--no-launch', action='store_true',
                        help='skip the bicopter launch wall times')
    args = parser.parse_args(argv)
    subprocess.run([sys.executable, '-m', 'bicopter_bringup.kernels'], check=True)
    lease = DomainLease()
    apply_ros_environment(domain_id=lease.domain_id)
    log_dir = tempfile.mkdtemp(prefix='bench_startup_')
    print(f'load average {os.getloadavg()[0]:.1f} at the start; logs in {log_dir}')
    print(f'{"node":20s} {"CPU s to ready (median, max)":>30s} {"wall s (median)":>16s}')
    worst = (0.0, '')
    try:
        for name in args.nodes.split(','):
            package, exe = NODES[name]
            endpoints = learn(name, package, exe, lease.domain_id, log_dir)
            runs = [measure(name, package, exe, endpoints, lease.domain_id, log_dir, r)
                    for r in range(args.runs)]
            cpu = [c for c, _ in runs]
            wall = [w for _, w in runs]
            print(f'{name:20s} {statistics.median(cpu):17.2f} {max(cpu):12.2f} '
                  f'{statistics.median(wall):16.2f}', flush=True)
            worst = max(worst, (statistics.median(cpu), name))
    finally:
        lease.release()
    if not args.no_launch:
        for busy in (0, args.busy):
            wall, load = launch_to_running(busy)
            shown = 'never' if wall is None else f'{wall:.1f} s'
            print(f'bicopter launch testbed → graph running: {shown} beside {busy} busy loops '
                  f'(load {load:.1f} at the end)', flush=True)
    print(f'slowest node ready in {worst[0]:.2f} s CPU ({worst[1]}; bar ≤ 1.5 s)')


if __name__ == '__main__':
    main()
