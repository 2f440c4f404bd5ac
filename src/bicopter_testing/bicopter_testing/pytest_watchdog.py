"""Pytest plugin: a test stuck where no signal reaches it ends the run, with every thread's stack.

pytest-timeout (``timeout`` in pyproject.toml) interrupts a test with SIGALRM, which Python only
handles between bytecodes of the main thread. A thread blocked inside C never gets there; Fast DDS
2.14's teardown deadlock (eProsima/Fast-DDS#6502, docs/launch.md) once blocked the suite's own
process that way, a hang only CI's limit would have ended. This plugin arms
:func:`faulthandler.dump_traceback_later`, whose watchdog is a C thread: when one test (set-up,
call and teardown together) takes longer than ``BICOPTER_TEST_HANG_LIMIT_S`` seconds (default
:data:`DEFAULT_LIMIT_S`), it prints every thread's Python stack to the terminal and exits the
process with status 1.
"""

import faulthandler
import os
import sys

import pytest

#: Seconds one test may take before the run is ended: twice pytest-timeout's 300 s, so a test that
#: hangs in Python is reported by pytest-timeout first.
DEFAULT_LIMIT_S = 600.0

_LIMIT = pytest.StashKey[float]()
_STDERR = pytest.StashKey[int]()


def limit_s():
    """The limit from ``BICOPTER_TEST_HANG_LIMIT_S``, or :data:`DEFAULT_LIMIT_S`."""
    value = os.environ.get('BICOPTER_TEST_HANG_LIMIT_S', '')
    try:
        limit = float(value) if value else DEFAULT_LIMIT_S
    except ValueError:
        raise pytest.UsageError(
            f'BICOPTER_TEST_HANG_LIMIT_S={value!r} is not a number of seconds') from None
    if not limit > 0:
        raise pytest.UsageError(f'BICOPTER_TEST_HANG_LIMIT_S={value!r} must be above 0')
    return limit


def pytest_configure(config):
    config.stash[_LIMIT] = limit_s()
    # a copy of the terminal's stderr: during a test pytest points fd 2 at its capture file,
    # which nobody reads once the process has exited
    config.stash[_STDERR] = os.dup(sys.__stderr__.fileno())


def pytest_unconfigure(config):
    if _STDERR in config.stash:  # not when pytest_configure refused the limit
        os.close(config.stash[_STDERR])


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    faulthandler.dump_traceback_later(item.config.stash[_LIMIT], exit=True,
                                      file=item.config.stash[_STDERR])
    try:
        return (yield)
    finally:
        faulthandler.cancel_dump_traceback_later()
