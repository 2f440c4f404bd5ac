"""What a node executable runs first: Ctrl-C honoured from its first instruction.

A console script (``ros2 run bicopter_sim plant``) imports its module before any of our code
runs; a node module imports rclpy, numpy, its cores and their messages, which takes most of a
second of CPU (seconds on a busy machine). Python's SIGINT handler raises ``KeyboardInterrupt``
wherever the import is, which prints a traceback, and a long native call delays it. So every
executable's console script is a :func:`node_main` of a light module (``<package>.executables``,
standard library only) that

1. makes SIGINT end the process at once with status 0: nothing has joined the ROS graph yet, so
   nothing is left to say goodbye to (SIGTERM keeps its default action); then unblocks SIGINT,
   which a parent that starts nodes (the launcher, the test harness: :func:`spawn_blocked`)
   blocks across the ``exec``, so that a Ctrl-C in the interpreter's own start-up, before any of
   this runs, waits here instead of killing the process by the signal;
2. sets the process's kernel mode (:func:`bicopter_common.jit.set_mode`: ``interpreted`` for a
   node whose per-message work is small, ``deferred`` for one that loads machine code while it
   already answers);
3. imports the node module and calls its ``main()``, whose ``run_node`` takes the signals over
   before ``rclpy.init`` (:mod:`bicopter_common.stop_signals`).
"""

from importlib import import_module
import os
import signal
import sys


def _exit_at_once(_signum, _frame):
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def node_main(module, kernels='interpreted'):
    """The console-script function of the executable whose ``main(args=None)`` is in
    ``module``; ``kernels`` is its kernel mode."""

    def main(args=None):
        signal.signal(signal.SIGINT, _exit_at_once)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        from . import jit
        jit.set_mode(kernels)
        return import_module(module).main(args)

    main.__qualname__ = main.__name__ = f'main_of_{module.rpartition(".")[2]}'
    return main


def spawn_blocked(popen, *args, **kwargs):
    """``popen(*args, **kwargs)`` (``subprocess.Popen``) with SIGINT blocked in the child until
    its entry point (:func:`node_main`) is ready for it: the signal mask is inherited across
    ``fork`` and ``exec``. For node executables only: a process that does not unblock SIGINT
    never sees it."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        return popen(*args, **kwargs)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
