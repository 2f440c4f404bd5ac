"""A node ends with exit 0 when Ctrl-C comes at any moment of its life — the interpreter's start,
its imports, the kernels' load, its construction, its spin — and the nodes whose work per message
is small never load numba at all."""

import random

import pytest

from bicopter_testing.harness import (STARTUP_NODES, STARTUP_SEED, DomainLease, interrupt_at,
                                     node_command)


@pytest.mark.timeout(1800)
def test_sigint_at_10_random_moments_of_the_first_5_s_ends_each_node_with_exit_0(tmp_path):
    rng = random.Random(STARTUP_SEED)
    lease = DomainLease()
    results = []
    try:
        for i in range(10):  # two moments per node; benchmarks/bench_shutdown.py --startup: 20
            package, exe = STARTUP_NODES[i % len(STARTUP_NODES)]
            at = rng.uniform(0.0, 5.0)
            # a generous bound on the exit: the bar (≤ 1 s) is benchmarks/bench_shutdown.py's
            code, _took, out = interrupt_at(node_command(package, exe), at, lease.domain_id,
                                            tmp_path / f'{i:02d}_{exe}.log', timeout=120.0)
            results.append((exe, round(at, 2), code, out))
    finally:
        lease.release()
    bad = [(exe, at, code, out[-1500:]) for exe, at, code, out in results
           if code != 0 or 'Traceback' in out]
    assert not bad, bad


def _maps(pid):
    with open(f'/proc/{pid}/maps') as f:
        return f.read()


@pytest.mark.parametrize('package, exe', [('bicopter_control', 'pid'),
                                          ('bicopter_control', 'mixer'),
                                          ('bicopter_sim', 'imu'),
                                          ('bicopter_estimation', 'attitude_estimator')])
def test_a_node_with_little_work_per_message_never_loads_numba(ros_graph, package, exe):
    proc = ros_graph.start(package, exe)
    ros_graph.probe.get_parameters(f'/{exe}', ['use_sim_time'], timeout=120.0)
    assert proc.alive(), proc.output()
    maps = _maps(proc.pid)
    assert 'libpython' in maps or 'python' in maps
    assert 'llvmlite' not in maps, 'numba (llvmlite) is loaded'
