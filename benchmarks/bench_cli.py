"""Wall and CPU time of ``bicopter`` calls against a running graph.

    .venv/bin/python benchmarks/bench_cli.py [--runs 5] [--busy 0]

Starts the testbed profile's nodes (real-time clock, each its own process, as ``bicopter launch
testbed --clock realtime`` plans them) on a domain of its own, waits until
``/pid_roll`` answers a parameter request, then runs each command ``--runs`` times in a row, each
call a fresh process as a user's would be, and prints the median wall time and the median CPU
time (user + system of the call's process tree) of ``bicopter --help``, ``node list``,
``param get /pid_roll kp`` and ``topic echo /attitude --once``. ``--busy N`` adds N busy loops
(``python3 -c 'while True: pass'``) beside the graph. The load average is printed before and
after: on a shared machine the wall time is mostly waiting for a CPU, the CPU time is what the
call costs. The last line reads ``slowest verb <X> s`` (the largest median wall time; bar:
X ≤ 1.0 on a quiet machine).
"""

import argparse
from pathlib import Path
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from bicopter_bringup.launcher import plan
from bicopter_common.env import ros_environment
from bicopter_testing.harness import DomainLease, RosProcess

COMMANDS = (
    ('--help',),
    ('node', 'list'),
    ('param', 'get', '/pid_roll', 'kp'),
    ('topic', 'echo', '/attitude', '--once'),
)


def bicopter():
    """The ``bicopter`` console script of this interpreter's environment, or ``-m`` main."""
    script = Path(sys.executable).with_name('bicopter')
    if script.is_file():
        return [str(script)]
    found = shutil.which('bicopter')
    return [found] if found else [sys.executable, '-m', 'bicopter_cli.main']


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(argv, env):
    """``(wall s, CPU s, exit status, stdout)`` of one call."""
    cpu, start = children_cpu(), time.monotonic()
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
    return time.monotonic() - start, children_cpu() - cpu, done.returncode, done.stdout


def load():
    with open('/proc/loadavg') as f:
        return ' '.join(f.read().split()[:3])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=5, help='calls of each command')
    parser.add_argument('--busy', type=int, default=0, help='busy loops beside the graph')
    args = parser.parse_args()
    lease = DomainLease()
    env = ros_environment(domain_id=lease.domain_id)
    cli = bicopter()
    busy = []
    with tempfile.TemporaryDirectory() as logs:
        _, _, commands = plan('testbed', clock='realtime', cpus='all', priority='normal')
        graph = [RosProcess(argv, lease.domain_id, Path(logs) / f'{name}.log')
                 for name, argv in commands]
        try:
            busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                    for _ in range(args.busy)]
            print(f'graph: the testbed nodes on ROS_DOMAIN_ID {lease.domain_id}; '
                  f'{args.busy} busy loops; {len(COMMANDS)} commands × {args.runs} calls')
            deadline = time.monotonic() + 600
            while timed(cli + ['param', 'get', '/pid_roll', 'kp'], env)[2] != 0:
                if time.monotonic() > deadline or not all(p.alive() for p in graph):
                    sys.exit('the graph did not come up:\n'
                             + '\n'.join(p.output()[-500:] for p in graph))
            print(f'load average before: {load()}')
            slowest = 0.0
            for command in COMMANDS:
                runs = [timed(cli + list(command), env) for _ in range(args.runs)]
                wall = statistics.median(r[0] for r in runs)
                cpu = statistics.median(r[1] for r in runs)
                failed = sum(1 for r in runs if r[2] != 0)
                slowest = max(slowest, wall)
                print(f'bicopter {" ".join(command):32s} wall {wall:6.2f} s '
                      f'(min {min(r[0] for r in runs):5.2f}, max {max(r[0] for r in runs):5.2f})'
                      f'  CPU {cpu:5.2f} s' + (f'  {failed} failed' if failed else ''))
            print(f'load average after: {load()}')
        finally:
            for p in reversed(graph):
                p.stop()
            for p in busy:
                p.kill()
                p.wait()
            lease.release()
    print(f'slowest verb {slowest:.2f} s')


if __name__ == '__main__':
    main()
