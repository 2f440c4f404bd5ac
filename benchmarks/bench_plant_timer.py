"""How late the real-time plant's samples leave after their stamps (its timer on the stamp grid).

    .venv/bin/python benchmarks/bench_plant_timer.py [--samples 2000]

Starts ``bicopter_sim plant`` in real time on a private domain and receives ``sim/imu_ideal`` in
this process; for the samples on a control-period boundary (every 2.8 ms) it prints the
distribution of receive time − stamp (ms): p50, p90, p99, max, and the share later than one
period. It also sends an ``actuators/command`` every 0.1 s (a distinct left-motor PWM each) and
counts the commands that ``sim/actuators`` shows applied to a period that began before the
command was sent (the plant lagging behind the wall clock). The test suite checks only that no
sample leaves before its stamp and that a command is held (``src/bicopter_sim/test/
test_nodes.py``); these numbers depend on the machine's load, printed beside them.
"""

import argparse
import os
import sys
import tempfile
import time

import numpy as np
from sensor_msgs.msg import Imu, JointState

from bicopter_common.qos import SENSOR
from bicopter_common.stamps import to_ns
from bicopter_testing.harness import Graph

PERIOD_NS = 2_800_000


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--samples', type=int, default=2000)
    args = parser.parse_args(argv)
    graph = Graph(tempfile.mkdtemp(prefix='bench_plant_timer_'))
    try:
        graph.start('bicopter_sim', 'plant')
        got = []
        graph.probe.node.create_subscription(
            Imu, 'sim/imu_ideal', lambda m: got.append((to_ns(m.header.stamp), time.time_ns()))
            if to_ns(m.header.stamp) % PERIOD_NS == 0 else None, SENSOR)
        applied = {}  # command PWM -> stamp (ns) of the first period showing it
        graph.probe.node.create_subscription(
            JointState, 'sim/actuators', lambda m: applied.setdefault(
                round(m.effort[0]), to_ns(m.header.stamp)) if m.effort else None, SENSOR)
        pub = graph.probe.node.create_publisher(JointState, 'actuators/command', SENSOR)
        sent = {}  # command PWM -> wall time (ns) it was sent
        next_send = time.monotonic()

        def done():
            nonlocal next_send
            if pub.get_subscription_count() and time.monotonic() >= next_send:
                pwm = 1100 + len(sent) % 800
                if pwm not in sent:
                    sent[pwm] = time.time_ns()
                    pub.publish(JointState(name=['motor_left'], effort=[float(pwm)]))
                next_send += 0.1
            return len(got) >= args.samples
        graph.probe.wait_until(done, 900, f'{args.samples} samples')
    finally:
        graph.close()
    late = np.array([r - s for s, r in got[:args.samples]]) / 1e6
    p50, p90, p99 = np.percentile(late, [50, 90, 99])
    print(f'{len(late)} period-boundary samples, receive - stamp [ms]: p50 {p50:.2f}, '
          f'p90 {p90:.2f}, p99 {p99:.2f}, max {late.max():.2f}, min {late.min():.3f}; '
          f'{np.mean(late > PERIOD_NS / 1e6) * 100:.1f} % later than one period '
          f'(load average {os.getloadavg()[0]:.1f})')
    early = [(applied[pwm] - PERIOD_NS - t) / 1e6 for pwm, t in sent.items() if pwm in applied]
    print(f'{len(early)} commands seen applied, {sum(e < 0 for e in early)} of them to a period '
          f'that began before they were sent (earliest {min(early, default=0):.2f} ms)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
