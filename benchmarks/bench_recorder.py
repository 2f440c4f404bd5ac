#!/usr/bin/env python3
"""Recorder benchmark: per topic, messages published against messages recorded, at full rates.

A publisher process plays the graph's topics (DESIGN.md's interface table: types, rates, QoS) at
the default rates — ``sim/imu_ideal`` at the physics rate (4 substeps of the 2.8 ms IMU period),
every loop topic at 357 Hz, setpoints at 50 Hz — and counts exactly what it published. The
``recorder`` node (its own process, default parameters) records; the bag is then read back and
counted. ``--qos lockstep`` makes the loop topics reliable on both ends as the lockstep profile
does (``sensor`` = best effort, where DDS itself may drop on a loaded machine).

``--kill`` SIGKILLs the recorder while the publisher is still running and prints, per topic, how
much was lost: published up to the kill minus what the bag holds (no repair needed: the file is
complete as of the last flush), expressed in seconds of that topic's stream; the bound is the
recorder's ``flush_interval`` (0.5 s) plus delivery delay.

    .venv/bin/python benchmarks/bench_recorder.py [--duration 10] [--qos sensor|lockstep] [--kill]
"""

import argparse
import json
import os
from pathlib import Path
import signal
import sys
import tempfile
import time

from bicopter_bags.reader import open_bag
from bicopter_common.testing import DomainLease, RosProcess, node_command

PERIOD = 0.0028
SUBSTEPS = 4
LOOP_TOPICS = [
    ('sim/state', 'nav_msgs/msg/Odometry'), ('sim/actuators', 'sensor_msgs/msg/JointState'),
    ('imu/data_raw', 'sensor_msgs/msg/Imu'), ('imu/data', 'sensor_msgs/msg/Imu'),
    ('attitude', 'geometry_msgs/msg/Vector3Stamped'),
    ('control/roll', 'sensor_msgs/msg/JointState'),
    ('control/pitch', 'sensor_msgs/msg/JointState'),
    ('control/yaw', 'sensor_msgs/msg/JointState'),
    ('control/roll/terms', 'geometry_msgs/msg/Vector3Stamped'),
    ('control/pitch/terms', 'geometry_msgs/msg/Vector3Stamped'),
    ('control/yaw/terms', 'geometry_msgs/msg/Vector3Stamped'),
    ('actuators/command', 'sensor_msgs/msg/JointState'),
]

PUBLISHER = r'''
import json, sys, time, importlib
import rclpy
from rclpy.node import Node
from bicopter_common.qos import SENSOR, RELIABLE, LOCKSTEP
from bicopter_common.stamps import from_sec
cfg = json.loads(sys.argv[1])
rclpy.init()
node = Node('bench_publisher')
def cls(name):
    pkg, _, t = name.split('/')
    return getattr(importlib.import_module(pkg + '.msg'), t)
loop_qos = LOCKSTEP if cfg['qos'] == 'lockstep' else SENSOR
pubs = {}
def add(topic, type_name, qos, per_step):
    c = cls(type_name)
    pubs[topic] = [node.create_publisher(c, topic, qos), c(), per_step, 0]
add('sim/imu_ideal', 'sensor_msgs/msg/Imu', loop_qos, cfg['substeps'])
for topic, type_name in cfg['loop']:
    add(topic, type_name, loop_qos, 1)
add('setpoint/attitude', 'geometry_msgs/msg/Vector3Stamped', RELIABLE, 0)
add('setpoint/throttle', 'std_msgs/msg/Float64', RELIABLE, 0)
for m in ('sim/actuators', 'control/roll', 'control/pitch', 'control/yaw', 'actuators/command'):
    pubs[m][1].name = ['a', 'b', 'c', 'd'][:4 if m.endswith('s') else 1]
    pubs[m][1].effort = [1500.0] * len(pubs[m][1].name)
deadline = time.monotonic() + 60
while any(p[0].get_subscription_count() == 0 for p in pubs.values()):
    rclpy.spin_once(node, timeout_sec=0.05)
    if time.monotonic() > deadline:
        print(json.dumps({'error': 'recorder did not subscribe to every topic'}), flush=True)
        sys.exit(1)
time.sleep(1.0)  # let the matched subscriptions settle
print('START', flush=True)
t0 = time.monotonic()
step = 0
period = cfg['period']
while True:
    now = time.monotonic()
    if now - t0 >= cfg['duration']:
        break
    target = t0 + step * period
    if now < target:
        time.sleep(target - now)
    stamp = from_sec(step * period)
    for topic, p in pubs.items():
        n = p[2] if p[2] else (1 if step % 20 == 0 else 0)  # setpoints at ~18 Hz
        for _ in range(n):
            if hasattr(p[1], 'header'):
                p[1].header.stamp = stamp
            p[0].publish(p[1])
            p[3] += 1
    step += 1
    if step % 18 == 0:  # every 50 ms, with the (system-wide) monotonic time
        print('COUNTS %.4f ' % time.monotonic() + json.dumps({t: p[3] for t, p in pubs.items()}),
              flush=True)
print('COUNTS %.4f ' % time.monotonic() + json.dumps({t: p[3] for t, p in pubs.items()}),
      flush=True)
print('ACHIEVED %.1f' % (step / (time.monotonic() - t0)), flush=True)
time.sleep(2.0)  # let the last messages reach the recorder
node.destroy_node()
rclpy.shutdown()
'''


def last_counts(text, before=None):
    """Publisher counts of the last report (at or before monotonic time ``before``)."""
    out = {}
    for line in text.splitlines():
        if line.startswith('COUNTS '):
            _, t, data = line.split(' ', 2)
            if before is None or float(t) <= before:
                out = json.loads(data)
    return out


def process_cpu_seconds(pid):
    """User + system CPU time (s) of process ``pid`` so far (Linux /proc), None elsewhere."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=10.0, help='seconds of publishing')
    ap.add_argument('--qos', choices=['sensor', 'lockstep'], default='sensor')
    ap.add_argument('--kill', action='store_true', help='SIGKILL the recorder mid-run')
    ap.add_argument('--flush-interval', type=float, default=0.5)
    ap.add_argument('--storage', choices=['mcap', 'sqlite3'], default='mcap')
    args = ap.parse_args()

    lease = DomainLease()
    cpu_s = None
    work = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    bag = work / 'bag'
    recorder = RosProcess(node_command('bicopter_bags', 'recorder', '--ros-args',
                                       '-p', f'output_dir:={work}', '-p', 'bag_name:=bag',
                                       '-p', f'storage:={args.storage}',
                                       '-p', f'flush_interval:={args.flush_interval}'),
                          lease.domain_id, work / 'recorder.log')
    cfg = {'qos': args.qos, 'duration': args.duration, 'period': PERIOD, 'substeps': SUBSTEPS,
           'loop': LOOP_TOPICS}
    publisher = RosProcess([sys.executable, '-c', PUBLISHER, json.dumps(cfg)], lease.domain_id,
                           work / 'publisher.log')
    try:
        while 'START' not in publisher.output():
            if not publisher.alive():
                sys.exit('publisher failed:\n' + publisher.output())
            time.sleep(0.1)
        if args.kill:
            time.sleep(args.duration / 2 + 0.37)
            kill_time = time.monotonic()
            recorder.signal(signal.SIGKILL)
            recorder.proc.wait(10)
        publisher.proc.wait(args.duration + 60)
        cpu_s = process_cpu_seconds(recorder.pid)
    finally:
        publisher.stop()
        recorder.stop()
        lease.release()
    out = publisher.log_path.read_text(errors='replace')
    published = last_counts(out)
    if args.kill:
        published_at_kill = last_counts(out, kill_time)  # ≤ 50 ms before the kill
    achieved = [line for line in out.splitlines() if line.startswith('ACHIEVED')]
    with open_bag(bag) as reader:
        recorded = {}
        for c in reader.connections:
            recorded[c.topic.lstrip('/')] = recorded.get(c.topic.lstrip('/'), 0) + c.msgcount
    rate = {t: n / args.duration for t, n in published.items()}
    print(f'recorder benchmark: {args.duration:g} s, loop QoS {args.qos}, storage '
          f'{args.storage}, flush_interval {args.flush_interval} s; publisher steps/s '
          f'{achieved[0].split()[1] if achieved else "?"} (nominal {1 / PERIOD:.1f})')
    if args.kill:
        print(f'SIGKILL after {args.duration / 2 + 0.37:.2f} s; "lost" = published up to the '
              'kill (count ≤ 50 ms before it) minus recorded, in seconds of the stream')
        print(f'{"topic":24} {"rate Hz":>8} {"pub@kill":>9} {"recorded":>9} {"lost s":>7}')
        worst = 0.0
        for t in sorted(published_at_kill):
            r = recorded.get(t, 0)
            lost = max(0.0, (published_at_kill[t] - r) / rate[t]) if rate[t] else 0.0
            worst = max(worst, lost)
            print(f'{t:24} {rate[t]:8.1f} {published_at_kill[t]:9d} {r:9d} {lost:7.3f}')
        print(f'worst loss: {worst:.3f} s of stream (within 50 ms); flush_interval '
              f'{args.flush_interval} s + delivery and intake lag')
        return
    total_p = sum(published.values())
    total_r = sum(recorded.get(t, 0) for t in published)
    print(f'{"topic":24} {"rate Hz":>8} {"published":>10} {"recorded":>10} {"missing":>8}')
    for t in sorted(published):
        r = recorded.get(t, 0)
        print(f'{t:24} {rate[t]:8.1f} {published[t]:10d} {r:10d} {published[t] - r:8d}')
    print(f'{"total":24} {total_p / args.duration:8.1f} {total_p:10d} {total_r:10d} '
          f'{total_p - total_r:8d}')
    if cpu_s:
        print(f'recorder CPU time {cpu_s:.2f} s: {1e6 * cpu_s / max(1, total_r):.1f} µs per '
              f'recorded message ({total_r / cpu_s:.0f} messages per CPU second)')


if __name__ == '__main__':
    main()
