"""A bound on each step of the middleware's teardown, which can hang with the GIL held.

When a node has stopped (its spin ended, its own ``close()`` ran: bags flushed, the board told to
disarm), what is left is rclpy destroying its timers, subscriptions, publishers, services and
clients, the node, and the context's DDS participant, whose goodbye tells the peers at once that
the node has left. Fast DDS 2.14 can deadlock there: a reader's or writer's destruction waits on
the participant's event thread while that thread, removing a peer that left at the same moment
(every node of a graph takes Ctrl-C at once), waits on a lock the destroying thread holds
(eProsima/Fast-DDS#6502). On a busy machine the same steps can also be merely slow.

rclpy's destroy calls hold the GIL (a Python thread does not run while one is blocked: seen with
gdb holding ``rcl_service_fini``), so no Python timer can notice. A POSIX timer whose expiry
calls a C function in a native thread can, and :class:`StepBound` arms two per step: if the step
has not returned ``seconds`` later, one ``puts(3)`` a line that was written at arming time into
memory that is never freed (``malloc``: neither the interpreter nor its finalisation touches it),
and ``EXIT_AFTER`` later the other calls ``_exit(2)`` with the status the process would have had.
Neither runs a command or reads memory the interpreter owns. Each step re-arms both, so a
teardown that is slow but moving is never cut: only a step that does not end is.

The line says what is known: which step did not end in how long, and that the middleware is
either stuck or starved of CPU — the bound cannot tell the two apart.
"""

import ctypes
import os
import sys

SIGEV_THREAD = 2  # <signal.h>: the expiry calls a function in a new thread
CLOCK_MONOTONIC = 1
IONBF = 2  # <stdio.h> _IONBF: unbuffered
EXIT_AFTER = 0.3  # s from the line to _exit, for the line to reach its reader
STEP_LIMIT = 3.0  # s a step may take on an idle machine
MAX_LIMIT = 30.0  # s, the most a step may take however busy the machine is


def step_limit(base=STEP_LIMIT):
    """``base`` (s) scaled by how busy the machine is: × the 1-minute load average per CPU this
    process may use, when that is above 1; at most :data:`MAX_LIMIT`."""
    try:
        per_cpu = os.getloadavg()[0] / max(1, len(os.sched_getaffinity(0)))
    except (OSError, AttributeError):
        per_cpu = 1.0
    return min(MAX_LIMIT, base * max(1.0, per_cpu))


class _SigEvent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) with the ``SIGEV_THREAD`` member of its union."""

    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p),
                ('pad', ctypes.c_char * 32)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('interval', _TimeSpec), ('value', _TimeSpec)]


class StepBound:
    """Bound each step of a teardown: :meth:`step` before each, :meth:`done` after the last.

    Make it when the process starts, before any C code writes to ``stdout`` (it makes C's
    ``stdout`` unbuffered, so that a line written by a timer is out before ``_exit``); set
    :attr:`label` (heads the line: ``[WARN] [mixer]``) and :attr:`status` (what the process exits
    with when a step is cut) before the first step. Where the timers cannot be had (a libc other
    than glibc), :attr:`armed` is False and nothing is bounded.
    """

    def __init__(self, label='[WARN] [node]', status=0):
        self.label = label
        self.status = status
        self._say = self._exit = None
        try:
            self._libc = ctypes.CDLL(None, use_errno=True)  # the process's own: puts, _exit
            self._rt = ctypes.CDLL('librt.so.1', use_errno=True)  # timer_* (libc since 2.34)
            self._libc.malloc.restype = ctypes.c_void_p
            self._libc.malloc.argtypes = [ctypes.c_size_t]
            self._libc.setvbuf(ctypes.c_void_p.in_dll(self._libc, 'stdout'), None, IONBF, 0)
        except (OSError, AttributeError, ValueError):
            self.armed = False
        else:
            self.armed = True

    def step(self, what, seconds):
        """The step ``what`` (words: 'destroy the subscription of /imu/data_raw') starts now and
        gets ``seconds`` (s) to end."""
        if not self.armed:
            return
        sys.stdout.flush()
        sys.stderr.flush()
        line = (f'{self.label}: teardown step "{what}" not done after {seconds:.1f} s (the '
                f'middleware is stuck, e.g. in Fast DDS 2.14\'s teardown deadlock '
                f'eProsima/Fast-DDS#6502, or starved of CPU): exiting with status {self.status} '
                f'without the rest; peers drop this node when its lease runs out').encode()
        text = self._libc.malloc(len(line) + 1)  # never freed
        if not text:
            return
        ctypes.memmove(text, line + b'\0', len(line) + 1)
        try:
            if self._exit is None:
                self._exit = self._timer(self._libc._exit, self.status)
            self._drop_say()
            self._say = self._timer(self._libc.puts, text)
            self._set(self._say, seconds)
            self._set(self._exit, seconds + EXIT_AFTER)
        except OSError:
            self.armed = False

    def done(self):
        """The teardown ended: disarm the timers."""
        if self.armed and self._exit is not None:
            self._drop_say()
            self._set(self._exit, 0.0)

    def _drop_say(self):
        if self._say is not None:
            self._rt.timer_delete(self._say)
            self._say = None

    def _timer(self, function, value):
        """A timer that calls the C ``function(value)`` in a new native thread when it expires."""
        event = _SigEvent(value=value, notify=SIGEV_THREAD,
                          function=ctypes.cast(function, ctypes.c_void_p).value)
        timer = ctypes.c_void_p()
        if self._rt.timer_create(CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
            raise OSError(ctypes.get_errno(), 'timer_create failed')
        return timer

    def _set(self, timer, seconds):
        """Expire ``timer`` ``seconds`` (s) from now; 0 disarms it."""
        whole = int(seconds)
        spec = _ITimerSpec(value=_TimeSpec(whole, int((seconds - whole) * 1e9)))
        if self._rt.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
            raise OSError(ctypes.get_errno(), 'timer_settime failed')
