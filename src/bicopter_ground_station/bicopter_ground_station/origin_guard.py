"""A TCP front for a WebSocket server that has no Origin check of its own (foxglove-sdk's).

Browsers let any web page open a WebSocket to 127.0.0.1; only the handshake's ``Origin`` header
says which site asks. The guard listens on the public address, reads the handshake (at most
:data:`MAX_HEAD` bytes within ``handshake_timeout`` s), refuses with 403 a foreign ``Origin``
(a request without one comes from a program, not a web page) or, on loopback, a ``Host`` that is
not a loopback name (DNS rebinding), and otherwise passes the connection through, bytes unchanged,
to the real server on a private loopback port. At most ``max_connections`` connections at a time
(more get 503 and are closed), so idle or half-open clients cannot pile up threads.
"""

import selectors
import socket
import threading

MAX_HEAD = 16 * 1024
LOOPBACK_HOSTS = ('127.0.0.1', 'localhost', '::1')


class OriginGuard:
    """Listen on ``host:port`` (0 = any free one) and forward allowed clients to
    ``127.0.0.1:target_port``. ``allowed_origins`` may grow later (:meth:`allow`)."""

    def __init__(self, host, port, target_port, allowed_origins=(), max_connections=32,
                 handshake_timeout=10.0):
        self.host = host
        self.target_port = target_port
        self.allowed_origins = set(allowed_origins)
        self.handshake_timeout = handshake_timeout
        self.refused = 0  # handshakes refused (foreign Origin or Host, or too many connections)
        self._slots = threading.BoundedSemaphore(max_connections)
        family = socket.AF_INET6 if ':' in host else socket.AF_INET
        self._listener = socket.create_server((host, port), family=family)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._accept, name='origin-guard', daemon=True)
        self._thread.start()

    @property
    def port(self):
        return self._listener.getsockname()[1]

    def allow(self, origin):
        """Also accept handshakes from ``origin`` (``scheme://host[:port]``)."""
        self.allowed_origins.add(origin)

    def stop(self):
        self._stopping.set()
        try:
            self._listener.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._listener.close()
        self._thread.join(5.0)

    # -- connections -----------------------------------------------------------------------------
    def _accept(self):
        while not self._stopping.is_set():
            try:
                conn, _ = self._listener.accept()
            except OSError:
                return
            if not self._slots.acquire(blocking=False):
                self.refused += 1
                _reply(conn, 503, 'too many connections')
                continue
            threading.Thread(target=self._serve, args=(conn,), name='origin-guard-conn',
                             daemon=True).start()

    def _serve(self, conn):
        upstream = None
        try:
            conn.settimeout(self.handshake_timeout)
            head = _read_head(conn)
            if head is None:
                return _reply(conn, 400, 'no HTTP request head')
            problem = self._check(head)
            if problem:
                self.refused += 1
                return _reply(conn, 403, problem)
            upstream = socket.create_connection(('127.0.0.1', self.target_port), timeout=10.0)
            upstream.sendall(head)
            conn.settimeout(None)
            upstream.settimeout(None)
            _pipe(conn, upstream, self._stopping)
        except OSError:
            pass  # the client went away or timed out during the handshake
        finally:
            for s in (conn, upstream):
                if s is not None:
                    s.close()
            self._slots.release()

    def _check(self, head):
        """The reason to refuse a handshake, or '' to let it through."""
        headers = _headers(head)
        origin = headers.get('origin')
        if origin is not None and origin not in self.allowed_origins:
            return f'WebSocket connections from {origin} are refused'
        if self.host in LOOPBACK_HOSTS:
            name = headers.get('host', '').rsplit(':', 1)[0].strip('[]')
            if name not in LOOPBACK_HOSTS:
                return f'unexpected Host {headers.get("host", "")!r}'
        return ''


def _read_head(conn):
    """Bytes up to and including the blank line ending the request head, or None."""
    data = b''
    while b'\r\n\r\n' not in data:
        if len(data) > MAX_HEAD:
            return None
        chunk = conn.recv(4096)
        if not chunk:
            return None
        data += chunk
    return data


def _headers(head):
    lines = head.split(b'\r\n\r\n', 1)[0].decode('latin-1').split('\r\n')[1:]
    out = {}
    for line in lines:
        name, sep, value = line.partition(':')
        if sep:
            out[name.strip().lower()] = value.strip()
    return out


def _reply(conn, status, reason):
    text = {400: 'Bad Request', 403: 'Forbidden', 503: 'Service Unavailable'}[status]
    body = reason.encode('utf-8')
    try:
        conn.sendall(f'HTTP/1.1 {status} {text}\r\nContent-Type: text/plain; charset=utf-8\r\n'
                     f'Content-Length: {len(body)}\r\nConnection: close\r\n\r\n'.encode()
                     + body)
    except OSError:
        pass
    conn.close()


def _pipe(a, b, stopping):
    """Copy bytes both ways until either side closes (or the guard stops)."""
    sel = selectors.DefaultSelector()
    sel.register(a, selectors.EVENT_READ, b)
    sel.register(b, selectors.EVENT_READ, a)
    try:
        while not stopping.is_set():
            for key, _ in sel.select(timeout=1.0):
                data = key.fileobj.recv(65536)
                if not data:
                    return
                key.data.sendall(data)
    finally:
        sel.close()
