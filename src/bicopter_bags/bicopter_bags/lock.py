"""Who is writing a bag (ROS-free): an advisory lock the writer holds for as long as it writes.

The recorder (every :class:`~bicopter_bags.writer.BagWriter`) and ``bag repair`` hold an
exclusive ``flock`` on ``<bag>/.bicopter.lock``, which names them in one JSON line (``pid``,
``host``, ``holder``: what it is, ``since``: UTC time). A flock belongs to the open file, so the
kernel drops it when the holder's process ends, however it ends (Ctrl-C, SIGKILL, a crash): a
lock file that a killed recorder leaves behind is recognised as stale because nobody holds its
lock — not by looking for its PID, which the system may have given to another process since.
:func:`lock_holder` tells the two apart; ``bag info`` shows a live holder, ``bag repair`` and
``replay`` refuse a bag that has one.
"""

from dataclasses import dataclass
import datetime
import fcntl
import json
import os
from pathlib import Path
import socket
import time

from .errors import BagError

LOCK_NAME = '.bicopter.lock'
# another process's momentary shared probe (lock_holder) makes an exclusive attempt fail
ACQUIRE_ATTEMPTS = 50
ACQUIRE_RETRY_S = 0.01
MAX_LOCK_FILE_BYTES = 4096


@dataclass
class Holder:
    """The writer named in a bag's lock file; ``live``: it still holds the lock."""

    pid: int
    host: str
    holder: str
    since: str
    live: bool

    def __str__(self):
        where = '' if self.host in ('', socket.gethostname()) else f' on {self.host}'
        pid = f'PID {self.pid}' if self.pid > 0 else 'PID unknown'
        return f'{self.holder} ({pid}{where}, since {self.since or "?"})'


def lock_path(path):
    """The lock file of the bag at ``path`` (a bag directory or a storage file in one)."""
    path = Path(path)
    return (path if path.is_dir() else path.parent) / LOCK_NAME


def lock_holder(path):
    """The :class:`Holder` named by the bag's lock file, or None when there is none.

    ``live`` is True while its process holds the lock (it is writing the bag now), False for a
    lock file left by a process that ended without releasing it.
    """
    try:
        fd = os.open(lock_path(path), os.O_RDONLY | os.O_CLOEXEC)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:
        raise BagError(f'{lock_path(path)}: cannot be read ({exc.strerror})') from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            live = False
        except BlockingIOError:
            live = True
        return _read_holder(fd, live)
    finally:
        os.close(fd)  # also drops the shared lock taken just now


def _read_holder(fd, live):
    try:
        data = json.loads(os.pread(fd, MAX_LOCK_FILE_BYTES, 0).decode('utf-8') or '{}')
    except (OSError, ValueError, RecursionError):
        data = {}
    data = data if isinstance(data, dict) else {}
    pid = data.get('pid')
    return Holder(pid if isinstance(pid, int) and not isinstance(pid, bool) else 0,
                  str(data.get('host', ''))[:100], str(data.get('holder') or 'a process')[:200],
                  str(data.get('since', ''))[:40], live)


def check_not_recorded(path, refusal):
    """Raise :class:`BagError` when a live process writes the bag: ``{path}: being written by
    {holder}; {refusal}``."""
    holder = lock_holder(path)
    if holder is not None and holder.live:
        raise BagError(f'{path}: being written by {holder}; {refusal}')


class BagLock:
    """An exclusive hold on a bag directory, named in its lock file, until :meth:`release`."""

    def __init__(self, path, fd):
        self.path = path
        self._fd = fd

    @classmethod
    def acquire(cls, bag_dir, holder, refusal='try again once it has finished'):
        """Take the lock of ``bag_dir`` for ``holder`` (what the lock file names, e.g.
        ``recorder node /recorder``). :class:`BagError` when another process holds it:
        ``{bag_dir}: being written by {their holder}; {refusal}``."""
        path = Path(bag_dir) / LOCK_NAME
        for attempt in range(ACQUIRE_ATTEMPTS):
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                other = _read_holder(fd, True)
                os.close(fd)
                if attempt + 1 == ACQUIRE_ATTEMPTS:
                    raise BagError(f'{bag_dir}: being written by {other}; {refusal}') from None
                time.sleep(ACQUIRE_RETRY_S)
                continue
            if not _is_current(fd, path):  # a holder that released it removed that file
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, json.dumps(_naming(holder)).encode('utf-8') + b'\n', 0)
            except OSError:
                os.close(fd)
                raise
            return cls(path, fd)
        raise BagError(f'{bag_dir}: its lock file keeps changing; try again')

    def release(self):
        """Remove the lock file, then drop the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass  # a read-only directory: the lock file stays, stale once the lock is dropped
        os.close(self._fd)
        self._fd = None


def _is_current(fd, path):
    try:
        return os.path.samestat(os.fstat(fd), os.stat(path))
    except FileNotFoundError:
        return False


def _naming(holder):
    return {'pid': os.getpid(), 'host': socket.gethostname(), 'holder': holder,
            'since': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC')}
