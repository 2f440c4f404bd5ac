"""BICOPTER_CPUS and BICOPTER_PRIORITY: parsing, the lockstep default, a node process whose threads
all obey them, and one line where a priority is not permitted."""

import os
from pathlib import Path
import subprocess
import sys

import pytest

from bicopter_common import affinity
from bicopter_common.env import ros_environment
from bicopter_common.params import ConfigError
from bicopter_testing.harness import DomainLease, GraphProbe, node_command

AVAILABLE = sorted(os.sched_getaffinity(0))


@pytest.mark.parametrize('text, cpus', [('0', {0}), (' 0 ', {0}), ('0-0', {0}),
                                        (f'0,{AVAILABLE[-1]}', {0, AVAILABLE[-1]})])
def test_parse_cpus(text, cpus):
    assert affinity.parse_cpus(text) == cpus
    assert affinity.parse_cpus(affinity.format_cpus(cpus)) == cpus


@pytest.mark.parametrize('text', ['', 'a', '1-0', '-1', '0,', '0-1-2'])
def test_parse_cpus_refuses_garbage_naming_the_variable(text):
    with pytest.raises(ConfigError, match='BICOPTER_CPUS'):
        affinity.parse_cpus(text)


def test_parse_cpus_refuses_cpus_this_process_may_not_use():
    with pytest.raises(ConfigError, match='may only use CPUs'):
        affinity.parse_cpus(str(AVAILABLE[-1] + 1), what='--cpus')


def test_lockstep_default_is_the_last_cpu_when_there_are_two():
    chosen = affinity.lockstep_loop_cpus()
    assert chosen == ({AVAILABLE[-1]} if len(AVAILABLE) >= 2 else None)


def _allowed(pid):
    """``{thread id: 'Cpus_allowed_list'}`` of every thread of ``pid``."""
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        for line in (task / 'status').read_text().splitlines():
            if line.startswith('Cpus_allowed_list:'):
                out[task.name] = line.split(':', 1)[1].strip()
    return out


def test_node_process_threads_all_run_on_the_given_cpu():
    lease = DomainLease()
    env = {**ros_environment(domain_id=lease.domain_id), affinity.ENV: str(AVAILABLE[-1])}
    proc = subprocess.Popen(node_command('bicopter_control', 'setpoint'), env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    probe = GraphProbe(lease.domain_id)
    try:
        probe.wait_until(lambda: ('setpoint', '/') in probe.node.get_node_names_and_namespaces(),
                         60, 'the setpoint node')
        threads = _allowed(proc.pid)
        assert len(threads) > 3  # DDS and executor threads, not just the main one
        assert set(threads.values()) == {str(AVAILABLE[-1])}
    finally:
        probe.close()
        os.killpg(proc.pid, 2)
        proc.wait(30)
        lease.release()


def test_a_bad_value_is_one_line_and_exit_2():
    env = {**os.environ, affinity.ENV: '1-0'}
    r = subprocess.run([sys.executable, '-m', 'bicopter_common.run', 'bicopter_control',
                        'setpoint'], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["error: BICOPTER_CPUS '1-0': write CPU numbers "
                                             "like 1, 0,2 or 0-3"]


def test_loop_cpus_option():
    last = affinity.format_cpus({AVAILABLE[-1]})
    assert affinity.loop_cpus('auto', 'lockstep') == (last if len(AVAILABLE) >= 2 else None)
    assert affinity.loop_cpus('auto', 'realtime') is None
    assert affinity.loop_cpus('all', 'lockstep') is None and affinity.loop_cpus(None, 'x') is None
    assert affinity.loop_cpus('0', 'realtime') == '0'
    with pytest.raises(ConfigError, match="cpus 'x'"):
        affinity.loop_cpus('x', 'lockstep')


@pytest.mark.parametrize('text, nice', [('nice:-10', -10), (' NICE:5 ', 5), ('normal', None),
                                        ('', None), ('nice:19', 19), ('nice:-20', -20)])
def test_parse_priority(text, nice):
    assert affinity.parse_priority(text) == nice


@pytest.mark.parametrize('text', ['nice:-21', 'nice:20', 'nice', 'rr:10', 'high', 'nice:x'])
def test_parse_priority_refuses_what_it_cannot_apply_naming_the_forms(text):
    with pytest.raises(ConfigError, match='write nice:N with N from -20 to 19, or normal'):
        affinity.parse_priority(text)


def test_a_priority_not_permitted_is_one_line_and_no_error(monkeypatch):
    def refuse(*_):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setenv(affinity.PRIORITY_ENV, 'nice:-10')
    monkeypatch.setattr(os, 'setpriority', refuse)
    assert affinity.prioritize_from_env() == (
        'BICOPTER_PRIORITY nice:-10 not applied (needs root or CAP_SYS_NICE): running at normal '
        'priority, sharing the CPU with other work')
    monkeypatch.delenv(affinity.PRIORITY_ENV)
    assert affinity.prioritize_from_env() is None


def test_a_node_process_takes_its_priority():
    lease = DomainLease()
    env = {**ros_environment(domain_id=lease.domain_id), affinity.PRIORITY_ENV: 'nice:3'}
    proc = subprocess.Popen(node_command('bicopter_control', 'setpoint'), env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    probe = GraphProbe(lease.domain_id)
    try:
        probe.wait_until(lambda: ('setpoint', '/') in probe.node.get_node_names_and_namespaces(),
                         60, 'the setpoint node')
        assert os.getpriority(os.PRIO_PROCESS, proc.pid) == 3
        group = Path(f'/proc/{proc.pid}/autogroup')
        if group.exists():  # its own session (start_new_session): its session group too
            assert group.read_text().split()[-1] == '3', group.read_text()
    finally:
        probe.close()
        os.killpg(proc.pid, 2)
        proc.wait(30)
        lease.release()
