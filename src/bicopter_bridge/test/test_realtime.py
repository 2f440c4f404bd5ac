"""The link thread at real-time priority where the OS permits it, one line where it does not
(issue 24 item 6). Both paths run for real: the refusal in a child process that has lost the
permission (``setpriv --bounding-set -sys_nice`` for root, an rtprio limit of 0 otherwise)."""

import json
import os
import shutil
import subprocess
import sys
import threading
import time

import pytest

from bicopter_bridge.link import SerialLink
from bicopter_bridge.realtime import make_realtime


def permitted(priority=20):
    """Whether this process may put a thread at SCHED_FIFO ``priority`` (tried on a thread of
    its own, which then ends)."""
    got = []
    t = threading.Thread(target=lambda: got.append(make_realtime(priority)[0]))
    t.start()
    t.join()
    return got[0]


def wait(pred, timeout=20.0, what='condition'):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        time.sleep(0.01)


@pytest.mark.skipif(not permitted(), reason='this host does not permit SCHED_FIFO (no '
                                             'CAP_SYS_NICE, rtprio limit 0)')
def test_the_link_thread_runs_at_fifo_where_permitted():
    heard = []
    link = SerialLink('socket://127.0.0.1:9', rt_priority=20, backoff_max=0.1,
                      on_scheduling=lambda applied, text: heard.append((applied, text)))
    link.start()
    try:
        wait(lambda: heard, what='the scheduling notice')
        tid = link._thread.native_id
        assert os.sched_getscheduler(tid) == os.SCHED_FIFO
        assert os.sched_getparam(tid).sched_priority == 20
        assert heard == [(True, 'SCHED_FIFO priority 20')] and link.scheduling == heard[0][1]
        wait(lambda: link.n['open_failures'] >= 2, what='the thread at work')
    finally:
        link.stop()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only the link thread


CHILD = """
import json, resource, time
from bicopter_bridge.link import SerialLink
resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
heard = []
link = SerialLink('socket://127.0.0.1:9', rt_priority=20, backoff_max=0.1,
                  on_scheduling=lambda applied, text: heard.append((applied, text)))
link.start()
deadline = time.monotonic() + 20
while link.n['open_failures'] < 2 and time.monotonic() < deadline:
    time.sleep(0.01)
link.stop()
print(json.dumps({'heard': heard, 'failures': link.n['open_failures']}))
"""


def test_where_it_is_refused_one_line_says_why_and_the_link_runs_on():
    argv = [sys.executable, '-c', CHILD]
    if os.geteuid() == 0:
        if shutil.which('setpriv') is None:
            pytest.skip('running as root without setpriv to drop CAP_SYS_NICE')
        argv = ['setpriv', '--bounding-set', '-sys_nice'] + argv
    out = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    heard = got['heard']
    assert len(heard) == 1 and heard[0][0] is False
    text = heard[0][1]
    assert text.startswith('rt_priority 20 not applied (') and '\n' not in text
    assert 'CAP_SYS_NICE' in text and 'normal scheduling' in text
    assert got['failures'] >= 2  # it went on trying to open the port


def test_a_priority_outside_the_range_is_refused_with_the_range():
    assert make_realtime(50) == (False, 'rt_priority 50 is outside 1..49')
