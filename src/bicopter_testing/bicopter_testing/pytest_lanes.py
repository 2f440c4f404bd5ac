"""Pytest plugin: the two lanes. ``process`` marks a test that starts a process or joins a DDS
graph; ``scripts/test --fast`` runs the others (``-m "not process"``).

A test gets the marker without writing it when it uses a fixture of the process harness
(:data:`PROCESS_FIXTURES`) or its module imports ``subprocess``, ``multiprocessing``, ``rclpy``
or its context, the harness or a part of the harness that starts processes or joins a graph
(:data:`PROCESS_NAMES`); any other test that needs it says ``@pytest.mark.process`` (or
``pytestmark``).

A test without the marker that starts a process anyway (``subprocess``, ``os.fork``,
``os.posix_spawn``, ``multiprocessing``) or initialises an rclpy context fails with the name of
what it started, in every lane: a process test cannot hide in the fast lane. The failure is
recorded as well as raised, so code under test that catches the exception does not hide it.
"""

import contextlib
import multiprocessing.util
import os
import subprocess
import sys
import types

import pytest

MARKER = 'process'

#: Fixtures that give a test a graph of processes.
PROCESS_FIXTURES = frozenset({'ros_graph'})

#: Names of :mod:`bicopter_testing.harness` whose import makes a module's tests process tests
#: (``wait_until`` and the constants are plain helpers).
PROCESS_NAMES = frozenset({'Graph', 'GraphProbe', 'RosProcess', 'DomainLease', 'node_command',
                           'start_group', 'interrupt', 'interrupt_graph', 'interrupt_at'})

HARNESS = 'bicopter_testing.harness'

#: Modules whose import (or a function's from them) makes a module's tests process tests.
PROCESS_MODULES = frozenset({'subprocess', 'multiprocessing'})

#: Modules whose import (or a class's or function's from them) joins a graph: rclpy itself and
#: its context (serialisation and message modules do not).
GRAPH_MODULES = frozenset({'rclpy', 'rclpy.context'})

class OutsideLane(RuntimeError):
    """A test without the ``process`` marker started a process or joined a DDS graph."""


def starts_processes(module):
    """True when ``module``'s globals hold the harness, a module of :data:`PROCESS_MODULES` or
    :data:`GRAPH_MODULES` or a function or class of one, or one of the harness's
    :data:`PROCESS_NAMES`."""
    if module is None:
        return False
    harness = sys.modules.get(HARNESS)
    starters = {id(getattr(harness, n)) for n in PROCESS_NAMES if hasattr(harness, n)}
    for value in vars(module).values():
        if isinstance(value, types.ModuleType):
            if value is harness or value.__name__ in GRAPH_MODULES or \
                    value.__name__.split('.')[0] in PROCESS_MODULES:
                return True
        elif id(value) in starters or getattr(value, '__module__', None) in GRAPH_MODULES or \
                str(getattr(value, '__module__', '')).split('.')[0] in PROCESS_MODULES:
            return True
    return False


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker(MARKER) is not None:
            continue
        if PROCESS_FIXTURES & set(getattr(item, 'fixturenames', ())) or \
                starts_processes(getattr(item, 'module', None)):
            item.add_marker(MARKER)


def _guards(found):
    """``[(owner, name, replacement)]``: every way out of the process, each recording what it
    was asked to start in ``found`` and refusing."""
    def refuse(what):
        message = (f'this test {what} but is not marked "{MARKER}": mark it '
                   f'@pytest.mark.{MARKER} (scripts/test --fast runs only tests without it)')
        found.append(message)
        raise OutsideLane(message)

    def popen(self, args, *a, **kw):
        refuse(f'starts a process ({args!r})')

    def fork(*a, **kw):
        refuse('forks (os.fork)')

    def spawn(path, *a, **kw):
        refuse(f'spawns a process ({path!r})')

    def mp_spawn(path, args, passfds):
        refuse(f'starts a multiprocessing process ({args!r})')

    def rcl_init(self, *a, **kw):
        refuse('initialises an rclpy context (joins a DDS graph)')

    guards = [(subprocess.Popen, '__init__', popen), (os, 'fork', fork),
              (os, 'posix_spawn', spawn), (os, 'posix_spawnp', spawn),
              (multiprocessing.util, 'spawnv_passfds', mp_spawn)]
    try:
        from rclpy.context import Context
    except ImportError:  # a workspace without ROS: nothing joins a graph
        pass
    else:
        guards.append((Context, 'init', rcl_init))
    return guards


@contextlib.contextmanager
def _guarded(item):
    if item.get_closest_marker(MARKER) is not None:
        yield
        return
    found = []
    guards = _guards(found)
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in guards]
    for owner, name, replacement in guards:
        setattr(owner, name, replacement)
    try:
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)
    if found:
        pytest.fail(found[0], pytrace=False)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item):
    with _guarded(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item):
    with _guarded(item):
        return (yield)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    with _guarded(item):
        return (yield)
