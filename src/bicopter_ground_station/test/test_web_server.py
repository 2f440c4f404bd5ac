"""HTTP side of the ground station against a fake backend: page, stream, API validation."""

import json
import socket
import threading
import time
import urllib.error
import urllib.request

import pytest

from bicopter_common.config import share_dir
from bicopter_testing.harness import wait_until
from bicopter_ground_station.web_server import GroundStationServer


class FakeBackend:
    def __init__(self):
        self.calls = []
        self.version = 1
        self.frames = 0
        self.asked = []  # the thread of each frame() call, and the test's markers

    def frame(self, seen, signs):
        self.frames += 1
        self.asked.append(threading.current_thread())
        self.signs = signs
        return {'series': {'attitude': [self.frames * 0.01, 1.0, 2.0, 3.0]}, 'values': {},
                'rates': {'attitude': 357.0}}

    def state(self):
        return self.version, {'gains': {}, 'diagnostics': [], 'services': {'arm': None}}

    def set_parameter(self, node, name, value):
        self.calls.append(('param', node, name, value))
        return (False, 'kp = -1.0 is below its minimum 0.0') if value < 0 else (True, '')

    def arm(self, on):
        self.calls.append(('arm', on))
        return False, 'refused: not level'

    def setpoint(self, fields):
        self.calls.append(('setpoint', fields))
        return True, ''

    def record(self, action):
        self.calls.append(('record', action))
        return True, f'recording {action}'


@pytest.fixture
def server():
    backend = FakeBackend()
    srv = GroundStationServer(backend, share_dir('bicopter_ground_station') / 'web', port=0)
    srv.start()
    try:
        yield srv, backend
    finally:
        srv.stop()


def post(srv, path, body, **headers):
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(srv.url + path.lstrip('/'), data=data, method='POST',
                                 headers={'Content-Type': 'application/json', **headers})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def test_serves_the_page_on_loopback_by_default(server):
    srv, _ = server
    assert srv.address[0] == '127.0.0.1'
    with urllib.request.urlopen(srv.url, timeout=10) as r:
        assert b'Bicopter ground station' in r.read()
    with urllib.request.urlopen(srv.url + 'plot.js', timeout=10) as r:
        assert r.headers['Content-Type'].startswith('text/javascript')
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(srv.url + '../setup.py', timeout=10)
    assert err.value.code == 404


def test_stream_sends_state_then_frames_and_a_closed_tab_ends_its_thread(server):
    srv, backend = server
    sock = socket.create_connection(srv.address, timeout=10)
    host, port = srv.address
    sock.sendall(f'GET /events?rate=50 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
    data = b''
    while data.count(b'event: frame') < 3:
        data += sock.recv(65536)
    head, _, body = data.partition(b'\r\n\r\n')
    assert b'text/event-stream' in head
    events = [block.split(b'\n') for block in body.split(b'\n\n') if block.strip()]
    assert events[0][0] == b'event: state'
    frame = json.loads(events[1][1][len(b'data: '):])
    assert frame['series']['attitude'][1:] == [1.0, 2.0, 3.0]
    assert srv.clients == 1
    [first] = set(backend.asked)
    sock.close()
    wait_until(lambda: srv.clients == 0, 30, what='the stream thread to end')
    backend.asked.append('closed')
    # a second tab's frames after the marker: the closed tab's thread asked for none of them
    with socket.create_connection(srv.address, timeout=10) as second:
        second.sendall(f'GET /events?rate=50 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
        data = b''
        while data.count(b'event: frame') < 3:
            data += second.recv(65536)
    after = backend.asked[backend.asked.index('closed') + 1:]
    assert len(after) >= 3 and first not in after


def test_bad_display_rate_is_refused_with_a_reason(server):
    srv, _ = server
    for query in ('rate=fast', 'rate=1000', 'rate=nan', 'signs=ned'):
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(srv.url + 'events?' + query, timeout=10)
        assert err.value.code == 400
        assert query.split('=')[0] in json.loads(err.value.read())['reason']


def test_api_passes_valid_requests_and_explains_bad_ones(server):
    srv, backend = server
    assert post(srv, 'api/param', {'node': 'pid_roll', 'name': 'kp', 'value': 2.5}) == \
        (200, {'ok': True, 'reason': ''})
    assert post(srv, 'api/param', {'node': 'pid_roll', 'name': 'kp', 'value': -1})[1] == \
        {'ok': False, 'reason': 'kp = -1.0 is below its minimum 0.0'}
    assert post(srv, 'api/arm', {'arm': True})[1] == {'ok': False, 'reason': 'refused: not level'}
    assert post(srv, 'api/setpoint', {'roll': 5, 'throttle': 1300})[0] == 200
    assert post(srv, 'api/setpoint', {'pitch': 5, 'signs': 'aircraft'})[0] == 200
    assert post(srv, 'api/record', {'action': 'start'})[1]['reason'] == 'recording start'
    assert backend.calls == [('param', 'pid_roll', 'kp', 2.5), ('param', 'pid_roll', 'kp', -1),
                             ('arm', True), ('setpoint', {'roll': 5.0, 'throttle': 1300.0}),
                             ('setpoint', {'pitch': 5.0, 'signs': 'aircraft'}),
                             ('record', 'start')]
    bad = [('api/param', b'{not json'), ('api/param', {'node': 'pid_roll'}),
           ('api/arm', {'arm': 'yes'}), ('api/setpoint', {'roll': 'level'}),
           ('api/setpoint', {}), ('api/setpoint', {'roll': 1, 'signs': 'ned'}),
           ('api/record', {'action': 'pause'}), ('api/param', [1, 2])]
    for path, body in bad:
        status, reply = post(srv, path, body)
        assert status == 400 and reply['ok'] is False and reply['reason'], (path, body)
    assert post(srv, 'api/launch', {})[0] == 404
    assert len(backend.calls) == 6  # nothing bad reached the backend


def test_many_requests_at_once_are_served(server):
    srv, backend = server
    results = []

    def one(k):
        results.append(post(srv, 'api/param', {'node': 'pid_roll', 'name': 'kp', 'value': k})[0])
    threads = [threading.Thread(target=one, args=(k,)) for k in range(20)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(20)
    assert results == [200] * 20


def test_other_sites_cannot_drive_the_vehicle(server):
    srv, backend = server
    host, port = srv.address
    arm = {'arm': True}
    # a cross-site form or fetch without preflight can only send "simple" content types
    assert post(srv, 'api/arm', arm, **{'Content-Type': 'text/plain'})[0] == 415
    assert post(srv, 'api/arm', arm, Origin='http://evil.example')[0] == 403
    # DNS rebinding: the attacker's name resolves to 127.0.0.1, the Host header still says it
    assert post(srv, 'api/arm', arm, Host=f'evil.example:{port}')[0] == 403
    req = urllib.request.Request(srv.url + 'api/state', headers={'Host': f'evil.example:{port}'})
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(req, timeout=10)
    assert err.value.code == 403
    assert backend.calls == []
    assert post(srv, 'api/arm', arm, Origin=f'http://{host}:{port}')[0] == 200  # the page itself
    assert post(srv, 'api/arm', arm, Host=f'localhost:{port}')[0] == 200


def read_events(sock, frames):
    """Read a stream until ``frames`` frame events or the server closes it; the event dicts."""
    data = b''
    while data.count(b'event: frame') < frames:
        chunk = sock.recv(65536)
        if not chunk:
            break
        data += chunk
    body = data.partition(b'\r\n\r\n')[2]
    return [json.loads(block.split(b'\n')[1][len(b'data: '):])
            for block in body.split(b'\n\n') if block.startswith(b'event: frame')]


def test_a_nan_goes_out_as_null_and_the_stream_goes_on(server):
    """One NaN sample (a sensor fault on imu/data_raw) must not end the page's stream."""
    srv, backend = server
    backend.frame = lambda seen, signs: {
        'series': {'gyro': [1.0, float('nan'), float('inf'), -float('inf')]}, 'values': {},
        'rates': {'imu/data_raw': float('nan')}}
    sock = socket.create_connection(srv.address, timeout=10)
    host, port = srv.address
    sock.sendall(f'GET /events?rate=50 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
    frames = read_events(sock, 3)
    sock.close()
    assert len(frames) == 3, 'the stream ended'
    assert frames[0]['series']['gyro'] == [1.0, None, None, None]
    assert frames[0]['rates'] == {'imu/data_raw': None}


@pytest.mark.parametrize('body', [b'[' * 30000 + b']' * 30000,
                                  b'{"node": "pid_roll", "name": "kp", "value": '
                                  + b'9' * 5000 + b'}'],
                         ids=['nested 30000 deep', 'integer of 5000 digits'])
def test_unusable_json_bodies_get_400_with_a_reason(server, body):
    srv, backend = server
    status, reply = post(srv, '/api/param', body)
    assert status == 400 and reply['ok'] is False and reply['reason'], reply
    assert backend.calls == []


def test_slow_connections_are_shed_for_new_ones_and_busy_ones_bound_the_pool():
    """At most ``max_connections`` with a thread: a newcomer takes the place of the connection
    that has waited longest for its request; only when every connection is busy (streams) is it
    turned away with 503. Silent connections hold no thread and are closed after
    ``request_timeout``."""
    srv = GroundStationServer(FakeBackend(), share_dir('bicopter_ground_station') / 'web',
                              port=0, max_connections=4, request_timeout=1.0)
    srv.start()
    host, port = srv.address
    socks = []
    try:
        silent = [socket.create_connection(srv.address, timeout=30) for _ in range(8)]
        socks += silent
        wait_until(lambda: len(srv.httpd.lobby) == 8, 30, what='eight silent connections')
        assert srv.httpd.active == 0  # no thread for them
        slow = []
        for _ in range(4):
            slow.append(socket.create_connection(srv.address, timeout=30))
            slow[-1].sendall(b'GET / HTTP/1.1\r\n')  # and nothing more
            wait_until(lambda: srv.httpd.active == len(slow), 30, what='a slow one served')
        socks += slow
        with urllib.request.urlopen(srv.url, timeout=30) as r:  # sheds the oldest slow one
            assert r.status == 200
        assert slow[0].recv(4096) == b'', 'the longest-waiting connection was not shed'
        for sock in silent + slow[1:]:  # the rest are closed at their deadline
            assert sock.recv(4096) == b'', 'a connection was not closed at its deadline'
        streams = [socket.create_connection(srv.address, timeout=30) for _ in range(4)]
        socks += streams
        for sock in streams:
            sock.sendall(f'GET /events?rate=1 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
            assert sock.recv(4096).startswith(b'HTTP/1.1 200')
        extra = socket.create_connection(srv.address, timeout=30)
        socks.append(extra)
        extra.sendall(f'GET / HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
        assert extra.recv(4096).startswith(b'HTTP/1.1 503')  # every connection is busy
        assert srv.httpd.turned_away == 1
    finally:
        for sock in socks:
            sock.close()
        srv.stop()


def test_half_open_connections_do_not_deny_the_page():
    """Issue 25: 300 half-open connections made a normal user get 503 for 30 s (threads
    22 -> 54). Here 300 silent and 100 slow clients (a request line, then nothing) come first;
    the page is still answered, with no more threads than the pool's bound."""
    srv = GroundStationServer(FakeBackend(), share_dir('bicopter_ground_station') / 'web',
                              port=0)
    srv.start()
    host, port = srv.address
    threads_before = threading.active_count()
    clients = []
    try:
        for k in range(400):
            sock = socket.create_connection(srv.address, timeout=60)
            if k >= 300:
                sock.sendall(b'GET / HTTP/1.1\r\nHost: ')
            clients.append(sock)
        with urllib.request.urlopen(srv.url, timeout=60) as r:
            assert r.status == 200 and b'Bicopter ground station' in r.read()
        assert srv.httpd.active <= 32 and srv.httpd.turned_away == 0
        assert threading.active_count() <= threads_before + 2 * 32
    finally:
        for sock in clients:
            sock.close()
        srv.stop()


def test_a_client_that_trickles_its_request_is_cut_at_the_deadline():
    """A per-read timeout does not stop a client that sends one byte now and then; the request
    deadline does."""
    srv = GroundStationServer(FakeBackend(), share_dir('bicopter_ground_station') / 'web',
                              port=0, request_timeout=1.0)
    srv.start()
    sock = socket.create_connection(srv.address, timeout=30)
    try:
        sock.sendall(b'GET / HTTP/1.1\r\n')
        sent = 0
        start = time.monotonic()
        while time.monotonic() - start < 60:
            try:
                sock.sendall(b'X')
                sent += 1
            except OSError:
                break
            sock.settimeout(0.3)
            try:
                if sock.recv(4096) == b'':
                    break
            except TimeoutError:
                continue
        assert time.monotonic() - start < 60, 'the trickling client was never cut'
        assert sent >= 2  # it kept sending after the first read, still it was cut
        assert srv.httpd.pool.expired >= 1
    finally:
        sock.close()
        srv.stop()
