"""The entry point every node executable shares: init, spin, clean shutdown, one-line errors."""

from functools import partial
import os
import sys
import time
import traceback

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from . import jit
from .affinity import pin_from_env, prioritize_from_env
from .executors import make_executor, spin
from .params import ConfigError
from .stop_signals import StopSignals
from .teardown import StepBound, step_limit

TEARDOWN_CUT = 'not done after'  # what the line of a teardown step cut short says


def run_node(factory, args=None, executor=None):
    """Create the node with ``factory()``, spin it until Ctrl-C, SIGTERM or ``rclpy`` shutdown,
    tear it down and end the process.

    ``factory`` may return a list of nodes: they share one executor (a composed process). The
    executor is ``executor()`` when given (a node whose callbacks must wait in parallel, e.g.
    ``serial_bridge``'s multi-threaded one), else :func:`bicopter_common.executors.make_executor`'s
    (the C++ EventsExecutor unless ``BICOPTER_EXECUTOR=single``).

    ``BICOPTER_CPUS`` and ``BICOPTER_PRIORITY`` (:mod:`bicopter_common.affinity`) place the
    process before rclpy starts.

    Signals are :class:`~bicopter_common.stop_signals.StopSignals`' (rclpy's handlers are not
    installed): the first SIGINT or SIGTERM ends the spin after the callback that runs then, or
    skips it when it comes while the node is still being made (the factory should be quick:
    nodes load compiled kernels in the background, :func:`load_kernels_later`). The nodes'
    ``close()`` (if they have one) runs next, then rclpy destroys each entity, each node and the
    context with the context still valid, each step bounded by
    :class:`~bicopter_common.teardown.StepBound` (one line on stdout says which step was cut
    short), and the process ends with ``os._exit``: exit 0 after a stop as asked, 2 after a
    :class:`ConfigError` (bad parameter file, out-of-range start-up value, bad ``BICOPTER_CPUS``:
    one line on stderr instead of a traceback), 1 after an unexpected exception (its traceback).
    Nothing of the interpreter's finalisation runs: after the participant's goodbye nothing is
    left to do, and on a busy machine the finalisation of numba's and Fast DDS's objects took
    seconds. A second SIGINT changes nothing.
    """
    stop = StopSignals()
    bound = StepBound()
    try:
        pin_from_env()
        notice = prioritize_from_env()
    except ConfigError as exc:
        _end(2, f'error: {exc}')
    if notice:
        print(f'warning: {notice}', file=sys.stderr)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    status = 1
    try:
        if stop.received is None:
            made = factory()
            nodes = list(made) if isinstance(made, (list, tuple)) else [made]
            if stop.received is None:
                spinner = (executor or make_executor)()
                for node in nodes:
                    spinner.add_node(node)
                _start_later_loads()
                spin(spinner, until=stop.future)
        status = 0
    except ExternalShutdownException:
        status = 0
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        status = 2
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else 1
    except Exception:  # noqa: BLE001 - a bug: its traceback, then the same teardown
        traceback.print_exc()
        status = 1
    stop.stopping()
    for node in nodes:
        close = getattr(node, 'close', None)
        if close is not None:
            try:
                close()
            except Exception:  # noqa: BLE001 - the rest of the teardown still runs
                traceback.print_exc()
                status = 1
    names = ', '.join(n.get_name() for n in nodes) or 'node'
    bound.label, bound.status = f'[WARN] [{names}]', status
    limit = step_limit()
    for what, step in teardown_steps(nodes):
        bound.step(what, limit)
        step()
    bound.done()
    _end(status)


def teardown_steps(nodes):
    """``(words, callable)`` for each step of the middleware's teardown of ``nodes``: every
    timer, subscription, publisher, service and client, each node, then the context."""
    for node in nodes:
        name = node.get_name()
        for timer in list(node.timers):
            yield f'{name}: destroy a timer', partial(node.destroy_timer, timer)
        for sub in list(node.subscriptions):
            yield (f'{name}: destroy the subscription of {sub.topic_name}',
                   partial(node.destroy_subscription, sub))
        for pub in list(node.publishers):
            yield (f'{name}: destroy the publisher of {pub.topic_name}',
                   partial(node.destroy_publisher, pub))
        for srv in list(node.services):
            yield f'{name}: destroy the service {srv.srv_name}', partial(node.destroy_service, srv)
        for cli in list(node.clients):
            yield f'{name}: destroy the client of {cli.srv_name}', partial(node.destroy_client, cli)
        yield f'{name}: destroy the node', node.destroy_node
    yield 'shut the ROS context down (the participant says goodbye)', rclpy.try_shutdown


_later = []  # (node, warm) of load_kernels_later, started once the nodes spin


def load_kernels_later(node, warm):
    """Deferred kernel mode (:mod:`bicopter_common.jit`): once ``node`` spins, load the machine
    code of ``warm()``'s kernels in the background while the node answers with their Python;
    one line in its log when they are in use (or why they are not). Elsewhere: ``warm()`` now
    (eager: loaded before the first message) or nothing (interpreted)."""
    if jit.mode() == 'eager':
        warm()
    elif jit.mode() == 'deferred':
        _later.append((node, warm))


def _start_later_loads():
    if not _later:
        return
    loads = list(_later)
    _later.clear()
    t0, cpu0 = time.monotonic(), time.process_time()

    def warm_all():
        for _node, warm in loads:
            warm()

    def done(error):
        for node, _warm in loads:
            if error is None:
                node.get_logger().info(
                    f'compiled kernels in use after {time.monotonic() - t0:.1f} s '
                    f'({time.process_time() - cpu0:.1f} s of CPU in this process meanwhile)')
            else:
                node.get_logger().warning(f'compiled kernels not loaded ({error}): '
                                          'running their Python')

    jit.load_in_background(warm_all, name='kernels', done=done)


def _end(status, line=None):
    """End the process now with ``status`` (stdout and stderr flushed first)."""
    if line is not None:
        print(line, file=sys.stderr)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)
