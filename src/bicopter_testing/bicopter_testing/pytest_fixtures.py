"""Pytest fixtures for process tests; a package's ``test/conftest.py`` imports them."""

import pytest

from .harness import Graph


@pytest.fixture
def ros_graph(request, tmp_path):
    """A :class:`~bicopter_testing.harness.Graph` on a private domain, torn down after the test.

    When the test failed, the end of every process's output is printed once they are stopped
    (pytest shows it as the test's "Captured stdout teardown"): the log files are in
    ``tmp_path``, which a CI run does not keep.
    """
    failed_before = request.session.testsfailed
    graph = Graph(tmp_path)
    try:
        yield graph
    finally:
        graph.close()
        if request.session.testsfailed > failed_before and graph.processes:
            print(f'output of the processes the test started (logs in {tmp_path}):\n'
                  f'{graph.logs()}')
