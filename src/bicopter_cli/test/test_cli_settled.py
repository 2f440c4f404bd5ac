"""The graph verbs give the same answer call after call on a loaded machine.

Each ``bicopter`` call is a fresh participant that learns the graph piece by piece; on a busy
machine a verb that answers after a fixed spin prints part of the graph. Here the testbed graph
runs beside two busy loops (on top of whatever else loads the machine), and every call must give
the graph's real node and topic set.
"""

from contextlib import contextmanager
import subprocess
import sys

import pytest

from bicopter_common.env import ros_environment
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401

LAUNCHED = {'/plant', '/imu', '/attitude_estimator', '/pid_roll', '/pid_pitch', '/pid_yaw',
            '/mixer', '/setpoint'}
#: calls in a row (each takes a minute or more at a load of 50 on 2 cores: the test's budget)
CALLS = 2
TOPIC_CALLS = 2


@contextmanager
def busy_loops(n=2):
    loops = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(n)]
    try:
        yield
    finally:
        for p in loops:
            p.kill()
            p.wait()


def bicopter(domain_id, *argv):
    """``bicopter ARGV…`` in its own process on the test's domain: (exit status, out, err)."""
    done = subprocess.run([sys.executable, '-m', 'bicopter_cli.main', *argv],
                          env=ros_environment(domain_id=domain_id), capture_output=True,
                          text=True, timeout=900)
    return done.returncode, done.stdout, done.stderr


def start_testbed(ros_graph):  # noqa: F811
    """The testbed profile's nodes in real time, each a process of the harness (the launcher
    gives up on a graph that takes over a minute to start; these stay up until stopped)."""
    from bicopter_bringup.launcher import plan
    _, _, commands = plan('testbed', clock='realtime', cpus='all', priority='normal')
    for name, argv in commands:
        ros_graph.start_command(argv, label=name)


def node_names(probe):
    return {'/' + n for n in probe.node.get_node_names()}


@pytest.mark.process
@pytest.mark.timeout(590)
def test_calls_in_a_row_give_the_real_graph(ros_graph):  # noqa: F811
    domain = ros_graph.domain_id
    with busy_loops():
        start_testbed(ros_graph)
        probe = ros_graph.probe
        probe.wait_until(lambda: LAUNCHED <= node_names(probe), timeout=400,
                         what='the testbed nodes')
        nodes = [bicopter(domain, 'node', 'list') for _ in range(CALLS)]
        topics = [bicopter(domain, 'topic', 'list') for _ in range(TOPIC_CALLS)]
        real_nodes = sorted(node_names(probe))
        real_topics = sorted(n for n, _ in probe.node.get_topic_names_and_types()
                             if not n.startswith('/_') and '/_' not in n)
    assert [n[1].split() for n in nodes] == [real_nodes] * CALLS, nodes
    assert [t[1].split() for t in topics] == [real_topics] * TOPIC_CALLS, topics


@pytest.mark.process
@pytest.mark.timeout(590)
def test_start_up_topic_info_and_a_misspelt_node(ros_graph):  # noqa: F811
    domain = ros_graph.domain_id
    with busy_loops():
        start_testbed(ros_graph)
        # during start-up, with the default --timeout: hz waits for the publisher (the topic may
        # first appear through the estimator's subscription) and its first message, and answers
        hz = bicopter(domain, 'topic', 'hz', 'imu/data_raw', '--duration', '3')
        probe = ros_graph.probe
        probe.wait_until(lambda: LAUNCHED <= node_names(probe), timeout=400,
                         what='the testbed nodes')
        info = bicopter(domain, 'topic', 'info', '/attitude')
        typo = bicopter(domain, 'param', 'get', 'pid_rol', 'kp')
    rc, out, err = hz
    assert rc == 0 and 'average rate:' in out, (rc, out, err, ros_graph.logs())
    rc, out, err = info
    assert rc == 0 and 'Publisher count: 1\n' in out, (out, err)
    rc, _, err = typo
    assert rc == 1 and err.startswith('Node not found: /pid_rol') and '/pid_roll' in err, err
    assert 'Traceback' not in err
