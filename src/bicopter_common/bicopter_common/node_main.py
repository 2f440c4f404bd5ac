"""The entry point every node executable shares: init, spin, clean shutdown, one-line errors."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from .affinity import pin_from_env
from .executors import make_executor, spin
from .params import ConfigError
from .stop_signals import StopSignals
from .teardown import bound_teardown

TEARDOWN_LIMIT = 3.0  # s from the nodes' close() to the end of rclpy's teardown, at most
TEARDOWN_CUT = 'rclpy teardown not done'  # how the line of a teardown cut short begins


def run_node(factory, args=None, executor=None):
    """Create the node with ``factory()`` and spin it until Ctrl-C, SIGTERM or ``rclpy`` shutdown.

    ``factory`` may return a list of nodes: they share one executor (a composed process). The
    executor is ``executor()`` when given (a node whose callbacks must wait in parallel, e.g.
    ``serial_bridge``'s multi-threaded one), else :func:`bicopter_common.executors.make_executor`'s
    (the C++ EventsExecutor unless ``BICOPTER_EXECUTOR=single``).

    ``BICOPTER_CPUS`` (:mod:`bicopter_common.affinity`) pins the process before rclpy starts.

    Signals are :class:`~bicopter_common.stop_signals.StopSignals`' (rclpy's handlers are not
    installed): the first SIGINT or SIGTERM ends the spin after the callback that runs then; the
    nodes' ``close()`` (if they have one) and ``destroy_node()`` run next, with the context still
    valid, then the context shuts down, and the process exits 0. A second SIGINT changes nothing.
    Should the middleware's part of that (destroying the nodes, the context) not end within
    ``TEARDOWN_LIMIT`` s, one line on stderr says so and the process ends with the status it
    would have had (:mod:`bicopter_common.teardown`: Fast DDS 2.14 can deadlock there).

    A :class:`ConfigError` (bad parameter file, out-of-range start-up value, bad
    ``BICOPTER_CPUS``) prints one line on stderr and exits with status 2 instead of a traceback.
    """
    stop = StopSignals()
    try:
        pin_from_env()
    except ConfigError as exc:
        _fail(exc)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    status = 1  # what a teardown cut short exits with: 0 once the node stopped as asked
    try:
        if stop.received is None:
            made = factory()
            nodes = list(made) if isinstance(made, (list, tuple)) else [made]
            spinner = (executor or make_executor)()
            for node in nodes:
                spinner.add_node(node)
            spin(spinner, until=stop.future)
        status = 0
    except ExternalShutdownException:
        status = 0
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        status = 2
    finally:
        stop.stopping()
        for node in nodes:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
        names = ', '.join(n.get_name() for n in nodes) or 'node'
        bound_teardown(TEARDOWN_LIMIT, (
            f'[WARN] [{names}]: {TEARDOWN_CUT} {TEARDOWN_LIMIT:g} s after the node '
            f"stopped (Fast DDS 2.14's teardown deadlock, eProsima/Fast-DDS#6502): exiting "
            f'with status {status} without it'), status)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    if status == 2:
        sys.exit(2)


def _fail(exc):
    print(f'error: {exc}', file=sys.stderr)
    sys.exit(2)
