"""What the mixer's failsafe timeout has to tell apart, measured: a healthy graph's gaps, and what
a held (stale) command and a cut do to the vehicle.

    .venv/bin/python benchmarks/bench_failsafe.py [--runs 6] [--seconds 60] [--timeout 1]
    .venv/bin/python benchmarks/bench_failsafe.py --study     # in process only, no graph

1. ``graph`` (default): the test-bed profile in real time, every node its own process, ``--runs``
   times for ``--seconds`` of armed time each, with the mixer's ``failsafe_timeout`` set to
   ``--timeout`` (by default 1 s, the longest the mixer accepts, so that a gap rarely latches
   the failsafe and ends the measurement; a trip is counted and its cause printed; give the
   default 0.75 to count its trips instead). Per run it prints the mixer's own measure of what the
   failsafe judges (``/diagnostics``): the worst gap between complete PID sets while armed, the
   gaps above 100/250/500/1000 ms, the checks that found the mixer itself late, trips and their
   cause; and the load average and the graph's CPU time per wall second, since the machine's load
   is the condition being measured.
2. ``--study``: in one process on the real cores (``bicopter_tools.closed_loop``), the flight
   profile holding 1 m in 8 kn of gusty wind, then from t = 8 s either the command is held for T
   (a stale command: the ESCs keep the last pulse while no PID set arrives) and control resumes,
   or the motors are cut (a failsafe trip, latched). Prints the largest tilt and the lowest
   height for each T, and when and how fast a cut vehicle hits the ground.
"""

import argparse
import math
import os
from pathlib import Path
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent


def _cpu_seconds(pid):
    """utime + stime (s) of a process, from /proc (None once it is gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def graph_run(seconds, timeout, log_dir):
    """One real-time run; returns the mixer's last ``arming`` values and the conditions."""
    from diagnostic_msgs.msg import DiagnosticArray

    from bicopter_bringup.launcher import plan
    from bicopter_common.qos import RELIABLE
    from bicopter_testing.harness import Graph

    graph = Graph(log_dir)
    try:
        _, _, commands = plan('testbed', clock='realtime',
                              overrides={'mixer.failsafe_timeout': timeout})
        procs = [graph.start_command(argv, label=name) for name, argv in commands]
        probe = graph.probe
        latest = {}

        def on_diag(msg):
            for st in msg.status:
                if st.name == 'mixer: arming':
                    latest.update({kv.key: kv.value for kv in st.values}, message=st.message)
        probe.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, RELIABLE)
        probe.wait_until(lambda: latest.get('armed') == 'True', 180, 'the mixer armed')
        cpu0 = sum(_cpu_seconds(p.pid) or 0.0 for p in procs)
        t0 = time.monotonic()
        load0 = os.getloadavg()[0]
        while time.monotonic() < t0 + seconds:
            probe.spin(0.1)
        wall = time.monotonic() - t0
        cpu = sum(_cpu_seconds(p.pid) or 0.0 for p in procs) - cpu0
        probe.wait_until(lambda: True, 1)
        return dict(latest, wall=wall, cpu_per_s=cpu / wall, load=(load0 + os.getloadavg()[0]) / 2)
    finally:
        graph.close()


def graph_phase(args):
    print(f'test bed, real time, failsafe_timeout {args.timeout} s, {args.runs} × {args.seconds} s '
          'armed; the mixer\'s own measure (/diagnostics)')
    print(f'{"run":>3} {"load":>5} {"cpu/s":>6} {"worst ms":>9} {"gaps >100/250/500/1000 ms":>26} '
          f'{"late":>5} {"trips":>5}  last trip')
    worst = []
    with tempfile.TemporaryDirectory(prefix='bench_failsafe_') as tmp:
        for i in range(args.runs):
            r = graph_run(args.seconds, args.timeout, Path(tmp))
            over = '/'.join(x.split(':')[1] for x in r['set_gaps_over_ms'].split())
            worst.append(float(r['worst_set_gap_ms']))
            print(f'{i + 1:3d} {r["load"]:5.1f} {r["cpu_per_s"]:6.2f} {worst[-1]:9.1f} '
                  f'{over:>26} {r["deferred_checks"]:>5} {r["failsafe_count"]:>5}  '
                  f'{r["last_trip"]}', flush=True)
    print(f'worst gap over all runs: {max(worst):.1f} ms (median of the runs\' worst '
          f'{sorted(worst)[len(worst) // 2]:.1f} ms)')


def study():
    """Held command and cut motors in flight, in process (see the module docstring)."""
    from bicopter_control.altitude import AltitudeGains, AltitudeHold
    from bicopter_sim.simulated_bicopter import SimulatedBicopter
    from bicopter_tools.closed_loop import make_pids, run

    t_fault, after, period = 8.0, 3.0, 0.0028

    rest = SimulatedBicopter('default', 'flight').state.position[2] + 0.01  # m: on the ground

    def fly(fault):
        """Rows (t, tilt deg, z m, climb m/s) after ``t_fault`` of one flight."""
        sim = SimulatedBicopter('default', 'flight', wind_knots=8.0, seed=4)
        hold = AltitudeHold(AltitudeGains(hover=1653.0))
        rows = []

        def throttle(t, s):
            roll, pitch = s.rpy[0], s.rpy[1]
            tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
            z, vz = s.position[2], s.velocity[2]
            if t >= t_fault:
                rows.append((t, math.degrees(tilt), z, vz))
            return hold.update(1.0, z, vz, tilt, period)
        run(sim, make_pids('multiwii', 'flight'), throttle, t_fault + after, fault=fault,
            arm_after=0.5)
        return rows

    rows = fly(None)
    print(f'flight, 1 m, 8 kn, flight gains: with no fault, over the {after:.0f} s after '
          f'{t_fault:.0f} s: largest tilt {max(r[1] for r in rows):.1f}°, height '
          f'{min(r[2] for r in rows):.2f}–{max(r[2] for r in rows):.2f} m')
    print(f'{"command held for":>18} {"largest tilt":>13} {"lowest":>8}  (then control resumes)')
    for hold_s in (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0):
        held = {}

        def stale(t, cmd, hold_s=hold_s, held=held):
            if t_fault <= t < t_fault + hold_s:
                return held.setdefault('cmd', cmd)
            return cmd
        rows = fly(stale)
        low = min(r[2] for r in rows)
        print(f'{hold_s:16.2f} s {max(r[1] for r in rows):12.1f}° {low:7.2f} m'
              + ('  on the ground' if low <= rest else ''), flush=True)

    def cut(t, cmd):
        return (1000.0, 1000.0, 1500.0, 1500.0) if t >= t_fault else cmd
    rows = fly(cut)
    ground = next((i for i, r in enumerate(rows) if r[2] <= rest), None)
    if ground is not None:
        print(f'motors cut at 1 m (a failsafe trip, latched): on the ground '
              f'{rows[ground][0] - t_fault:.2f} s later at '
              f'{max(-r[3] for r in rows[:ground + 1]):.1f} m/s')
    else:
        print(f'motors cut: still at {rows[-1][2]:.2f} m after {after:.0f} s')


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=6)
    ap.add_argument('--seconds', type=float, default=60.0)
    ap.add_argument('--timeout', type=float, default=1.0,
                    help='mixer failsafe_timeout during the runs (s; at most 1, the mixer\'s '
                         'bound)')
    ap.add_argument('--study', action='store_true', help='the in-process study only')
    args = ap.parse_args()
    sys.path.insert(0, str(HERE))
    if args.study:
        study()
    else:
        graph_phase(args)


if __name__ == '__main__':
    main()
