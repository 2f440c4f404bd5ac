"""Latency and throughput of the closed-loop node graph against a zero-work stand-in chain.

    .venv/bin/python benchmarks/bench_graph.py [--seconds 20] [--profile testbed]

Phases on one private ROS domain, one after the other (``--phases`` picks a subset):

1. ``standin``: the zero-work stand-in chain (``benchmarks/standin_chain.py``): same processes,
   topics, message types and QoS as the loop (plant, imu, estimator, pid ×3, mixer, setpoint), no
   computation — the floor of rclpy and Fast DDS on this machine;
2. ``graph``: the real graph of the profile in real time at 357 Hz, every node its own process;
   ``composed``: the same with the PIDs and the mixer in one process (``--composed control``);
   ``loop``: every loop node, plant to mixer, in one process (``--composed loop``);
3. ``lockstep``: the real graph in lockstep, every node its own process, ``control`` and
   ``loop`` composed, each with the loop processes on one CPU (``--cpus 1``) and unpinned
   (``--cpus all``): simulated seconds per wall second after start-up, with the load average
   before each run.

For 1 and 2 a probe in this process subscribes ``imu/data_raw`` and ``actuators/command`` (sensor
QoS, like the plant) and prints the end-to-end latency (command receive time − the IMU sample's
stamp: p50, p99, max), the share of IMU samples whose command never arrived, and CPU per node
(% of one core, from /proc), and the largest gaps between successive commands (the margin of the
mixer's 0.25 s failsafe timeout). Bars (issue 4): graph p50 and p99 within 1.5× of the stand-in's,
< 0.5 % missed; lockstep (issue 24) ≥ 1.5× real time with one process per node and ≥ 4× with
the loop composed, on a quiet machine.
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def _cpu_seconds(pid):
    """utime + stime (s) of a process and its children that were reaped, from /proc."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    ticks = os.sysconf('SC_CLK_TCK')
    return (int(fields[11]) + int(fields[12])) / ticks


STAGES = (('sim/imu_ideal', 'Imu'), ('imu/data_raw', 'Imu'), ('imu/data', 'Imu'),
          ('control/roll', 'JointState'))


class Probe:
    """rclpy node on its own context, in a thread: IMU stamps and command latencies.

    With ``stages`` it also subscribes the intermediate topics of :data:`STAGES` and keeps the
    receive time of each stamp there (where the latency accumulates; costs one more delivery per
    message on those topics, so it is off for the headline numbers).
    """

    def __init__(self, domain_id, stages=False):
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        from sensor_msgs.msg import Imu, JointState

        from bicopter_common.executors import make_executor
        from bicopter_common.qos import SENSOR
        from bicopter_common.stamps import to_ns
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node('bench_probe', context=self.context)
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        self.imu = []
        self.cmd = []  # (stamp ns, receive ns)
        self.stage = {topic: [] for topic, _ in STAGES} if stages else {}
        self.recording = False
        self._to_ns = to_ns
        self.node.create_subscription(Imu, 'imu/data_raw', self._on_imu, SENSOR)
        self.node.create_subscription(JointState, 'actuators/command', self._on_cmd, SENSOR)
        types = {'Imu': Imu, 'JointState': JointState}
        for topic, type_name in STAGES if stages else ():
            if topic != 'imu/data_raw':
                self.node.create_subscription(types[type_name], topic,
                                              lambda m, t=topic: self._on_stage(t, m), SENSOR)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_stage(self, topic, msg):
        if self.recording:
            self.stage[topic].append((self._to_ns(msg.header.stamp), time.time_ns()))

    def _on_imu(self, msg):
        if self.recording:
            stamp = self._to_ns(msg.header.stamp)
            self.imu.append(stamp)
            if self.stage:
                self.stage['imu/data_raw'].append((stamp, time.time_ns()))

    def _on_cmd(self, msg):
        now = time.time_ns()
        if self.recording:
            self.cmd.append((self._to_ns(msg.header.stamp), now))

    def _spin(self):
        while not self._stop and self._rclpy.ok(context=self.context):
            self.executor.spin_once(timeout_sec=0.05)

    def reset(self):
        self.imu, self.cmd = [], []
        self.stage = {topic: [] for topic in self.stage}

    def close(self):
        self._stop = True
        self.thread.join()
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _start(commands, env, log_dir):
    procs = {}
    for name, argv in commands:
        log = open(Path(log_dir) / f'{name}.log', 'wb')
        procs[name] = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                       stdin=subprocess.DEVNULL, start_new_session=True)
    return procs


def _stop(procs):
    from bicopter_bringup.launcher import _stop_processes
    return _stop_processes(procs)


def measure(probe, procs, seconds, warmup=3.0, timeout=60.0):
    """Wait for commands, record ``seconds``, return the statistics and CPU per node."""
    probe.reset()
    probe.recording = True
    deadline = time.monotonic() + timeout
    while not probe.cmd:
        if time.monotonic() > deadline:
            raise RuntimeError('no actuators/command arrived')
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            raise RuntimeError(f'{dead[0]} exited')
        time.sleep(0.1)
    time.sleep(warmup)
    probe.reset()
    cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
    t0 = time.monotonic()
    time.sleep(seconds)
    wall = time.monotonic() - t0
    cpu1 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
    probe.recording = False
    imu = np.array(probe.imu, dtype=np.int64)
    cmd = probe.cmd
    # samples of the window whose command could have arrived (leave out the last 0.5 s)
    if len(imu) == 0:
        raise RuntimeError('no imu/data_raw samples')
    window = imu[imu <= imu.max() - 500_000_000]
    got = {s for s, _ in cmd}
    first_cmd = {}
    for s, r in cmd:
        first_cmd.setdefault(s, r)
    lat = np.array([(first_cmd[s] - s) * 1e-6 for s in window if s in first_cmd])
    missed = 1.0 - len([s for s in window if s in got]) / max(1, len(window))
    rx = np.sort(np.array([r for _, r in cmd], dtype=np.int64))
    gaps = np.diff(rx) * 1e-6 if len(rx) > 1 else np.array([float('nan')])
    cpu = {n: (100.0 * (cpu1[n] - cpu0[n]) / wall if cpu0[n] is not None and cpu1[n] is not None
               else float('nan')) for n in procs}
    stages = {}
    for topic, got_at in probe.stage.items():
        first = {}
        for stamp, r in got_at:
            first.setdefault(stamp, r)
        d = np.array([(first[s] - s) * 1e-6 for s in window if s in first])
        stages[topic] = (float(np.percentile(d, 50)), float(np.percentile(d, 99))) if len(d) \
            else (float('nan'), float('nan'))
    return {'stages': stages, 'samples': len(window), 'rate': len(imu) / wall,
            'p50': float(np.percentile(lat, 50)) if len(lat) else float('nan'),
            'p99': float(np.percentile(lat, 99)) if len(lat) else float('nan'),
            'max': float(lat.max()) if len(lat) else float('nan'), 'missed': missed, 'cpu': cpu,
            'gap_p999': float(np.percentile(gaps, 99.9)), 'gap_max': float(gaps.max())}


def _report(label, r):
    print(f'\n{label}: {r["samples"]} samples at {r["rate"]:.0f} Hz of imu/data_raw')
    print(f'  latency IMU sample → actuators/command: p50 {r["p50"]:.2f} ms, p99 {r["p99"]:.2f} '
          f'ms, max {r["max"]:.2f} ms; commands missed {100 * r["missed"]:.2f} %')
    print(f'  gap between commands (what the failsafe times): p99.9 {r["gap_p999"]:.1f} ms, '
          f'max {r["gap_max"]:.1f} ms (the mixer holds the last command and trips its failsafe '
          'after failsafe_timeout, 750 ms)')
    print('  CPU % of one core: ' + ', '.join(f'{n} {c:.0f}' for n, c in r['cpu'].items()))
    if r['stages']:
        print('  stamp → received at the probe (p50 / p99 ms): ' + ', '.join(
            f'{t} {a:.2f} / {b:.2f}' for t, (a, b) in r['stages'].items()))


PHASES = ('standin', 'graph', 'composed', 'loop', 'lockstep')
COMPOSITION = {'graph': None, 'composed': 'control', 'loop': 'loop'}
LOCKSTEP_RUNS = {f'{layout} {where}': (composed, cpus)
                 for layout, composed in (('separate', None), ('control composed', 'control'),
                                          ('loop composed', 'loop'))
                 for where, cpus in (('one CPU', '1'), ('unpinned', 'all'))}
LOCKSTEP_BARS = {'separate': 1.5, 'control composed': None, 'loop composed': 4.0}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seconds', type=float, default=20.0, help='length of each measured phase')
    p.add_argument('--profile', default='testbed')
    p.add_argument('--lockstep-seconds', type=float, default=10.0,
                   help='simulated seconds of the lockstep phase')
    p.add_argument('--phases', default=','.join(PHASES),
                   help=f'comma-separated subset of {",".join(PHASES)}')
    p.add_argument('--stages', action='store_true',
                   help='also time sim/imu_ideal, imu/data_raw, imu/data and control/roll '
                        '(one more subscriber on each: slightly perturbs the headline numbers)')
    args = p.parse_args(argv)
    phases = [x for x in args.phases.split(',') if x]
    unknown = sorted(set(phases) - set(PHASES))
    if unknown:
        p.error(f'unknown phase(s) {", ".join(unknown)}; choose from {", ".join(PHASES)}')

    from bicopter_bringup.launcher import launch, plan
    from bicopter_common.env import ros_environment
    from bicopter_common.executors import executor_kind
    from bicopter_testing.harness import DomainLease

    print(f'executor: {executor_kind()} (BICOPTER_EXECUTOR)')
    lease = DomainLease()
    env = ros_environment(domain_id=lease.domain_id)
    log_dir = tempfile.mkdtemp(prefix='bench_graph_')
    results, lock = {}, {}
    probe = Probe(lease.domain_id, stages=args.stages)
    try:
        py = sys.executable
        script = str(HERE / 'standin_chain.py')
        standin = [('plant', [py, script, 'plant']), ('imu', [py, script, 'imu']),
                   ('attitude_estimator', [py, script, 'estimator'])] + \
                  [(f'pid_{a}', [py, script, 'pid', a]) for a in ('roll', 'pitch', 'yaw')] + \
                  [('mixer', [py, script, 'mixer']), ('setpoint', [py, script, 'setpoint'])]
        for key in ('standin', 'graph', 'composed', 'loop'):
            if key not in phases:
                continue
            if key == 'standin':
                commands, label = standin, 'stand-in chain (zero work)'
            else:
                _, _, commands = plan(args.profile, clock='realtime',
                                      composed=COMPOSITION[key])
                label = f'{key} ({args.profile}, real time)'
            procs = _start(commands, env, log_dir)
            try:
                results[key] = measure(probe, procs, args.seconds)
            finally:
                _stop(procs)
            _report(label, results[key])
    finally:
        probe.close()

    if 'lockstep' in phases:
        for key, (composed, cpus) in LOCKSTEP_RUNS.items():
            load = os.getloadavg()[0]
            r = launch(args.profile, clock='lockstep', duration=args.lockstep_seconds,
                       domain_id=lease.domain_id,
                       log_dir=Path(log_dir) / f'lockstep_{key.replace(" ", "_")}',
                       composed=composed, cpus=cpus)
            lock[key] = (r.sim_per_wall, load)
            print(f'\nlockstep ({args.profile}, {key}, load {load:.1f}): {r.sim_time:.1f} s '
                  f'simulated, {r.sim_per_wall:.2f} sim s per wall s after start-up '
                  f'({r.stopped_by})')
    lease.release()

    if results:
        print('\nsummary            p50 ms   p99 ms   max ms  missed %')
        for key, label in (('standin', 'stand-in'), ('graph', 'graph'),
                           ('composed', 'control composed'), ('loop', 'loop composed')):
            if key in results:
                x = results[key]
                print(f'{label:16s} {x["p50"]:8.2f} {x["p99"]:8.2f} {x["max"]:8.2f} '
                      f'{100 * x["missed"]:8.2f}')
    s = results.get('standin')
    for key in ('graph', 'composed', 'loop'):
        if s is not None and key in results:
            g = results[key]
            print(f'{key} / stand-in: p50 {g["p50"] / s["p50"]:.2f}×, '
                  f'p99 {g["p99"] / s["p99"]:.2f}× (bar 1.5×); '
                  f'missed {100 * g["missed"]:.2f} % (bar 0.5 %)')
    if lock:
        print('\nlockstep, sim s per wall s   one CPU   unpinned   bar (quiet machine)')
        for layout, bar in LOCKSTEP_BARS.items():
            one, free = lock.get(f'{layout} one CPU'), lock.get(f'{layout} unpinned')
            cells = [f'{x[0]:6.2f}× (load {x[1]:4.1f})' if x else '        –' for x in (one, free)]
            print(f'{layout:28s} {cells[0]}  {cells[1]}   ' + (f'≥ {bar}×' if bar else '–'))
    print(f'logs: {log_dir}')
    return 0


if __name__ == '__main__':
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    sys.exit(main())
