"""Pytest fixtures for process tests; a package's ``test/conftest.py`` imports them."""

import pytest

from .testing import Graph


@pytest.fixture
def ros_graph(tmp_path):
    """A :class:`~bicopter_common.testing.Graph` on a private domain, torn down after the test."""
    graph = Graph(tmp_path)
    try:
        yield graph
    finally:
        graph.close()
