"""What no process of ours prints, checked in every log the run's process tests wrote.

Runs after every other test (``after_all``, :mod:`bicopter_testing.pytest_node_logs`): the logs of
the harness's nodes, of ``bicopter launch`` runs and their nodes are all under the run's own
temporary directory by then.
"""

import re

import pytest

from bicopter_testing.pytest_node_logs import session_logs

#: A line of ``/bin/sh`` (``sh: 1: 0@: not found``): a process handed it a command, which no node
#: ever does; the teardown bound once did, with memory the interpreter had freed.
SHELL_LINE = re.compile(r'^(/bin/)?(da)?sh: ', re.M)


@pytest.mark.after_all
def test_no_process_log_holds_a_shell_line():
    found = []
    for log in session_logs():
        text = log.read_text(errors='replace')
        found += [f'{log}: {m.group(0)}{text[m.end():].partition(chr(10))[0]}'
                  for m in SHELL_LINE.finditer(text)]
    assert not found, '\n'.join(found[:20])


def test_the_shell_lines_seen_in_node_logs_are_recognised():
    seen = 'x\nsh: 1: 0@: not found\n[INFO] [plant]: ok\nsh: 1: pBn\u0599: not found\n'
    assert len(SHELL_LINE.findall(seen)) == 2
    assert not SHELL_LINE.search('[WARN] [imu]: ssh: refused\nbash_history\n')
