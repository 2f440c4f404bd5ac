"""Real-time scheduling of one thread (Linux ``SCHED_FIFO``), where the OS permits it.

Why: on a loaded host (20–24 runnable tasks on 2 cores) the MSP link thread got the CPU late:
RC keep-alive frames left the bridge 103–659 ms apart and Betaflight raised RXLOSS (issue 24). A
``SCHED_FIFO`` thread runs before every normally scheduled one as soon as it is runnable. The
link thread sleeps in ``select`` between bytes, so it takes the CPU only for the moments it has
work.

The priority stays below 50, the default of the kernel's threaded interrupt handlers (a USB
serial adapter's among them), so the thread never delays the interrupts that bring its own bytes.

Permission: root or ``CAP_SYS_NICE``, or an ``RLIMIT_RTPRIO`` at least the priority
(``ulimit -r``, or ``@dialout - rtprio 20`` in ``/etc/security/limits.conf``); a container needs
``--cap-add SYS_NICE`` or ``--ulimit rtprio=20``. Where it is refused the thread keeps normal
scheduling and the caller gets the reason in one line.
"""

import os
import threading

#: The highest priority :func:`make_realtime` is given (below the interrupt threads' 50).
MAX_PRIORITY = 49

SUPPORTED = hasattr(os, 'sched_setscheduler') and hasattr(os, 'SCHED_FIFO')


def make_realtime(priority, tid=None):
    """Put thread ``tid`` (default: the calling thread) at ``SCHED_FIFO`` ``priority`` (1 to
    :data:`MAX_PRIORITY`). Returns ``(applied, text)``: ``text`` is one line saying what was done
    or why not and how to allow it."""
    if not 1 <= priority <= MAX_PRIORITY:
        return False, f'rt_priority {priority} is outside 1..{MAX_PRIORITY}'
    if not SUPPORTED:
        return False, (f'rt_priority {priority} not applied: this OS has no SCHED_FIFO; the '
                       'thread keeps normal scheduling')
    tid = threading.get_native_id() if tid is None else tid
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as exc:
        return False, (f'rt_priority {priority} not applied ({exc.strerror or exc}): the thread '
                       f'keeps normal scheduling; allow it with CAP_SYS_NICE or an rtprio limit '
                       f'of at least {priority} (ulimit -r, limits.conf; a container: --cap-add '
                       f'SYS_NICE or --ulimit rtprio={priority})')
    except OSError as exc:
        return False, (f'rt_priority {priority} not applied ({exc.strerror or exc}): the thread '
                       f'keeps normal scheduling')
    return True, f'SCHED_FIFO priority {priority}'
