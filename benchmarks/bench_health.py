"""What the mixer's loop health reports, and where its limits come from, measured.

    .venv/bin/python benchmarks/bench_health.py [--busy 0,2] [--runs 2] [--seconds 20]
    .venv/bin/python benchmarks/bench_health.py --study     # in process only, no graph

1. ``graph`` (default): the test-bed profile in real time at 8 kn, every node its own process,
   ``--runs`` times beside each number of busy loops in ``--busy`` (``python3 -c 'while True:
   pass'``, started before the graph and stopped after it). Per run: the mixer's ``loop health``
   at the end (worst level, seconds out of plan and past the error limits, the run's command
   rate, latency p99, missed and saturated shares), the share of its periods for which the plant
   received a command, the largest true tilt and the true RMSE, and the load average, since the
   machine's load is the condition being measured.
2. ``--study``: in one process on the real cores (``bicopter_tools.closed_loop``), the test
   bed at 8 kn (the fan on at 8 s, as the profile) with the paper's gains, first with a share of
   the commands missed at random (the ESC holds the previous pulse for that period, as a sample
   without a command does in the graph), then with every command late by a whole number of IMU
   periods. Prints the largest tilt and the true RMSE after 8 s for each: where the loop stops
   holding the rig is what the error limits mark.
"""

import argparse
import contextlib
import math
import os
import subprocess
import sys
import tempfile

BUSY = [sys.executable, '-c', 'while True: pass']


@contextlib.contextmanager
def busy_loops(n):
    procs = [subprocess.Popen(BUSY) for _ in range(n)]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def graph_run(seconds, log_dir):
    """One real-time run: (RunResult, mixer loop-health values, plant values, load before)."""
    import threading

    from diagnostic_msgs.msg import DiagnosticArray

    from bicopter_bringup.launcher import launch
    from bicopter_common.qos import RELIABLE
    from bicopter_testing.harness import DomainLease, GraphProbe

    lease = DomainLease()
    latest = {}
    box = {}
    try:
        def on_diag(msg):
            for st in msg.status:
                latest[st.name] = {kv.key: kv.value for kv in st.values}
        probe = GraphProbe(lease.domain_id, 'bench_health')
        probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, RELIABLE)
        load = os.getloadavg()[0]
        t = threading.Thread(target=lambda: box.setdefault('r', launch(
            'testbed', wind_knots=8, duration=seconds, clock='realtime',
            domain_id=lease.domain_id, log_dir=log_dir, keep_series=True)))
        t.start()
        while t.is_alive():
            probe.spin(0.05)
        probe.close()
    finally:
        lease.release()
    plant = dict(latest.get('plant: actuator commands', {}), **latest.get('plant: stepping', {}))
    return box['r'], latest.get('mixer: loop health', {}), plant, load


def graph(busy, runs, seconds):
    print(f'test bed, real time, 8 kn, {seconds:g} s per run, every node its own process; '
          f'{os.cpu_count()} CPUs')
    print(f'{"busy":>4} {"load":>5} {"worst":>5} {"warn s":>6} {"err s":>6} {"rate %":>6} '
          f'{"p99 ms":>6} {"miss %":>6} {"sat %":>6} {"plant %":>7} {"tilt°":>6} '
          f'{"roll°":>6} {"pitch°":>6}')
    for n in busy:
        for _ in range(runs):
            with busy_loops(n), tempfile.TemporaryDirectory(prefix='bench_health_') as logs:
                r, h, plant, load = graph_run(seconds, logs)
            truth = r.series.get('truth') or []
            tilt = max((math.degrees(math.acos(max(-1.0, min(1.0, math.cos(a) * math.cos(b)))))
                        for _, a, b in truth), default=float('nan'))
            steps = int(plant.get('steps', 0) or 0)
            got = 100.0 * int(plant.get('commands', 0) or 0) / steps if steps else float('nan')
            rmse = r.rmse_deg.get('truth_vs_setpoint', {})
            print(f'{n:4d} {load:5.1f} {h.get("worst", "?"):>5} {h.get("warn_s", "?"):>6} '
                  f'{h.get("error_s", "?"):>6} {h.get("run_rate_pct", "?"):>6} '
                  f'{h.get("run_latency_p99_ms", "?"):>6} {h.get("run_missed_pct", "?"):>6} '
                  f'{h.get("run_saturated_pct", "?"):>6} {got:7.1f} {tilt:6.1f} '
                  f'{rmse.get("roll", float("nan")):6.2f} {rmse.get("pitch", float("nan")):6.2f}'
                  + ('' if r.ok else f'  ({r.stopped_by})'), flush=True)


def study():
    """Missed and late commands on the test bed, in process (see the module docstring)."""
    import numpy as np

    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_tools.closed_loop import make_pids, run

    t0, seconds, period = 8.0, 20.0, 0.0028

    def rig(fault=None, delay_steps=0):
        sim = SimulatedBicopter('default', 'testbed', wind_knots=8.0, seed=4, wind_start=8.0)
        out = run(sim, make_pids('multiwii', 'testbed'), 1650.0, seconds, fault=fault,
                  delay_steps=delay_steps, arm_after=0.5)
        after = out.time >= t0
        truth = np.degrees(out.truth[after, :2])
        tilt = np.degrees(np.arccos(np.clip(np.cos(out.truth[after, 0]) *
                                            np.cos(out.truth[after, 1]), -1.0, 1.0)))
        rmse = np.sqrt(np.mean(truth ** 2, axis=0))
        return float(tilt.max()), float(rmse[0]), float(rmse[1])

    print(f'test bed, 8 kn from {t0:g} s, paper gains, {seconds - t0:g} s after the fan: largest '
          'tilt and true RMSE (roll, pitch) [deg]')
    print(f'{"missed %":>9} {"tilt":>6} {"roll":>6} {"pitch":>6}   (held: the previous command '
          'for that period)')
    for share in (0.0, 0.05, 0.10, 0.25, 0.50, 0.70, 0.85, 0.95):
        rng = np.random.default_rng(1)
        held = {}

        def missed(t, cmd, share=share, rng=rng, held=held):
            if t >= 0.5 and 'cmd' in held and rng.random() < share:
                return held['cmd']
            held['cmd'] = cmd
            return cmd
        print(f'{share * 100:9.0f} ' + ' '.join(f'{v:6.2f}' for v in rig(missed)), flush=True)
    print(f'{"late ms":>9} {"tilt":>6} {"roll":>6} {"pitch":>6}   (every command, on top of the '
          'one period the loop always has)')
    for steps in (0, 2, 4, 6, 8, 10):
        print(f'{steps * period * 1e3:9.1f} ' + ' '.join(f'{v:6.2f}' for v in rig(
            delay_steps=steps)), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--busy', default='0,2', help='numbers of busy loops, comma-separated')
    ap.add_argument('--runs', type=int, default=2, help='runs per number of busy loops')
    ap.add_argument('--seconds', type=float, default=20.0, help='duration of each run (s)')
    ap.add_argument('--study', action='store_true', help='the in-process study only')
    args = ap.parse_args()
    if args.study:
        study()
    else:
        graph([int(n) for n in args.busy.split(',')], args.runs, args.seconds)


if __name__ == '__main__':
    main()
