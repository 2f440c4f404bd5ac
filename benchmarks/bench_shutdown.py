"""Ctrl-C under ``ros2 launch``, emulated: how many interrupts end every node cleanly; with
``--startup``, Ctrl-C to one node at a random moment of its start, and how long it takes to end.

    .venv/bin/python benchmarks/bench_shutdown.py [--runs 20] [--profile testbed]
        [--clock lockstep|realtime] [--record DIR]

``ros2 launch`` starts every node as a child in its own (the terminal's foreground) process group.
Ctrl-C sends SIGINT to that whole group; launch then sends each child a SIGINT of its own a moment
later. Each run here starts the profile's nodes as launch does (one process group, each node
``--ros-args -r __node:=… --params-file …``), waits until the loop closes (an ``attitude`` sample
arrives), then sends SIGINT to the group and, in every run but the first of each pair, a second
SIGINT to each node 0–500 ms later (uniformly drawn). A run is clean when every node exits with 0
within the timeout and prints no FATAL/ERROR line, traceback or ``terminate called``.

Prints one line per run and the count of clean runs (bar: all of them), and names the nodes whose
rclpy teardown was cut short by ``run_node``'s bound (``bicopter_common.teardown``: Fast DDS
2.14's deadlock, or a teardown slower than the bound) — clean by the bar's rule, counted apart.
"""

import argparse
import os
from pathlib import Path
import random
import shutil
import subprocess
import sys
import tempfile
import time

from geometry_msgs.msg import Vector3Stamped

from bicopter_bringup.launcher import plan
from bicopter_common.node_main import TEARDOWN_CUT
from bicopter_testing.harness import (STARTUP_NODES, STARTUP_SEED, DomainLease, interrupt_at,
                                     interrupt_graph, node_command)


def one_run(profile, clock, second_after, log_dir, record=None, timeout=60.0):
    """Start, interrupt, and return ``(clean, {node: exit code}, [problem lines])``."""
    _prof, _settings, commands = plan(profile, clock=clock, duration=1e6, record=record,
                                      cpus='all')
    return interrupt_graph(commands, log_dir, second_after=second_after, timeout=timeout,
                           ready=loop_closed, on_hang=dump_stacks)


def dump_stacks(label, proc):
    """Append the native stacks of every thread of a process that did not end (gdb, if any)."""
    if shutil.which('gdb') is None:
        return
    stacks = subprocess.run(['gdb', '-p', str(proc.pid), '-batch', '-ex', 'thread apply all bt'],
                            capture_output=True, text=True, timeout=120).stdout
    with open(proc.log_path.with_suffix('.stacks'), 'w') as f:
        f.write(stacks)


def loop_closed(probe, timeout=120.0):
    """Wait for one ``attitude`` sample: every loop node is up and running."""
    probe.wait_messages(Vector3Stamped, 'attitude', timeout=timeout)


def startup_runs(runs):
    """SIGINT at a random moment of a node's first 5 s: the time from the signal to its exit."""
    rng = random.Random(STARTUP_SEED)
    lease = DomainLease()
    log_root = Path(tempfile.mkdtemp(prefix='bicopter_shutdown_startup_'))
    took, clean = [], 0
    try:
        for run in range(runs):
            package, exe = STARTUP_NODES[run % len(STARTUP_NODES)]
            at = rng.uniform(0.0, 5.0)
            code, seconds, out = interrupt_at(node_command(package, exe), at, lease.domain_id,
                                              log_root / f'{run:02d}_{exe}.log')
            ok = code == 0 and 'Traceback' not in out
            clean += ok
            took.append(seconds)
            print(f'run {run + 1:2d}: {exe:18s} SIGINT {at:4.2f} s after the start: exit {code} '
                  f'{seconds:5.2f} s later{"" if ok else "  NOT CLEAN"}', flush=True)
    finally:
        lease.release()
    print(f'{clean} of {runs} ended with exit 0; SIGINT to exit: median '
          f'{sorted(took)[len(took) // 2]:.2f} s, max {max(took):.2f} s (bar ≤ 1 s quiet; '
          f'load {os.getloadavg()[0]:.1f}; logs in {log_root})')
    return 0 if clean == runs else 1


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=20)
    parser.add_argument('--profile', default='testbed')
    parser.add_argument('--clock', default='lockstep', choices=('lockstep', 'realtime'))
    parser.add_argument('--record', help='add the recorder, writing into this directory')
    parser.add_argument('--seed', type=int, default=1, help='seed of the second-SIGINT delays')
    parser.add_argument('--startup', action='store_true',
                        help='instead: SIGINT to one node at a random moment 0–5 s after its '
                             'start, --runs times (the moments of tests/test_startup.py)')
    args = parser.parse_args(argv)
    if args.startup:
        return startup_runs(args.runs)
    rng = random.Random(args.seed)
    clean = cut = 0
    log_root = Path(tempfile.mkdtemp(prefix='bicopter_shutdown_'))
    started = time.monotonic()
    for run in range(args.runs):
        second = None if run % 2 == 0 else rng.uniform(0.0, 0.5)
        log_dir = log_root / f'run{run:02d}'
        log_dir.mkdir()
        ok, codes, problems = one_run(args.profile, args.clock, second, log_dir, args.record)
        clean += ok
        how = 'one SIGINT' if second is None else f'second SIGINT after {second * 1000:3.0f} ms'
        bad = {n: c for n, c in codes.items() if c != 0}
        bounded = sorted(p.stem for p in log_dir.glob('*.log')
                         if TEARDOWN_CUT in p.read_text(errors='replace'))
        cut += bool(bounded)
        print(f'run {run + 1:2d}: {how:31s} {"clean" if ok else "NOT CLEAN"}'
              + (f'  exit codes {bad}' if bad else '')
              + (f'  teardown cut short: {", ".join(bounded)}' if bounded else '')
              + ''.join(f'\n    {line}' for line in problems[:6]), flush=True)
    print(f'{clean} of {args.runs} interrupts ended every node with exit 0 and no error line '
          f'({args.profile}, {args.clock}; {time.monotonic() - started:.0f} s; logs in '
          f'{log_root}); in {cut} of them a teardown step was cut short')
    return 0 if clean == args.runs else 1


if __name__ == '__main__':
    sys.exit(main())
