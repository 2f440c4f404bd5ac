"""The Foxglove endpoint refuses WebSocket handshakes from other web sites, as the page does.

Raw handshakes against the real foxglove-sdk server behind :class:`OriginGuard`: without an
``Origin`` (a program such as Foxglove's desktop app) or from an allowed one the server answers
101 Switching Protocols with Foxglove's subprotocol; a foreign ``Origin`` or, on loopback, a
foreign ``Host`` gets 403 before the server sees anything.
"""

import base64
import os
import socket

import pytest

from bicopter_ground_station.foxglove_endpoint import FoxgloveEndpoint


@pytest.fixture
def endpoint():
    ep = FoxgloveEndpoint('127.0.0.1', 0, allowed_origins=['https://app.foxglove.dev'])
    try:
        yield ep
    finally:
        ep.stop()


def handshake(port, **headers):
    """The status line the endpoint answers a WebSocket upgrade with."""
    lines = ['GET / HTTP/1.1', f'Host: {headers.pop("host", f"127.0.0.1:{port}")}',
             'Upgrade: websocket', 'Connection: Upgrade',
             f'Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}',
             'Sec-WebSocket-Version: 13', 'Sec-WebSocket-Protocol: foxglove.sdk.v1']
    lines += [f'{name.replace("_", "-").title()}: {value}' for name, value in headers.items()]
    with socket.create_connection(('127.0.0.1', port), timeout=30) as sock:
        sock.sendall(('\r\n'.join(lines) + '\r\n\r\n').encode())
        data = b''
        while b'\r\n\r\n' not in data:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
    return data.split(b'\r\n', 1)[0].decode()


def test_programs_and_allowed_sites_get_the_websocket(endpoint):
    assert handshake(endpoint.port).startswith('HTTP/1.1 101')
    assert handshake(endpoint.port, origin='https://app.foxglove.dev').startswith('HTTP/1.1 101')
    endpoint.guard.allow('http://127.0.0.1:8080')
    assert handshake(endpoint.port, origin='http://127.0.0.1:8080').startswith('HTTP/1.1 101')


@pytest.mark.parametrize('headers', [{'origin': 'http://evil.example'},
                                     {'origin': 'null'},
                                     {'host': 'evil.example:8765'}],
                         ids=['foreign Origin', 'opaque Origin', 'rebinding Host'])
def test_other_sites_are_refused(endpoint, headers):
    assert handshake(endpoint.port, **headers).startswith('HTTP/1.1 403')
    assert endpoint.guard.refused == 1
