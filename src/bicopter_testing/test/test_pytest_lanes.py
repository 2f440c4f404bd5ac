"""The lanes (bicopter_testing.pytest_lanes) in pytest runs of their own: which tests get the
``process`` marker, and that a test without it cannot start a process or join a graph."""

import textwrap

import pytest

PLUGIN = ('-p', 'bicopter_testing.pytest_lanes', '-p', 'no:cacheprovider')

CONFTEST = '''
import pytest


@pytest.fixture
def ros_graph():
    return None
'''

# imports inside the tests: a module that imports subprocess or rclpy gets the marker
UNMARKED = '''
def test_runs_a_command():
    import subprocess
    subprocess.run(['true'], check=True)


def test_hides_the_refusal():
    import subprocess
    import sys
    try:
        subprocess.run([sys.executable, '-c', 'pass'])
    except Exception:
        pass


def test_joins_a_graph():
    from rclpy.context import Context
    Context().init()


def test_stays_in_process():
    assert sum(range(4)) == 6
'''

SORTED = {
    'test_fixture.py': 'def test_graph(ros_graph):\n    pass\n\n\ndef test_plain():\n    pass\n',
    'test_harness_user.py': 'from bicopter_testing.harness import Graph\n\n\n'
                            'def test_one():\n    assert Graph\n',
    'test_helper_user.py': 'from bicopter_testing.harness import wait_until\n\n\n'
                           'def test_one():\n    assert wait_until(lambda: True, 1.0)\n',
    'test_marked.py': 'import pytest\n\n\n@pytest.mark.process\ndef test_one():\n    pass\n',
    'test_subprocess_user.py': 'import subprocess\n\n\ndef test_one():\n    assert subprocess\n',
    'test_rclpy_user.py': 'from rclpy.context import Context\n\n\n'
                          'def test_one():\n    assert Context\n',
}


def test_a_test_without_the_marker_cannot_start_a_process_or_join_a_graph(pytester):
    pytester.makepyfile(test_unmarked=UNMARKED)
    result = pytester.runpytest_inprocess(*PLUGIN)
    result.assert_outcomes(passed=1, failed=3)
    why = {r.nodeid.split('::')[1]: r.longreprtext
           for r in result.reprec.getreports('pytest_runtest_logreport') if r.failed}
    assert "this test starts a process (['true'])" in why['test_runs_a_command']
    assert 'this test starts a process' in why['test_hides_the_refusal']
    assert 'initialises an rclpy context' in why['test_joins_a_graph']
    assert all('is not marked "process"' in text for text in why.values())


def test_the_harness_fixture_and_the_harness_import_give_the_marker(pytester):
    pytester.makeconftest(CONFTEST)
    pytester.makepyfile(**SORTED)
    result = pytester.runpytest_inprocess(*PLUGIN, '-m', 'not process', '--collect-only', '-q')
    fast = {line for line in result.stdout.lines if '::' in line}
    assert fast == {'test_fixture.py::test_plain', 'test_helper_user.py::test_one'}


@pytest.mark.process
def test_a_test_with_the_marker_starts_processes(pytester):
    pytester.makepyfile(test_marked=textwrap.dedent('''
        import subprocess

        import pytest


        @pytest.mark.process
        def test_runs_a_command():
            subprocess.run(['true'], check=True)
    '''))
    pytester.runpytest_inprocess(*PLUGIN).assert_outcomes(passed=1)
