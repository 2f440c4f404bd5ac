"""Simulator speed: compiled kernels beside the scalar Python they replaced, batches, the loop.

Run: ``.venv/bin/python benchmarks/bench_sim.py [--seconds 10] [--no-nodes] [--tuning]``.
Prints numbers, asserts nothing; rates are per second of CPU time of this process (the machine
may be shared: CPU time is what the code costs, wall time also counts other processes).

- first compile: the kernels compiled into an empty cache (a subprocess with its own
  ``NUMBA_CACHE_DIR``), then loaded from it by a second one;
- plant core and ``SimulatedBicopter``: compiled, and the scalar Python of ``--baseline``
  (default: the last commit before compilation, extracted with ``git archive`` into a temporary
  directory; skipped outside a git checkout);
- ``Fleet``: plant + MPU6050 of 1, 64 and 1024 vehicles in one call, vehicle-seconds per second;
- the nodes ``plant`` + ``imu`` as processes (unless ``--no-nodes``);
- ``--tuning``: objective evaluations (one gain set on winds 8/9/10 kn × 2 seeds) per second on
  1 and 2 cores and the wall time a 200-evaluation tune would take;
- the whole loop compiled (``bicopter_tools.tuning.compiled``: 4 plant substeps + MPU6050 +
  the attitude_estimator node's core + 3 MultiWii PIDs + BI mixer per period, one kernel call per
  chunk of periods) for batches of 1, 64 and 1024 vehicles, vehicle-seconds per second;
- last lines: the closed loop of one vehicle (test bed, 9 kn, MultiWii test-bed gains, the
  node's estimator) as ``closed_loop.run`` of ``--baseline`` (all Python), ``closed_loop.run``
  now (compiled plant and MPU6050, the rest called from Python one sample at a time) and the
  whole-loop kernel, the last as ``closed loop: <N>x real time on one core``.
"""

import argparse
import importlib
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BASELINE_COMMIT = 'a58cfc6'  # the last commit with the scalar-Python plant
PERIOD = 0.0028


def rate(fn, n):
    """Calls per second of CPU time of this process."""
    t0 = time.process_time()
    fn(n)
    return n / (time.process_time() - t0)


# ------------------------------------------------------------------------ compile and cache
COMPILE = '''
import time
t = time.process_time()
from bicopter_sim.fleet import Fleet
from bicopter_sim.simulated_bicopter import SimulatedBicopter
sim = SimulatedBicopter(wind_knots=9.0, seed=1)
hp = sim.hover_pwm()
sim.step((hp, hp, 1500, 1500))
sim.plant.ideal_imu(sim.plant.step(sim.state, (hp, hp, 1500, 1500), 0.0007))
Fleet([SimulatedBicopter(sim.params, seed=2)]).run((hp, hp, 1500, 1500), 2)
plant = time.process_time() - t
from bicopter_tools.tuning.compiled import CompiledLoop
from bicopter_tools.tuning.gains import GainSet
from bicopter_tools.tuning.scenarios import Scenario
CompiledLoop().evaluate([(GainSet.preset('testbed'), Scenario(duration=0.1, measure_from=0.0))])
print(plant, time.process_time() - t)
'''


def bench_compile():
    """((plant s, whole loop s) cold, (plant s, whole loop s) warm, cache size MB): CPU time
    from import to the first plant results and to the first whole-loop result, compiling into
    an empty cache and then loading from it."""
    with tempfile.TemporaryDirectory(prefix='bench_numba_') as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        env.pop('PYTHONDONTWRITEBYTECODE', None)
        runs = [tuple(float(v) for v in subprocess.run(
                    [sys.executable, '-c', COMPILE], env=env, check=True, capture_output=True,
                    text=True).stdout.split())
                for _ in range(2)]
        size = sum(f.stat().st_size for f in Path(cache).rglob('*') if f.is_file()) / 1e6
    return runs[0], runs[1], size


# ------------------------------------------------------------------------------ baseline
def load_baseline(commit):
    """The scalar-Python ``bicopter_sim`` and ``bicopter_control`` of ``commit`` as the packages
    ``baseline_sim`` and ``baseline_control`` (from a temporary ``git archive``), or None."""
    tmp = Path(tempfile.mkdtemp(prefix='bench_baseline_'))
    try:
        archive = subprocess.run(
            ['git', '-C', str(ROOT), 'archive', commit, 'src/bicopter_sim/bicopter_sim',
             'src/bicopter_control/bicopter_control'], capture_output=True, check=True)
        subprocess.run(['tar', '-x', '-C', str(tmp)], input=archive.stdout, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    (tmp / 'src/bicopter_sim/bicopter_sim').rename(tmp / 'baseline_sim')
    (tmp / 'src/bicopter_control/bicopter_control').rename(tmp / 'baseline_control')
    sys.path.insert(0, str(tmp))
    return (importlib.import_module('baseline_sim.plant'),
            importlib.import_module('baseline_sim.simulated_bicopter'),
            importlib.import_module('baseline_sim.wind'),
            importlib.import_module('baseline_control.closed_loop'))


# -------------------------------------------------------------------------------- plant
def bench_plant(plant_mod, wind_mod, n=20000):
    from bicopter_sim.vehicle import load_profile
    p = load_profile('default')
    hp, w0 = p.hover_pwm(), p.hover_rotor_speed()
    cases = [('testbed, still air', 'testbed', None, {}),
             ('testbed, 9 kn Dryden', 'testbed', wind_mod.Wind(speed_knots=9.0), {}),
             ('flight, airborne', 'flight', None, {'position': (0, 0, 5)}),
             ('flight, on the ground', 'flight', None, {})]
    out = []
    for label, mode, wind, init in cases:
        plant = plant_mod.Plant(p, mode, wind, np.random.default_rng(0))
        state = [plant.initial_state(rotor_speed=(w0, w0), pwm=(hp, hp, 1500, 1500), **init)]

        def run(k, plant=plant, state=state):
            s = state[0]
            cmd = (hp, hp, 1520, 1480)
            for _ in range(k):
                s = plant.step(s, cmd, 0.0007)
            state[0] = s

        run(10)
        out.append((label, rate(run, n)))
    return out


def bench_simulated_bicopter(sim_mod, n=3000):
    out = []
    for label, kw in (('testbed, still air, 4 substeps', {}),
                      ('testbed, 9 kn, 4 substeps', {'wind_knots': 9.0}),
                      ('flight, 4 substeps', {'mode': 'flight'})):
        sim = sim_mod.SimulatedBicopter(seed=0, **kw)
        hp = sim.hover_pwm()
        sim.step((hp, hp, 1500, 1500))
        out.append((label, rate(lambda k: sim.run((hp, hp, 1500, 1500), k), n)))
    return out


def bench_fleet(sizes=(1, 64, 1024), periods=357, vehicle_periods=100_000):
    """{V: vehicle-periods per CPU second} of ``Fleet.run``: every vehicle its own seed, 9 kn,
    hover command, one second of sim time from level (the same trajectories for every V; small
    fleets are run again until ``vehicle_periods`` are done)."""
    from bicopter_sim.fleet import Fleet
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_sim.vehicle import load_profile
    p = load_profile('default')
    hp = p.hover_pwm()
    out = {}
    for v in sizes:
        cpu = done = 0
        while done < vehicle_periods:
            fleet = Fleet([SimulatedBicopter(p, seed=i, wind_knots=9.0) for i in range(v)])
            t0 = time.process_time()
            fleet.run((hp, hp, 1500, 1500), periods)
            cpu += time.process_time() - t0
            done += v * periods
        out[v] = done / cpu
    return out


# --------------------------------------------------------------------------- closed loop
def loop_batch(v, seconds):
    """A :class:`~bicopter_tools.tuning.compiled.Batch` of ``v`` vehicles (seeds 1…v) of the
    closed loop of :func:`closed_loop_rate` for ``seconds`` of sim time."""
    from bicopter_tools.tuning.compiled import Batch, CompiledLoop
    from bicopter_tools.tuning.gains import GainSet
    from bicopter_tools.tuning.scenarios import Scenario
    gains, backend = GainSet.preset('testbed'), CompiledLoop()
    pairs = [(gains, Scenario(wind_knots=9.0, seed=1 + i, duration=seconds, wind_start=2.0,
                              measure_from=2.0, arm_after=1.0)) for i in range(v)]
    return Batch([backend.simulator(s) for _, s in pairs], pairs)


def bench_loop_batches(sizes=(1, 64, 1024), vehicle_seconds=300.0):
    """{V: simulated vehicle-seconds per CPU second} of the whole-loop kernel on batches of V
    vehicles (each its own seed) running ``vehicle_seconds / V`` s each (at least 3 s)."""
    loop_batch(1, 3.0).run()  # load the kernels
    out = {}
    for v in sizes:
        seconds = max(3.0, vehicle_seconds / v)
        batch = loop_batch(v, seconds)
        t0 = time.process_time()
        batch.run()
        out[v] = v * seconds / (time.process_time() - t0)
    return out


def compiled_loop_rate(seconds=100.0, repeats=3):
    """Real-time factor per CPU second of the whole-loop kernel on the closed loop of
    :func:`closed_loop_rate` (one vehicle; the best of ``repeats`` runs)."""
    best = 0.0
    for _ in range(repeats):
        batch = loop_batch(1, seconds)
        t0 = time.process_time()
        batch.run()
        best = max(best, seconds / (time.process_time() - t0))
    return best


def closed_loop_rate(sim_mod, loop_mod, seconds=10.0):
    """Real-time factor per CPU second of one closed-loop run: test bed, 9 kn, MultiWii test-bed
    gains, the attitude_estimator node's core."""
    from bicopter_tools.closed_loop import NodeEstimatorAttitude
    sim = sim_mod.SimulatedBicopter(wind_knots=9.0, seed=1, wind_start=2.0)
    pids = loop_mod.make_pids('multiwii', 'testbed')
    t0 = time.process_time()
    loop_mod.run(sim, pids, 1650.0, seconds, attitude=NodeEstimatorAttitude(), arm_after=1.0)
    return seconds / (time.process_time() - t0)


def bench_tuning(trials=4):
    """(evaluations per wall second on 1 and 2 workers): one evaluation = one gain set on the
    robust objective's 6 runs (8/9/10 kn × seeds 1, 2) of 14 s."""
    from bicopter_tools.tuning.evaluation import Objective
    from bicopter_tools.tuning.gains import GainSet
    from bicopter_tools.tuning.parallel import PoolExecutor, SerialExecutor
    from bicopter_tools.tuning.scenarios import paper_winds
    base = GainSet.preset('testbed')
    scenarios = paper_winds()
    gains = [base.replace(label=f'g{i}', **{'pitch.kp': 3.0 + 0.1 * i}) for i in range(trials)]
    pairs = [(g, s) for g in gains for s in scenarios]
    out = {}
    for workers, ex in ((1, SerialExecutor()), (2, PoolExecutor(2))):
        try:
            ex.evaluate(pairs[:workers])  # start the workers, load the kernels
            t0 = time.monotonic()
            results = ex.evaluate(pairs)
            out[workers] = trials / (time.monotonic() - t0)
        finally:
            ex.close()
    Objective()(results[:len(scenarios)])
    return out


# ---------------------------------------------------------------------------------- nodes
def cpu_seconds(pid):
    """User + system CPU time (s) of a process, from /proc."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def bench_nodes(seconds):
    from sensor_msgs.msg import Imu

    from bicopter_common.qos import SENSOR
    from bicopter_common.stamps import to_ns
    from bicopter_testing.harness import Graph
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
    expected = round(span / PERIOD) + 1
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


def print_nodes(seconds):
    print(f'\nNodes plant + imu (real time, processes, loopback), {seconds:.0f} s of '
          'imu/data_raw:')
    r = bench_nodes(seconds)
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=10.0, help='node measurement time')
    ap.add_argument('--no-nodes', action='store_true', help='skip the node processes')
    ap.add_argument('--tuning', action='store_true',
                    help='also measure objective evaluations per second (1 and 2 workers)')
    ap.add_argument('--baseline', default=BASELINE_COMMIT,
                    help='git commit of the scalar-Python plant to compare with (default '
                         '%(default)s; "none" to skip)')
    args = ap.parse_args(argv)

    print('load average %.1f %.1f %.1f on %d CPUs; rates are per second of CPU time'
          % (*os.getloadavg(), os.cpu_count()))
    cold, warm, size = bench_compile()
    print(f'first compile of the kernels (CPU s from import, empty cache): plant + MPU6050 '
          f'{cold[0]:.1f} s, whole loop {cold[1]:.1f} s; from the cache: {warm[0]:.2f} s / '
          f'{warm[1]:.2f} s; cache {size:.1f} MB')
    from bicopter_sim import plant, simulated_bicopter, wind
    from bicopter_tools import closed_loop
    base = None if args.baseline == 'none' else load_baseline(args.baseline)
    if base is None and args.baseline != 'none':
        print(f'(no scalar-Python baseline: git archive {args.baseline} failed)')

    def both(label, new, old, unit, scale, scale_label):
        print(f'\n{label}:')
        old = dict(old) if old is not None else {}
        for name, r in new:
            line = f'  {name:32s} compiled {r:9.0f} {unit} ({r * scale:6.1f}× {scale_label})'
            if name in old:
                o = old[name]
                line += f'   scalar Python {o:7.0f} ({o * scale:5.1f}×)  → {r / o:4.1f}× faster'
            print(line)

    both('Plant core (one RK4 physics step of 0.7 ms, default profile, Plant.step from Python)',
         bench_plant(plant, wind), bench_plant(base[0], base[2]) if base else None,
         'steps/s', 0.0007, 'real time')
    both('SimulatedBicopter (plant + MPU6050, one 2.8 ms IMU period per step)',
         bench_simulated_bicopter(simulated_bicopter),
         bench_simulated_bicopter(base[1]) if base else None, 'periods/s', PERIOD, 'real time')
    print('\nFleet (plant + MPU6050 of V vehicles in one compiled call, 9 kn, constant '
          'command):')
    for v, r in bench_fleet().items():
        print(f'  {v:5d} vehicles: {r:9.0f} vehicle-periods/s = {r * PERIOD:7.0f} simulated '
              'vehicle-seconds per CPU second')
    print('\nAnchors (docs/anchors.md): RotorPy sequential < 1 k steps/s (batched ~12 k/s); '
          'gym-pybullet-drones ~15× real time at 240 Hz; crazyswarm2 sim 0.7× real time for one '
          'drone, 0.07× through its ROS launch. None of them models tilting rotors.')
    if args.tuning:
        r = bench_tuning()
        print('\nObjective evaluations (one gain set on 8/9/10 kn × 2 seeds, 14 s runs; wall '
              'time):')
        for workers, v in r.items():
            print(f'  {workers} worker(s): {v:.3f} evaluations/s → a 200-evaluation tune '
                  f'takes {200 / v / 60:.0f} min')
    print('\nWhole loop compiled (plant + MPU6050 + estimator + 3 PIDs + mixer, 9 kn, each vehicle '
          'its own seed):')
    for v, r in bench_loop_batches().items():
        print(f'  {v:5d} vehicles: {r:7.0f} simulated vehicle-seconds per CPU second')
    if not args.no_nodes:
        print_nodes(args.seconds)
    print('\nClosed loop of one vehicle (test bed, 9 kn, MultiWii test-bed gains, the '
          'attitude_estimator node\'s core):')
    if base:
        old = closed_loop_rate(base[1], base[3])
        print(f'  closed_loop.run at {args.baseline} (all scalar Python): {old:.1f}× real time')
    phase_a = closed_loop_rate(simulated_bicopter, closed_loop)
    print(f'  closed_loop.run now (compiled plant + MPU6050; estimator, PIDs, mixer called from '
          f'Python each sample): {phase_a:.1f}× real time')
    print(f'closed loop: {compiled_loop_rate():.0f}x real time on one core')
    return 0


if __name__ == '__main__':
    sys.exit(main())
