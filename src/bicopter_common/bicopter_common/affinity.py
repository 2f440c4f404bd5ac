"""CPU placement and priority of a node process: environment variables ``BICOPTER_CPUS`` and
``BICOPTER_PRIORITY``.

Why: a lockstep step is a strict round trip through the loop's processes (plant → imu →
estimator → PIDs → mixer → plant), one waking the next. Across cores every hop is a cross-core
wake-up, which on this project's 2-core VM costs more than the work itself: with every loop node
on one core a lockstep step took 2.4 ms of CPU instead of 4.0 and the run went 1.08× real time
instead of 0.80× (benchmarks/bench_graph.py, docs/lockstep.md). In real time the plant's periods
overlap the graph's work and one core is too few (measured worse), so ``bicopter launch`` pins
only lockstep runs.

``BICOPTER_CPUS`` is a list in ``taskset -c`` syntax (``1``, ``0,2``, ``0-3``); ``run_node``
applies it to the process's threads before rclpy starts, so its DDS and executor threads
inherit it (Linux).

``BICOPTER_PRIORITY`` is ``nice:N`` (N from −20 to 19; lower runs first) or ``normal``. A loop
that shares the machine with other work gets the CPU first only if its processes are ahead of
that work; ``bicopter launch`` gives its loop processes ``nice:-10`` (:data:`LOOP_PRIORITY`):
beside busy loops at the default nice 0 a runnable loop process then gets ≈ 9/10 of a core
(the kernel's CFS weights, 9548 against 1024). A nice below 0 needs root or ``CAP_SYS_NICE``;
without them the process runs at normal priority and says so in one line. Not a real-time
policy (SCHED_FIFO/RR): a Python process that spins would own a core outright.

Where the kernel groups processes by session (``CONFIG_SCHED_AUTOGROUP``, on by default in most
desktop distributions and here: ``/proc/sys/kernel/sched_autogroup_enabled``), the CPU is shared
between sessions first and a process's nice only weighs within its own session, so a node that
leads its own session (``bicopter launch`` starts each so) also gives its session group the same
nice (``/proc/self/autogroup``). A node that shares a terminal's session (``ros2 run``,
``ros2 launch``) does not: that would renice the user's shell and everything started from it;
there its nice ranks it only against the other processes of that session.
"""

import os

from .params import ConfigError

ENV = 'BICOPTER_CPUS'
PRIORITY_ENV = 'BICOPTER_PRIORITY'
LOOP_PRIORITY = 'nice:-10'
AUTOGROUP = '/proc/self/autogroup'
SUPPORTED = hasattr(os, 'sched_setaffinity')  # Linux


def parse_cpus(text, what=ENV):
    """``'0,2-3'`` → ``{0, 2, 3}``, checked against the CPUs this process may use; ConfigError
    naming ``what`` (the variable or option) for anything else."""
    cpus = set()
    try:
        for part in text.split(','):
            first, sep, last = part.strip().partition('-')
            lo, hi = int(first), int(last if sep else first)
            if lo < 0 or hi < lo:
                raise ValueError
            cpus.update(range(lo, hi + 1))
    except ValueError:
        raise ConfigError(f'{what} {text!r}: write CPU numbers like 1, 0,2 or 0-3') from None
    available = os.sched_getaffinity(0)
    if not cpus <= available:
        raise ConfigError(f'{what} {text!r}: this process may only use CPUs '
                          f'{format_cpus(available)}')
    return cpus


def pin_from_env():
    """Restrict this process to the CPUs of ``BICOPTER_CPUS`` (if set); return them or None."""
    text = os.environ.get(ENV, '').strip()
    if not text:
        return None
    if not SUPPORTED:
        raise ConfigError(f'{ENV}: CPU affinity is not supported on this system')
    cpus = parse_cpus(text)
    # every thread: imports may have started some (numpy's BLAS pool); later ones inherit
    for tid in os.listdir('/proc/self/task'):
        try:
            os.sched_setaffinity(int(tid), cpus)
        except ProcessLookupError:  # ended meanwhile
            pass
    return cpus


def parse_priority(text, what=PRIORITY_ENV):
    """``'nice:-10'`` → -10, ``'normal'`` → None; ConfigError naming ``what`` otherwise."""
    text = str(text).strip().lower()
    if text in ('normal', ''):
        return None
    kind, _, value = text.partition(':')
    try:
        nice = int(value)
    except ValueError:
        nice = None
    if kind != 'nice' or nice is None or not -20 <= nice <= 19:
        raise ConfigError(f'{what} {text!r}: write nice:N with N from -20 to 19, or normal')
    return nice


def prioritize_from_env():
    """Apply ``BICOPTER_PRIORITY`` (if set) to this process; return ``None`` when done or not
    asked, else the one line that says why it could not be (not permitted)."""
    nice = parse_priority(os.environ.get(PRIORITY_ENV, ''))
    if nice is None:
        return None
    try:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
        if os.getsid(0) == os.getpid() and os.path.exists(AUTOGROUP):
            with open(AUTOGROUP, 'w') as f:
                f.write(str(nice))
    except (OSError, AttributeError) as exc:
        why = 'needs root or CAP_SYS_NICE' if isinstance(exc, PermissionError) else exc
        return (f'{PRIORITY_ENV} nice:{nice} not applied ({why}): running at normal priority, '
                f'sharing the CPU with other work')
    return None


def lockstep_loop_cpus():
    """The CPU set for a lockstep run's loop processes: the last CPU this process may use, when
    it may use two or more (the rest stays for the launcher, recorder and setpoint); else None."""
    if not SUPPORTED:
        return None
    available = sorted(os.sched_getaffinity(0))
    return {available[-1]} if len(available) >= 2 else None


def loop_cpus(option, clock):
    """The ``cpus`` launch option → ``BICOPTER_CPUS`` text for a run's loop processes, or None
    (unpinned): ``'auto'`` = :func:`lockstep_loop_cpus` in lockstep and unpinned in real time,
    ``'all'`` (or None) = unpinned, else a CPU list (checked)."""
    if option in (None, 'all'):
        return None
    if option == 'auto':
        chosen = lockstep_loop_cpus() if clock == 'lockstep' else None
        return None if chosen is None else format_cpus(chosen)
    return format_cpus(parse_cpus(str(option), what='cpus'))


def format_cpus(cpus):
    """``{0, 2}`` → ``'0,2'`` (``BICOPTER_CPUS`` syntax)."""
    return ','.join(str(c) for c in sorted(cpus))
