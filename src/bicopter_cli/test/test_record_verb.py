"""``bicopter record``: positional arguments are topics, as in ``ros2 bag record``; a bag path
given as one is refused in one line naming ``-o``, and a named topic that never appears is one
warning line."""

import subprocess
import sys

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_testing.harness import wait_until

CLI = [sys.executable, '-m', 'bicopter_cli.main']


def test_a_directory_as_topic_is_refused_naming_o(tmp_path):
    done = subprocess.run([*CLI, 'record', 'runs/'], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "'runs/' is not a topic name" in lines[0], done.stderr
    assert '-o runs/' in lines[0]
    assert list(tmp_path.iterdir()) == []  # no bag was started


def test_a_named_topic_that_never_appears_is_one_warning(ros_graph, tmp_path):  # noqa: F811
    bag = tmp_path / 'bag'
    proc = ros_graph.start_command([*CLI, 'record', '-o', str(bag), 'attitude', 'no_such/topic'],
                                   label='record')
    wait_until(lambda: 'no publisher of' in proc.output() or not proc.alive(), 120,
               what='the missing-topic warning')
    assert proc.alive(), proc.output()
    assert proc.stop() == 0
    warnings = [line for line in proc.output().splitlines() if 'no publisher of' in line]
    assert len(warnings) == 1, proc.output()
    assert '/attitude, /no_such/topic' in warnings[0], warnings[0]
    assert (bag / 'metadata.yaml').exists()
