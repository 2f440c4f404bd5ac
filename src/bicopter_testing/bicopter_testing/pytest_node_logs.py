"""Pytest plugin: a temporary directory of the run's own; tests that run after all others.

Every process a test starts (harness nodes, ``bicopter launch`` and its nodes, benchmarks run as
tests) writes its log under the temporary directory, so the plugin gives the run one of its own
(``TMPDIR``, inherited by every child; pytest's ``tmp_path`` lives there too) and names it in
``BICOPTER_TEST_TMPDIR``. Tests marked ``after_all`` run after every other test:
``tests/test_node_logs.py`` reads each ``*.log`` then and fails on lines that no process of ours
may print (a shell's, for one). The directory is removed at the end of a run that passed.
"""

import os
from pathlib import Path
import shutil
import tempfile

import pytest

ENV = 'BICOPTER_TEST_TMPDIR'
_OWN = pytest.StashKey[str]()


def pytest_configure(config):
    config.addinivalue_line('markers', 'after_all: runs after every other test of the run')
    if os.environ.get(ENV):  # a nested pytest run keeps its parent's directory
        return
    own = tempfile.mkdtemp(prefix='bicopter-tests-')
    os.environ[ENV] = os.environ['TMPDIR'] = own
    tempfile.tempdir = None  # gettempdir() reads TMPDIR again
    config.stash[_OWN] = own


def pytest_collection_modifyitems(items):
    items.sort(key=lambda item: item.get_closest_marker('after_all') is not None)


def pytest_sessionfinish(session, exitstatus):
    own = session.config.stash.get(_OWN, None)
    if own is not None and exitstatus == 0:
        shutil.rmtree(own, ignore_errors=True)


def session_logs():
    """Every ``*.log`` file under the run's temporary directory so far."""
    root = os.environ.get(ENV)
    return sorted(Path(root).rglob('*.log')) if root else []
