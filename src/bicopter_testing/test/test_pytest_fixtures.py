"""The ``ros_graph`` fixture in a pytest run of its own: a failed process test shows what its
processes printed, a passed one does not."""

import subprocess
import sys
import textwrap

GRAPH_TESTS = textwrap.dedent('''
    import sys

    from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401


    def child(graph, text):  # prints it in capitals, so a traceback's source line is not it
        graph.start_command([sys.executable, '-c', f'print({text!r}.upper())']).proc.wait(60)


    def test_fails(ros_graph):
        child(ros_graph, 'printed by the failed test child')
        assert False


    def test_passes(ros_graph):
        child(ros_graph, 'printed by the passed test child')
''')


def test_a_failed_test_reports_its_processes_output(tmp_path):
    (tmp_path / 'test_graph.py').write_text(GRAPH_TESTS)
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          'test_graph.py'], cwd=tmp_path, capture_output=True, text=True,
                         timeout=180)
    assert run.returncode == 1, run.stdout + run.stderr
    assert '1 failed, 1 passed' in run.stdout
    assert 'Captured stdout teardown' in run.stdout
    assert 'output of the processes the test started' in run.stdout
    assert 'PRINTED BY THE FAILED TEST CHILD' in run.stdout
    assert 'PRINTED BY THE PASSED TEST CHILD' not in run.stdout
