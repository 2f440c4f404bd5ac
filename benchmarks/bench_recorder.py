#!/usr/bin/env python3
"""Recorder benchmark: per topic, messages published against messages recorded, at full rates.

A publisher process plays the graph's topics (docs/interfaces.md: types, rates, QoS) at
the default rates — ``sim/imu_ideal`` at the physics rate (4 substeps of the 2.8 ms IMU period),
every loop topic at 357 Hz, setpoints at 50 Hz — and counts exactly what it published. The
``recorder`` node (its own process, default parameters) records; the bag is then read back and
counted. ``--qos lockstep`` makes the loop topics reliable on both ends as the lockstep profile
does (``sensor`` = best effort, where DDS itself may drop on a loaded machine).

``--kill`` SIGKILLs the recorder while the publisher is still running and prints, per topic, how
old the last recorded message was at the kill: the bag (read as the kill left it, unfinished,
without repair) says which message of the topic it holds last (its publisher sequence number
*n*), and the publisher's log says when it had published *n* (it logs its counts every 6 steps,
17 ms). The bound the recorder holds is
``flush_interval`` + the flush's duration + the intake lag (docs/bags.md).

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
from bicopter_testing.harness import DomainLease, GraphProbe, RosProcess, node_command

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
if cfg['depth']:
    from bicopter_common.qos import like
    loop_qos = like(loop_qos, cfg['depth'])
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
    if step % 6 == 0:  # every 17 ms, with the (system-wide) monotonic time
        print('COUNTS %.4f ' % time.monotonic() + json.dumps({t: p[3] for t, p in pubs.items()}),
              flush=True)
print('COUNTS %.4f ' % time.monotonic() + json.dumps({t: p[3] for t, p in pubs.items()}),
      flush=True)
print('ACHIEVED %.1f' % (step / (time.monotonic() - t0)), flush=True)
time.sleep(2.0)  # let the last messages reach the recorder
node.destroy_node()
rclpy.shutdown()
'''


def count_log(text):
    """``[(monotonic time, {topic: published so far})]`` from the publisher's log."""
    out = []
    for line in text.splitlines():
        if line.startswith('COUNTS '):
            _, t, data = line.split(' ', 2)
            out.append((float(t), json.loads(data)))
    return out


def last_sequences(mcap):
    """``{topic: publisher sequence number of its last message}`` of an MCAP file, read as it is
    (finished or not) with mcap's stream reader."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    topics, last = {}, {}
    with open(mcap, 'rb') as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic.lstrip('/')
                elif isinstance(record, Message):
                    topic = topics[record.channel_id]
                    last[topic] = max(last.get(topic, 0), record.sequence)
        except EndOfFile:
            pass  # the unflushed rest of a killed recording
    return last


def published_when(log, topic, n):
    """Monotonic time of the first report with at least ``n`` messages of ``topic``."""
    for t, counts in log:
        if counts.get(topic, 0) >= n:
            return t
    return None


def last_counts(text, before=None):
    """Publisher counts of the last report (at or before monotonic time ``before``)."""
    out = {}
    for line in text.splitlines():
        if line.startswith('COUNTS '):
            _, t, data = line.split(' ', 2)
            if before is None or float(t) <= before:
                out = json.loads(data)
    return out


def recorder_values(arrays):
    """Largest ``intake_lag_ms``, ``max_flush_ms`` and ``missed`` in the recorder's diagnostics."""
    out = {'intake_lag_ms': 0.0, 'max_flush_ms': 0.0, 'missed': 0}
    for array in arrays:
        for status in array.status:
            if status.name.startswith('recorder'):
                for kv in status.values:
                    if kv.key in out:
                        out[kv.key] = max(out[kv.key], type(out[kv.key])(float(kv.value)))
    return out


def spin_for(probe, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        probe.spin(0.02)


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
    ap.add_argument('--flush-interval', type=float, default=0.25)
    ap.add_argument('--storage', choices=['mcap', 'sqlite3'], default='mcap')
    ap.add_argument('--publisher-depth', type=int, default=None,
                    help='history depth of the loop publishers (default: the QoS profile\'s)')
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
           'loop': LOOP_TOPICS, 'depth': args.publisher_depth}
    publisher = RosProcess([sys.executable, '-c', PUBLISHER, json.dumps(cfg)], lease.domain_id,
                           work / 'publisher.log')
    from diagnostic_msgs.msg import DiagnosticArray
    from bicopter_common.qos import RELIABLE
    probe = GraphProbe(lease.domain_id, 'bench_probe')
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    try:
        while 'START' not in publisher.output():
            if not publisher.alive():
                sys.exit('publisher failed:\n' + publisher.output())
            spin_for(probe, 0.1)
        if args.kill:
            spin_for(probe, args.duration / 2 + 0.37)
            kill_time = time.monotonic()
            recorder.signal(signal.SIGKILL)
            recorder.proc.wait(10)
        while publisher.alive():
            spin_for(probe, 0.1)
        cpu_s = process_cpu_seconds(recorder.pid)
    finally:
        publisher.stop()
        recorder.stop()
        probe.close()
        lease.release()
    seen = recorder_values(diagnostics)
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
        log = count_log(out)
        last = last_sequences(bag / 'bag.mcap') if args.storage == 'mcap' else recorded
        print(f'SIGKILL after {args.duration / 2 + 0.37:.2f} s; "age" = kill time minus the time '
              'the last recorded message was published (within 17 ms)')
        print(f'{"topic":24} {"rate Hz":>8} {"pub@kill":>9} {"recorded":>9} {"last #":>7} '
              f'{"age s":>7}')
        worst = 0.0
        for t in sorted(published_at_kill):
            r = recorded.get(t, 0)
            n = last.get(t, 0)
            when = published_when(log, t, n) if n else None
            age = kill_time - when if when is not None else float('nan')
            worst = max(worst, age) if when is not None else worst
            print(f'{t:24} {rate[t]:8.1f} {published_at_kill[t]:9d} {r:9d} {n:7d} {age:7.3f}')
        print(f'worst age at the kill: {worst:.3f} s; flush_interval {args.flush_interval} s, '
              f'longest flush {seen["max_flush_ms"]:.0f} ms, largest intake lag '
              f'{seen["intake_lag_ms"]:.0f} ms (recorder diagnostics, 1 Hz)')
        return
    total_p = sum(published.values())
    total_r = sum(recorded.get(t, 0) for t in published)
    print(f'{"topic":24} {"rate Hz":>8} {"published":>10} {"recorded":>10} {"missing":>8}')
    for t in sorted(published):
        r = recorded.get(t, 0)
        print(f'{t:24} {rate[t]:8.1f} {published[t]:10d} {r:10d} {published[t] - r:8d}')
    print(f'{"total":24} {total_p / args.duration:8.1f} {total_p:10d} {total_r:10d} '
          f'{total_p - total_r:8d}')
    print(f'recorder diagnostics: missed {seen["missed"]}, longest flush '
          f'{seen["max_flush_ms"]:.0f} ms, largest intake lag {seen["intake_lag_ms"]:.0f} ms')
    if cpu_s:
        print(f'recorder CPU time {cpu_s:.2f} s: {1e6 * cpu_s / max(1, total_r):.1f} µs per '
              f'recorded message ({total_r / cpu_s:.0f} messages per CPU second)')


if __name__ == '__main__':
    main()
