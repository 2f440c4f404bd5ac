"""Simulator speed: plant-core steps/s, SimulatedBicopter periods/s, imu node rate and jitter.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--seconds 10]``. Prints numbers, asserts nothing.
The node part starts ``plant`` and ``imu`` as processes on a private loopback domain
(``bicopter_common.testing``) and listens to ``imu/data_raw`` for ``--seconds``.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np


def rate(fn, n):
    """Calls per second of CPU time of this process (the machine is shared: CPU time is what the
    code costs; wall time also counts other processes)."""
    t0 = time.process_time()
    fn(n)
    return n / (time.process_time() - t0)


def bench_vectors(n=50_000):
    """Why the per-step code is scalar: a 3-vector cross product, numpy vs plain floats."""
    from bicopter_sim.rigid_body import cross
    a, b = np.array([0.1, 0.2, 0.3]), np.array([1.0, -2.0, 0.5])
    ta = time.process_time()
    for _ in range(n):
        np.cross(a, b)
    t_np = (time.process_time() - ta) / n
    ta = time.process_time()
    for _ in range(n):
        cross(0.1, 0.2, 0.3, 1.0, -2.0, 0.5)
    t_py = (time.process_time() - ta) / n
    return t_np, t_py


def bench_plant():
    from bicopter_sim.plant import Plant
    from bicopter_sim.vehicle import load_profile
    from bicopter_sim.wind import Wind
    p = load_profile('default')
    hp = p.hover_pwm()
    w0 = p.hover_rotor_speed()
    cases = [('testbed, still air', 'testbed', None, {}),
             ('testbed, 9 kn Dryden', 'testbed', Wind(speed_knots=9.0), {}),
             ('flight, airborne', 'flight', None, {'position': (0, 0, 5)}),
             ('flight, on the ground', 'flight', None, {})]
    out = []
    for label, mode, wind, init in cases:
        plant = Plant(p, mode, wind, np.random.default_rng(0))
        state = [plant.initial_state(rotor_speed=(w0, w0), pwm=(hp, hp, 1500, 1500), **init)]

        def run(n, plant=plant, state=state):
            s = state[0]
            cmd = (hp, hp, 1520, 1480)
            for _ in range(n):
                s = plant.step(s, cmd, 0.0007)
            state[0] = s

        out.append((label, rate(run, 20000)))
    return out


def bench_simulated_bicopter():
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    out = []
    for label, kw in (('testbed, still air, 4 substeps', {}),
                      ('testbed, 9 kn, 4 substeps', {'wind_knots': 9.0}),
                      ('flight, 4 substeps', {'mode': 'flight'})):
        sim = SimulatedBicopter(seed=0, **kw)
        hp = sim.hover_pwm()
        r = rate(lambda n: sim.run((hp, hp, 1500, 1500), n), 3000)
        out.append((label, r, r * sim.imu_period))
    return out


def cpu_seconds(pid):
    """User + system CPU time (s) of a process, from /proc."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_nodes(seconds):
    from sensor_msgs.msg import Imu

    from bicopter_common.qos import SENSOR
    from bicopter_common.stamps import to_ns
    from bicopter_common.testing import Graph
    graph = Graph(tempfile.mkdtemp(prefix='bench_sim_'))
    try:
        graph.start('bicopter_sim', 'plant')
        graph.start('bicopter_sim', 'imu')
        probe = graph.probe
        arrivals = []

        def on_msg(msg):
            arrivals.append((time.time_ns(), to_ns(msg.header.stamp)))

        probe.node.create_subscription(Imu, 'imu/data_raw', on_msg, SENSOR)
        probe.wait_until(lambda: len(arrivals) > 50, 60, 'imu/data_raw')
        arrivals.clear()
        cpu0 = [cpu_seconds(p.pid) for p in graph.processes]
        t0 = time.monotonic()
        while time.monotonic() < t0 + seconds:
            probe.spin(0.05)
        wall = time.monotonic() - t0
        cpu = [(cpu_seconds(p.pid) - c) / wall * 100 for p, c in zip(graph.processes, cpu0)]
    finally:
        graph.close()
    recv = np.array([a for a, _ in arrivals], dtype=np.int64)
    stamps = np.array([s for _, s in arrivals], dtype=np.int64)
    span = (stamps[-1] - stamps[0]) * 1e-9
    expected = round(span / 0.0028) + 1
    gaps = np.diff(recv) * 1e-6  # ms
    stamp_gaps = np.diff(stamps) * 1e-6
    latency = (recv - stamps) * 1e-6
    return {
        'samples': len(arrivals),
        'rate_hz': (len(arrivals) - 1) / ((recv[-1] - recv[0]) * 1e-9),
        'lost_pct': 100.0 * (1 - len(arrivals) / expected),
        'stamp_gap_ms': (float(np.median(stamp_gaps)), float(np.max(stamp_gaps))),
        'arrival_gap_ms': (float(np.mean(gaps)), float(np.std(gaps)),
                           float(np.percentile(gaps, 99)), float(np.max(gaps))),
        'latency_ms': (float(np.median(latency)), float(np.percentile(latency, 99))),
        'cpu_pct': cpu,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='node measurement time')
    ap.add_argument('--no-nodes', action='store_true', help='skip the node processes')
    args = ap.parse_args(argv)

    print('load average %.1f %.1f %.1f on %d CPUs; rates are per second of CPU time'
          % (*os.getloadavg(), os.cpu_count()))
    t_np, t_py = bench_vectors()
    print('3-vector cross product: numpy %.2f µs, scalar Python %.2f µs (%.0f× faster)'
          % (t_np * 1e6, t_py * 1e6, t_np / t_py))
    print('\nPlant core (one RK4 physics step of 0.7 ms, default profile):')
    for label, r in bench_plant():
        print(f'  {label:26s} {r:9.0f} steps/s  ({r * 0.0007:5.1f}× real time at the 1428 Hz '
              'physics rate)')
    print('\nSimulatedBicopter (plant + MPU6050, one 2.8 ms IMU period per step):')
    for label, r, rt in bench_simulated_bicopter():
        print(f'  {label:32s} {r:7.0f} periods/s  ({rt:5.1f}× real time)')
    print('\nAnchors (ANCHORS.md): RotorPy sequential < 1 k steps/s (batched ~12 k/s); '
          'gym-pybullet-drones ~15× real time at 240 Hz; crazyswarm2 sim 0.7× real time for one '
          'drone, 0.07× through its ROS launch. None of them models tilting rotors.')
    if args.no_nodes:
        return 0
    print(f'\nNodes plant + imu (real time, processes, loopback), {args.seconds:.0f} s of '
          'imu/data_raw:')
    r = bench_nodes(args.seconds)
    print(f'  samples {r["samples"]}, achieved rate {r["rate_hz"]:.1f} Hz (target 357.1), '
          f'lost {r["lost_pct"]:.2f} %')
    print('  stamp gap median %.3f ms, max %.3f ms' % r['stamp_gap_ms'])
    print('  arrival gap mean %.3f ms, jitter (std) %.3f ms, p99 %.3f ms, max %.3f ms'
          % r['arrival_gap_ms'])
    print('  latency receive − stamp: median %.3f ms, p99 %.3f ms' % r['latency_ms'])
    per = [c / 100 / r['rate_hz'] * 1e3 for c in r['cpu_pct']]
    print('  CPU: plant %.0f %%, imu %.0f %% of one core = %.2f / %.2f ms per delivered sample '
          '(real time needs < 2.8 ms together, plus the rest of the graph)'
          % (*r['cpu_pct'], *per))
    return 0


if __name__ == '__main__':
    sys.exit(main())
