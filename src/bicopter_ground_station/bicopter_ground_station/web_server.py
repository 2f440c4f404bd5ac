"""The ground station's HTTP side: static page, a Server-Sent-Events stream and a small JSON API.

ROS-free: it talks to a *backend* (the rclpy node in production, a fake in tests) through these
methods, all called from HTTP threads:

- ``frame(seen, signs) -> dict``: new plot points since ``seen``, attitude in ``signs``
  (``rep103`` or ``aircraft``, see :mod:`.telemetry`);
- ``state() -> (version, dict)``: slowly changing state (gains, diagnostics, services present);
  the stream sends it again only when ``version`` changes;
- ``set_parameter(node, name, value) -> (ok, reason)``;
- ``arm(on) -> (ok, message)``; ``setpoint(fields) -> (ok, message)``;
  ``record(action) -> (ok, message)`` with action ``start`` or ``stop``.

Requests from other web sites are refused, since the page can arm the vehicle: a POST must be
``application/json`` (a cross-site form cannot send that without a CORS preflight, which is never
answered) and carry no foreign ``Origin``; on a loopback address the ``Host`` must be a loopback
name, which defeats DNS rebinding.

``GET /events?rate=HZ`` streams ``frame`` events at the client's display rate (0.5…``max_rate``
frames/s) and ``state`` events when the state changes; a value that is not finite (a NaN from a
sensor) goes out as ``null``. Each stream is one server thread that ends when the tab closes (the
next write fails) or the server stops, so a closed tab costs nothing.

Bounded (:mod:`.connection_pool`): a connection that has sent nothing waits without a thread in
a lobby of at most ``LOBBY_SIZE``, for at most ``request_timeout`` s (half-open clients cost a
file descriptor each, for a while); once its request arrives it gets a thread in a pool of at
most ``max_connections``, which sheds idle ones first: a newcomer takes the place of the one that
has waited longest for its request (an idle keep-alive, then a slow client), and gets 503 only
when every connection is busy answering. A request must arrive whole within
``request_timeout`` s of its first byte, and a connection whose writes block for
``idle_timeout`` s (a stream that is not read) is closed. A body that is not usable
JSON — malformed, too deep, an integer too long to convert — gets 400 with the reason.
"""

import json
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
import math
from pathlib import Path
import sys
import threading
from urllib.parse import parse_qs, urlsplit

from .connection_pool import BUSY, READING, WAITING, ConnectionPool, Lobby
from .telemetry import SIGNS

MAX_BODY = 64 * 1024
MAX_CONNECTIONS = 32
IDLE_TIMEOUT = 30.0  # s a write may block (a stream not read) before the connection is closed
REQUEST_TIMEOUT = 10.0  # s for a first byte to come, and then for the request to arrive whole
LOBBY_SIZE = 256  # connections that have sent nothing yet, held without a thread
# the kernel's queue of connections not yet accepted: a burst (a flood of half-open clients)
# waits there instead of having its SYNs dropped, which would delay a real client's connect by
# the 1 s SYN retry (Linux caps it at net.core.somaxconn)
ACCEPT_QUEUE = 1024
CONTENT_TYPES = {
    '.html': 'text/html; charset=utf-8',
    '.js': 'text/javascript; charset=utf-8',
    '.css': 'text/css; charset=utf-8',
    '.png': 'image/png',
    '.svg': 'image/svg+xml',
}


class BadRequest(ValueError):
    """A client's request is unusable; the message goes back as the reason."""


def parse_rate(query, default, max_rate):
    """Display rate in frames/s from a query string ``rate=…``; BadRequest when not usable."""
    values = parse_qs(query).get('rate')
    if not values:
        return float(default)
    try:
        rate = float(values[0])
    except ValueError:
        raise BadRequest(f'rate must be a number of frames per second, got {values[0]!r}') from None
    if not math.isfinite(rate) or not 0.5 <= rate <= max_rate:
        raise BadRequest(f'rate must be between 0.5 and {max_rate:g} frames/s, got {values[0]}')
    return rate


def parse_signs(query):
    """Sign convention ``signs=rep103|aircraft`` of a query string (default rep103)."""
    values = parse_qs(query).get('signs', ['rep103'])
    if values[0] not in SIGNS:
        raise BadRequest(f'signs must be one of {", ".join(SIGNS)}, got {values[0]!r}')
    return values[0]


def parse_json_body(raw):
    """Decode a JSON object body; BadRequest with a reason otherwise."""
    try:
        body = json.loads(raw.decode('utf-8') or '{}')
    except RecursionError:
        raise BadRequest('body is nested too deeply') from None
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError, an integer of > 4300 digits
        raise BadRequest(f'body is not usable JSON: {exc}') from None
    if not isinstance(body, dict):
        raise BadRequest('body must be a JSON object')
    return body


#: What a setpoint request may ask for: key → (lowest, highest, unit, why). The same bounds as
#: the setpoint node's parameters and the PIDs' input clamps: a value outside is refused here,
#: not clamped downstream.
SETPOINT_RANGES = {
    'roll': (-50.0, 50.0, 'deg', 'MultiWii\'s angle mode commands at most ±50°'),
    'pitch': (-50.0, 50.0, 'deg', 'MultiWii\'s angle mode commands at most ±50°'),
    'yaw': (-180.0, 180.0, 'deg', 'a heading'),
    'throttle': (1000.0, 2000.0, 'us', 'a throttle is an RC pulse of 1000–2000 µs'),
}


def _finite_number(body, key):
    value = body.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadRequest(f'{key} must be a finite number, got {value!r}')
    return float(value)


def parse_setpoint(body):
    """``{'roll','pitch','yaw' (deg), 'throttle' (µs)}`` subset of a body, validated: finite and
    within :data:`SETPOINT_RANGES`."""
    out = {}
    for key, (low, high, unit, why) in SETPOINT_RANGES.items():
        if key in body:
            value = out[key] = _finite_number(body, key)
            if not low <= value <= high:
                raise BadRequest(f'{key} = {value:g} {unit} is outside {low:g}…{high:g} {unit} '
                                 f'({why})')
    if not out:
        raise BadRequest('setpoint needs at least one of roll, pitch, yaw (deg), throttle (us)')
    signs = body.get('signs', 'rep103')
    if signs not in SIGNS:
        raise BadRequest(f'signs must be one of {", ".join(SIGNS)}, got {signs!r}')
    if signs != 'rep103':
        out['signs'] = signs
    return out


def parse_parameter(body):
    """``(node, name, value)`` of a parameter change request, validated for shape only."""
    node, name = body.get('node'), body.get('name')
    if not isinstance(node, str) or not node or not isinstance(name, str) or not name:
        raise BadRequest('parameter change needs "node" and "name" strings and a "value"')
    if 'value' not in body:
        raise BadRequest('parameter change needs a "value"')
    value = body['value']
    if not isinstance(value, (bool, int, float, str)):
        raise BadRequest(f'value must be a number, boolean or string, got {value!r}')
    return node, name, value


LOOPBACK_NAMES = ('127.0.0.1', 'localhost', '[::1]')


def host_allowed(host_header, bound_host, port):
    """Whether a request's ``Host`` may reach a server bound to ``bound_host:port``.

    On loopback only loopback names are accepted (a DNS-rebinding site arrives with its own
    name); a server bound elsewhere on purpose accepts any name.
    """
    if bound_host not in ('127.0.0.1', 'localhost', '::1'):
        return True
    return host_header in {f'{name}:{port}' for name in LOOPBACK_NAMES}


def json_safe(obj):
    """``obj`` (dicts, lists, numbers…) with every NaN or infinity replaced by None (null)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {key: json_safe(value) for key, value in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(value) for value in obj]
    return obj


def origin_allowed(origin, host_header):
    """A request with an ``Origin`` must come from the page itself (same scheme, host, port)."""
    return origin is None or origin == f'http://{host_header}'


class GroundStationServer:
    """Serve ``web_dir`` and the API of ``backend`` on ``host:port`` (port 0 = any free one)."""

    def __init__(self, backend, web_dir, host='127.0.0.1', port=8080, default_rate=30.0,
                 max_rate=60.0, max_connections=MAX_CONNECTIONS, idle_timeout=IDLE_TIMEOUT,
                 request_timeout=REQUEST_TIMEOUT):
        self.backend = backend
        self.web_dir = Path(web_dir)
        self.files = {'/' + p.name: p for p in self.web_dir.iterdir() if p.is_file()}
        if '/index.html' not in self.files:
            raise FileNotFoundError(f'no index.html in {self.web_dir}')
        self.default_rate = float(default_rate)
        self.max_rate = float(max_rate)
        self.stopping = threading.Event()
        self.clients = 0
        self._clients_lock = threading.Lock()
        handler = type('Handler', (_Handler,), {'station': self, 'timeout': idle_timeout})
        self.httpd = _BoundedServer((host, port), handler,
                                    Lobby(LOBBY_SIZE, request_timeout),
                                    ConnectionPool(max_connections, request_timeout))
        self._thread = None

    @property
    def address(self):
        """``(host, port)`` actually bound."""
        return self.httpd.server_address[:2]

    @property
    def url(self):
        host, port = self.address
        return f'http://{host}:{port}/'

    def start(self):
        """Serve in a background thread."""
        self._thread = threading.Thread(target=self.httpd.serve_forever, name='ground-station-http',
                                        daemon=True)
        self._thread.start()

    def stop(self):
        """Stop serving, end every stream, release the port."""
        self.stopping.set()
        if self._thread is not None:
            self.httpd.shutdown()
            self._thread.join(5.0)
        self.httpd.server_close()

    def _client(self, delta):
        with self._clients_lock:
            self.clients += delta


class _BoundedServer(ThreadingHTTPServer):
    """Accepted connections wait in a :class:`~.connection_pool.Lobby` until they send; then one
    thread each in a :class:`~.connection_pool.ConnectionPool` (full: the longest-waiting idle
    connection is shed, and a newcomer gets 503 only when all are busy)."""

    daemon_threads = True
    request_queue_size = ACCEPT_QUEUE

    def __init__(self, address, handler, lobby, pool):
        self.lobby = lobby
        self.pool = pool
        # handler threads, the pool's and those of shed connections still winding down
        self._handler_slots = threading.BoundedSemaphore(2 * pool.capacity)
        self._lobby_stop = threading.Event()
        super().__init__(address, handler)

    @property
    def active(self):
        """Connections being served (with a thread)."""
        return len(self.pool)

    @property
    def turned_away(self):
        return self.pool.turned_away

    def serve_forever(self, poll_interval=0.5):
        """Accept connections in this thread; the lobby's in another, until shutdown()."""
        lobby = threading.Thread(target=self._lobby_loop, name='ground-station-lobby',
                                 daemon=True)
        lobby.start()
        try:
            super().serve_forever(poll_interval)
        finally:
            self._lobby_stop.set()
            lobby.join(5.0)

    def server_close(self):
        super().server_close()
        self.lobby.close()

    def process_request(self, request, client_address):
        self.lobby.admit(request, client_address)  # the accept loop: no thread yet

    def _lobby_loop(self):
        while not self._lobby_stop.is_set():
            for request, client_address in self.lobby.ready(0.25):
                self._serve(request, client_address)
            self.lobby.expire()
            self.pool.expire()

    def _serve(self, request, client_address):
        """``request`` has sent its first bytes: a thread in the pool, or 503."""
        if not self.pool.admit(request):
            self._refuse(request)
            return
        # shed connections end at once; should many still be winding down, wait for them
        if not self._handler_slots.acquire(timeout=1.0):
            self.pool.remove(request)
            self._refuse(request)
            return
        super().process_request(request, client_address)

    def _refuse(self, request):
        try:
            request.sendall(b'HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\n'
                            b'Connection: close\r\n\r\n')
        except OSError:
            pass
        self.shutdown_request(request)

    def process_request_thread(self, request, client_address):
        try:
            super().process_request_thread(request, client_address)
        finally:
            self.pool.remove(request)
            self._handler_slots.release()

    def handle_error(self, request, client_address):
        if isinstance(sys.exc_info()[1], OSError):
            return  # a connection shed, reset by its client or timed out: nothing to report
        super().handle_error(request, client_address)


class _BodyReader:
    """The handler's ``rfile``: a body read completes the request (the pool's ``BUSY``)."""

    def __init__(self, raw, on_body):
        self._raw = raw
        self._on_body = on_body

    def read(self, *args):
        data = self._raw.read(*args)
        self._on_body()
        return data

    def __getattr__(self, name):
        return getattr(self._raw, name)


class _Handler(BaseHTTPRequestHandler):
    station = None  # set on the subclass made per server
    protocol_version = 'HTTP/1.1'
    server_version = 'bicopter-ground-station'

    def log_message(self, format, *args):  # noqa: A002 (BaseHTTPRequestHandler's name)
        pass  # one line per request would flood the node's log at the page's polling rate

    # -- connection states (the server's pool) -----------------------------------------------
    def setup(self):
        super().setup()
        self.rfile = _BodyReader(self.rfile, lambda: self._mark(BUSY))

    def _mark(self, state):
        self.server.pool.mark(self.request, state)

    def handle_one_request(self):
        self._mark(WAITING)
        try:
            self.rfile.peek(1)  # blocks until the request's first byte (or the end) arrives
        except OSError:  # timed out or reset: done with this connection
            self.close_connection = True
            return
        self._mark(READING)
        super().handle_one_request()

    def parse_request(self):
        ok = super().parse_request()
        if ok and self.headers.get('Content-Length', '0').strip() in ('', '0'):
            self._mark(BUSY)  # no body to wait for: the request is whole
        return ok

    def send_response(self, code, message=None):
        self._mark(BUSY)  # answering (also a refusal before the body was read)
        super().send_response(code, message)

    # -- replies ---------------------------------------------------------------------------------
    def _send(self, status, body, content_type):
        self.send_response(status)
        self.send_header('Content-Type', content_type)
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Cache-Control', 'no-store')
        self.end_headers()
        self.wfile.write(body)

    def _json(self, obj, status=HTTPStatus.OK):
        self._send(status, json.dumps(obj).encode('utf-8'), 'application/json')

    def _error(self, status, reason):
        self.close_connection = True  # an unread body must not be parsed as the next request
        self._json({'ok': False, 'reason': reason}, status)

    def _foreign(self):
        """Refuse (403) a request that does not come from the page on this machine."""
        host = self.headers.get('Host', '')
        bound, port = self.station.address
        if not host_allowed(host, bound, port):
            self._error(HTTPStatus.FORBIDDEN, f'unexpected Host {host!r}: open the page as '
                        f'http://127.0.0.1:{port}/')
            return True
        if not origin_allowed(self.headers.get('Origin'), host):
            self._error(HTTPStatus.FORBIDDEN, 'requests from other sites are refused')
            return True
        return False

    # -- GET -------------------------------------------------------------------------------------
    def do_GET(self):  # noqa: N802 (http.server's name)
        if self._foreign():
            return
        url = urlsplit(self.path)
        path = '/index.html' if url.path == '/' else url.path
        try:
            if path == '/events':
                rate = parse_rate(url.query, self.station.default_rate, self.station.max_rate)
                self._stream(rate, parse_signs(url.query))
            elif path == '/api/state':
                self._json(self.station.backend.state()[1])
            elif path in self.station.files:
                file = self.station.files[path]
                self._send(HTTPStatus.OK, file.read_bytes(),
                           CONTENT_TYPES.get(file.suffix, 'application/octet-stream'))
            else:
                self._error(HTTPStatus.NOT_FOUND, f'no such page: {url.path}')
        except BadRequest as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))
        except (BrokenPipeError, ConnectionResetError):
            pass

    def _stream(self, rate, signs):
        station = self.station
        self.send_response(HTTPStatus.OK)
        self.send_header('Content-Type', 'text/event-stream')
        self.send_header('Cache-Control', 'no-store')
        self.send_header('Connection', 'close')
        self.end_headers()
        self.close_connection = True
        station._client(+1)
        period = 1.0 / rate
        seen = {}
        state_version = None
        try:
            while not station.stopping.is_set():
                version, state = station.backend.state()
                if version != state_version:
                    state_version = version
                    self._event('state', state)
                self._event('frame', station.backend.frame(seen, signs))
                station.stopping.wait(period)
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            pass  # the tab was closed
        finally:
            station._client(-1)

    def _event(self, name, obj):
        data = json.dumps(json_safe(obj), separators=(',', ':'), allow_nan=False, default=str)
        self.wfile.write(f'event: {name}\ndata: {data}\n\n'.encode('utf-8'))
        self.wfile.flush()

    # -- POST ------------------------------------------------------------------------------------
    def do_POST(self):  # noqa: N802
        path = urlsplit(self.path).path
        backend = self.station.backend
        if self._foreign():
            return
        content_type = self.headers.get('Content-Type', '').split(';')[0].strip().lower()
        if content_type != 'application/json':
            self._error(HTTPStatus.UNSUPPORTED_MEDIA_TYPE, 'POST bodies must be application/json')
            return
        try:
            try:
                length = int(self.headers.get('Content-Length') or 0)
            except ValueError:
                raise BadRequest('bad Content-Length') from None
            if not 0 <= length <= MAX_BODY:
                raise BadRequest(f'body larger than {MAX_BODY} bytes')
            body = parse_json_body(self.rfile.read(length))
            if path == '/api/param':
                ok, reason = backend.set_parameter(*parse_parameter(body))
            elif path == '/api/arm':
                if not isinstance(body.get('arm'), bool):
                    raise BadRequest('arm needs "arm": true or false')
                ok, reason = backend.arm(body['arm'])
            elif path == '/api/setpoint':
                ok, reason = backend.setpoint(parse_setpoint(body))
            elif path == '/api/record':
                if body.get('action') not in ('start', 'stop'):
                    raise BadRequest('record needs "action": "start" or "stop"')
                ok, reason = backend.record(body['action'])
            else:
                self._error(HTTPStatus.NOT_FOUND, f'no such action: {path}')
                return
            self._json({'ok': bool(ok), 'reason': reason})
        except BadRequest as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))
        except (BrokenPipeError, ConnectionResetError):
            pass
