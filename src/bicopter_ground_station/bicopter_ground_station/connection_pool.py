"""The ground station's HTTP connections (ROS-free): a lobby and a bounded pool that sheds idle
connections first.

A connection that has sent nothing yet waits in the :class:`Lobby`: a file descriptor in a
selector, no thread. It leaves the lobby when its first bytes arrive; one that sends nothing for
``timeout`` s is closed, and when ``capacity`` are waiting the one that has waited longest is
closed to make room. So silent (half-open) clients cost no thread, however many come.

A connection with a request arriving gets a thread and enters the :class:`ConnectionPool`,
where it is in one of three states:

- ``WAITING``: nothing of its next request has arrived (an idle keep-alive between requests);
- ``READING``: its request is arriving (request line, headers, body) but is not complete;
- ``BUSY``: its request is complete and being answered (a backend call, a response, a stream).

At most ``capacity`` connections are in the pool. A new one that finds it full takes the place
of the connection that has waited longest, a ``WAITING`` one that has received nothing first,
then one whose request is arriving; only when every connection is ``BUSY`` is the new one turned
away (503). So slow clients cannot deny the page either: each newcomer pushes the oldest slow
one out, and a real request is complete, and ``BUSY``, a moment after it arrives. A connection
is also shed when its request has not arrived whole within ``request_timeout`` of its first
byte (or, kept alive, of the previous answer): a per-request deadline, which a client that
trickles bytes cannot stretch as it can a timeout per read.

Shedding is ``socket.shutdown``: the handler thread blocked in its read sees the end of the
stream and ends. Times come from ``clock`` (monotonic seconds, injected in tests).
"""

from dataclasses import dataclass
import select
import selectors
import socket
import threading
import time

WAITING, READING, BUSY = 'waiting', 'reading', 'busy'
SHED_ORDER = (WAITING, READING)
# the client has gone (closed its side, reset): nothing of it is worth keeping
_GONE = select.POLLHUP | select.POLLERR | getattr(select, 'POLLRDHUP', 0)


class Lobby:
    """Accepted connections that have sent nothing yet (see the module): at most ``capacity``,
    each for at most ``timeout`` s."""

    def __init__(self, capacity, timeout, clock=time.monotonic):
        self.capacity = int(capacity)
        self.timeout = float(timeout)
        self.clock = clock
        self.closed = 0        # closed silent: for room, or at the timeout
        self._selector = selectors.DefaultSelector()
        self._waiting = {}     # socket -> (admitted at, client address), oldest first
        self._lock = threading.Lock()

    def __len__(self):
        return len(self._waiting)

    def admit(self, sock, address):
        """Let ``sock`` (from ``address``) wait; close the longest-waiting one to make room."""
        with self._lock:
            while len(self._waiting) >= self.capacity:
                self._close(next(iter(self._waiting)))
            self._waiting[sock] = (self.clock(), address)
            self._selector.register(sock, selectors.EVENT_READ)

    def ready(self, timeout):
        """Wait up to ``timeout`` s; return ``[(socket, address)]`` of those whose first bytes
        (or end) came, taken out of the lobby."""
        events = self._selector.select(timeout)  # a socket admitted meanwhile is seen too
        out = []
        with self._lock:
            for key, _ in events:
                entry = self._waiting.pop(key.fileobj, None)
                if entry is not None:  # not closed for room since
                    self._selector.unregister(key.fileobj)
                    out.append((key.fileobj, entry[1]))
        return out

    def expire(self):
        """Close the connections that have waited ``timeout`` s without sending anything."""
        with self._lock:
            deadline = self.clock() - self.timeout
            for sock in [s for s, (since, _) in self._waiting.items() if since <= deadline]:
                self._close(sock)

    def close(self):
        """Close every waiting connection and the selector."""
        with self._lock:
            for sock in list(self._waiting):
                self._close(sock)
            self._selector.close()

    def _close(self, sock):
        del self._waiting[sock]
        self._selector.unregister(sock)
        sock.close()
        self.closed += 1


@dataclass
class _Entry:
    state: str
    since: float  # when its current request began to be awaited, or it became BUSY (s)


class ConnectionPool:
    """The connections being served, at most ``capacity`` (see the module)."""

    def __init__(self, capacity, request_timeout, clock=time.monotonic):
        self.capacity = int(capacity)
        self.request_timeout = float(request_timeout)
        self.clock = clock
        self.shed = 0          # connections pushed out for a newcomer
        self.expired = 0       # connections closed at their request deadline
        self.turned_away = 0   # newcomers refused: every connection was BUSY
        self._entries = {}     # socket -> _Entry
        self._lock = threading.Lock()

    def __len__(self):
        return len(self._entries)

    def states(self):
        """``{state: connections}``."""
        with self._lock:
            out = {WAITING: 0, READING: 0, BUSY: 0}
            for entry in self._entries.values():
                out[entry.state] += 1
            return out

    def admit(self, sock):
        """Take ``sock`` in (``WAITING``), shedding the longest-waiting idle connection if the
        pool is full; False (the caller answers 503) when every connection is ``BUSY``."""
        with self._lock:
            if len(self._entries) >= self.capacity:
                victim = self._victim()
                if victim is None:
                    self.turned_away += 1
                    return False
                self._drop(victim)
                self.shed += 1
            self._entries[sock] = _Entry(WAITING, self.clock())
            return True

    def mark(self, sock, state):
        """``sock`` entered ``state`` (a connection no longer in the pool is left out). The
        request deadline runs from ``WAITING`` on: arriving (``READING``) does not restart it."""
        with self._lock:
            entry = self._entries.get(sock)
            if entry is not None and entry.state != state:
                if state != READING:
                    entry.since = self.clock()
                entry.state = state

    def remove(self, sock):
        """``sock``'s handler is done with it."""
        with self._lock:
            self._entries.pop(sock, None)

    def expire(self):
        """Shed every connection whose request has not arrived whole within the deadline."""
        with self._lock:
            deadline = self.clock() - self.request_timeout
            late = [s for s, e in self._entries.items()
                    if e.state in SHED_ORDER and e.since <= deadline]
            for sock in late:
                self._drop(sock)
            self.expired += len(late)

    def _victim(self):
        """The longest-waiting ``WAITING`` connection with nothing received, else the
        longest-waiting one whose request is arriving (``READING``, or ``WAITING`` with bytes
        in the kernel that its thread, on a loaded machine, has not looked at yet)."""
        by_age = sorted((e.since, id(s), s, e.state) for s, e in self._entries.items()
                        if e.state in SHED_ORDER)
        arriving = []
        for _, _, sock, state in by_age:
            if state == WAITING and not _has_data(sock):
                return sock
            arriving.append(sock)
        return arriving[0] if arriving else None

    def _drop(self, sock):
        del self._entries[sock]
        try:
            sock.shutdown(socket.SHUT_RDWR)  # wakes the handler's blocked read
        except OSError:
            pass  # the client or the handler closed it already


def _has_data(sock):
    """Whether bytes from a client that is still there wait in ``sock`` (a poll that does not
    wait: a ``recv`` on a socket with a timeout would first wait for that long)."""
    poller = select.poll()
    try:
        poller.register(sock, select.POLLIN | _GONE)
    except (ValueError, OSError):  # closed already
        return False
    events = poller.poll(0)
    return bool(events) and bool(events[0][1] & select.POLLIN) and not events[0][1] & _GONE
