"""SIGINT and SIGTERM as a request to stop, taken by one thread, never raised inside a callback.

Why not rclpy's own handling: ``rclpy.init`` installs a C handler that (1) calls Python's, so a
``KeyboardInterrupt`` is raised at whatever bytecode the main thread runs next — inside a
subscription callback that the C++ EventsExecutor called (pybind11 then throws through a
destructor: ``terminate called … KeyboardInterrupt``, exit −6) or inside ``rclpy.try_shutdown``
(``_logging_fini``, exit −2) — and (2) shuts every context down from its own thread while a
callback may be publishing (``[FATAL] … publisher's context is invalid``). Under ``ros2 launch`` a
Ctrl-C gives each node two SIGINTs (the terminal's to the process group, then launch's own), so
the second one lands in the middle of the first one's clean-up: seen in 3 of 5 launches.

Here instead: Python's C-level handler writes the signal number into a pipe
(:func:`signal.set_wakeup_fd`) from whatever thread the kernel picked, the Python-level handler
does nothing, and one thread reads the pipe. The first signal completes :attr:`StopSignals.future`
(the executor's spin ends after the callback running then; the node is then closed and the
context shut down in the main thread, in that order). A repeated SIGINT is ignored (launch's
second one); a SIGTERM while already stopping — launch's escalation after its 5 s timeout, or our
launcher's after 8 s — ends the process at once with status 143 and one line on stderr.
"""

import os
import signal
import sys
import threading

from rclpy.task import Future

WATCHED = (signal.SIGINT, signal.SIGTERM)
TERMINATED = 128 + signal.SIGTERM


def _recorded(_signum, _frame):
    """The Python-level handler: nothing; the pipe already carries the signal."""


class StopSignals:
    """Route SIGINT/SIGTERM to :attr:`future` (its result: the first signal's number).

    Call from the main thread, before any other thread of the process exists if possible (a
    signal that arrives earlier is Python's usual ``KeyboardInterrupt``).
    """

    def __init__(self):
        self.future = Future()
        self._read, write = os.pipe()
        os.set_blocking(write, False)
        signal.set_wakeup_fd(write, warn_on_full_buffer=False)
        for sig in WATCHED:
            signal.signal(sig, _recorded)
        self._thread = threading.Thread(target=self._wait, name='stop_signals', daemon=True)
        self._thread.start()

    def stopping(self):
        """Main thread, once the spin has ended: from now on SIGINT is ignored and SIGTERM ends
        the process at once (the default action).

        Python resets its signal handlers to the default action when the interpreter finalizes
        (after ``main`` returned, while DDS threads are still being torn down), so a late SIGINT
        would kill the process (status −2); an ignored signal stays ignored through that. The
        default SIGTERM needs no Python code to act, so it also ends a teardown stuck inside the
        middleware while holding the GIL (launch's escalation after its 5 s timeout).
        """
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    @property
    def received(self):
        """The first signal's number, or None."""
        return self.future.result() if self.future.done() else None

    def _wait(self):
        while True:
            try:
                data = os.read(self._read, 64)
            except OSError:
                return
            if not data:
                return
            for signum in data:
                self._on_signal(signum)

    def _on_signal(self, signum):
        if signum not in WATCHED:
            return
        if not self.future.done():
            self.future.set_result(signum)
        elif signum == signal.SIGTERM:
            print(f'error: SIGTERM while stopping after {signal.Signals(self.received).name}: '
                  'exiting at once', file=sys.stderr, flush=True)
            os._exit(TERMINATED)
