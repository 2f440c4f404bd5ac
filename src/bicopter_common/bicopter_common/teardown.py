"""A bound on the middleware's teardown, which Fast DDS 2.14 can deadlock.

When a node has stopped (its spin ended, its own ``close()`` ran: bags flushed, the board told to
disarm), what is left is rclpy destroying its publishers, subscriptions and services and the
context's participant. Fast DDS 2.14 can deadlock there: a reader's or writer's destruction waits
on the participant's event thread while that thread, removing a peer that left at the same
moment (every node of a graph takes Ctrl-C at once), waits on a lock the destroying thread holds
(eProsima/Fast-DDS#6502, open; seen in 1 of 20 launches interrupted under load, and once in a
quiet test-suite run). The process then never ends.

rclpy's destroy calls hold the GIL (a Python thread does not run while one is blocked: measured
with gdb holding ``rcl_service_fini`` for 2 s), so no Python timer can notice. A POSIX timer
whose expiry starts a native thread can: :func:`bound_teardown` arms two, ``seconds`` later one
prints a line on stderr (``system(3)`` of a ``printf``) and the next ends the process with
``_exit``, with the status the process would have had (0 after a stop as asked: the node's own
shutdown was complete); the line says what was cut short. If the teardown returns first, the
process exits on its own and the timers go with it.
"""

import ctypes
import shlex
import sys

SIGEV_THREAD = 2  # <signal.h>: the expiry calls a function in a new thread
CLOCK_MONOTONIC = 1
EXIT_AFTER = 0.5  # s from the line to _exit, for the shell to print it


class _SigEvent(ctypes.Structure):
    """glibc's ``struct sigevent`` (64 bytes) with the ``SIGEV_THREAD`` member of its union."""

    _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int), ('notify', ctypes.c_int),
                ('function', ctypes.c_void_p), ('attributes', ctypes.c_void_p),
                ('pad', ctypes.c_char * 32)]


class _TimeSpec(ctypes.Structure):
    _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]


class _ITimerSpec(ctypes.Structure):
    _fields_ = [('interval', _TimeSpec), ('value', _TimeSpec)]


_armed = []  # the command buffers the timers point to, alive until the process ends


def _arm(rt, seconds, function, value):
    """Call the C ``function(value)`` in a new native thread ``seconds`` (s) from now."""
    event = _SigEvent(value=value, notify=SIGEV_THREAD,
                      function=ctypes.cast(function, ctypes.c_void_p).value)
    timer = ctypes.c_void_p()
    if rt.timer_create(CLOCK_MONOTONIC, ctypes.byref(event), ctypes.byref(timer)) != 0:
        raise OSError(ctypes.get_errno(), 'timer_create failed')
    whole = int(seconds)
    spec = _ITimerSpec(value=_TimeSpec(whole, int((seconds - whole) * 1e9)))
    if rt.timer_settime(timer, 0, ctypes.byref(spec), None) != 0:
        raise OSError(ctypes.get_errno(), 'timer_settime failed')


def bound_teardown(seconds, message, status=0):
    """After ``seconds`` (s) from now, print ``message`` on stderr and end the process with
    ``status``, whatever its threads are doing (even holding the GIL). Call once the node's own
    shutdown steps are done, just before the middleware's teardown. Returns False, and bounds
    nothing, where the timers cannot be had (a libc other than glibc)."""
    command = ctypes.create_string_buffer(
        f'printf "%s\\n" {shlex.quote(message)} >&2'.encode())
    _armed.append(command)
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        libc = ctypes.CDLL(None)  # the process's own: system, _exit
        rt = ctypes.CDLL('librt.so.1', use_errno=True)  # timer_* (in libc since glibc 2.34)
        _arm(rt, seconds, libc.system, ctypes.addressof(command))
        _arm(rt, seconds + EXIT_AFTER, libc._exit, status)
    except (OSError, AttributeError):
        return False
    return True
