"""The suite's hang watchdog (bicopter_testing.pytest_watchdog) in a pytest run of its own."""

import os
import subprocess
import sys
import textwrap

HANGING_TESTS = textwrap.dedent('''
    import signal
    import time


    def test_quick():
        pass


    def test_blocked_where_no_signal_reaches():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM, signal.SIGINT})
        time.sleep(90)
''')


def run_pytest(tmp_path, limit):
    (tmp_path / 'test_hang.py').write_text(HANGING_TESTS)
    env = dict(os.environ, BICOPTER_TEST_HANG_LIMIT_S=limit)
    return subprocess.run(
        [sys.executable, '-m', 'pytest', '-v', '-p', 'bicopter_testing.pytest_watchdog',
         '-p', 'no:cacheprovider', '-p', 'no:timeout', 'test_hang.py'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)


def test_a_test_blocked_beyond_the_limit_ends_the_run_with_every_stack(tmp_path):
    run = run_pytest(tmp_path, '3')
    assert run.returncode == 1, run.stdout + run.stderr
    assert 'test_hang.py::test_quick PASSED' in run.stdout
    assert 'Timeout (0:00:03)!' in run.stderr
    assert 'in test_blocked_where_no_signal_reaches' in run.stderr


def test_a_limit_that_is_not_a_number_is_refused_in_one_line(tmp_path):
    run = run_pytest(tmp_path, 'ten')
    assert run.returncode == 4
    assert "BICOPTER_TEST_HANG_LIMIT_S='ten' is not a number of seconds" in run.stderr
    assert 'Traceback' not in run.stderr
