"""The executor every node process spins: rclpy's C++ ``EventsExecutor`` where it exists.

Why: with rclpy's pure-Python ``SingleThreadedExecutor`` a callback costs ~150 µs of executor
bookkeeping (the wait set is rebuilt on every wake-up). At the loop's 357 Hz, with ~2 100 messages
per second through seven processes, that alone saturates two cores: the zero-work stand-in chain
of ``benchmarks/bench_graph.py`` measured p50 10.3 ms, p99 24.7 ms, 1.4 % commands missed.
``rclpy.experimental.EventsExecutor`` (C++, in rclpy ≥ 7.1.5 on Jazzy) dispatches from rmw event
callbacks: the same chain measured p50 2.5 ms, p99 9.0 ms, 0 % missed (docs/launch.md).

Choice: environment variable ``BICOPTER_EXECUTOR`` = ``events`` (default) or ``single`` (the
classic executor, also the fallback when this rclpy has no EventsExecutor).

A quirk worked around here: in rclpy 7.1.6 ``EventsExecutor.spin()`` and
``spin_until_future_complete(f)`` without a timeout busy-wait at 100 % CPU and ignore SIGINT;
with a finite timeout they sleep properly, so :func:`spin` loops on waits of
:data:`SPIN_SLICE_S` until the context shuts down or its ``until`` future is done (how
``run_node`` stops on a signal). A future completed from another thread ends a wait of the
EventsExecutor only once the callbacks queued before it have run: with one-second waits, a
plant busy with its periods took seconds to notice Ctrl-C on a busy machine
(``benchmarks/bench_shutdown.py --startup``).
"""

import os

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future

from .params import ConfigError

ENV = 'BICOPTER_EXECUTOR'
#: s of one spin_until_future_complete in :func:`spin`: the EventsExecutor notices a future done
#: from another thread only between slices when callbacks keep it busy
SPIN_SLICE_S = 0.1
CHOICES = ('events', 'single')


def executor_kind():
    """``'events'`` or ``'single'``: what :func:`make_executor` will build here; ConfigError
    (a ValueError) for another value of the variable."""
    kind = os.environ.get(ENV, 'events').strip().lower() or 'events'
    if kind not in CHOICES:
        raise ConfigError(f'{ENV}={kind!r}: must be one of {", ".join(CHOICES)}')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor  # noqa: F401
        except ImportError:
            return 'single'
    return kind


def make_executor(context=None):
    """A new executor of :func:`executor_kind` on ``context`` (default context if None)."""
    if executor_kind() == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(executor, context=None, until=None):
    """Spin ``executor`` until ``context`` shuts down or the future ``until`` is done.

    ``until`` (an ``rclpy.task.Future``, e.g. :class:`bicopter_common.stop_signals.StopSignals`'
    future) may be completed from any thread: the spin ends after the callback running then, at
    most :data:`SPIN_SLICE_S` later.

    A signal that lands while the EventsExecutor hands a message to Python can surface as
    pybind11's ``RuntimeError: Unable to convert call argument '0' to Python object`` (seen in
    ~1 of 160 shutdowns of a launched graph under rclpy's own signal handling): once the context
    is down, that error is the shutdown and spinning ends quietly; otherwise it is raised.
    """
    target = Future() if until is None else until
    while rclpy.ok(context=context) and not target.done():
        try:
            executor.spin_until_future_complete(target, timeout_sec=SPIN_SLICE_S)
        except RuntimeError:
            if rclpy.ok(context=context):
                raise
            return
