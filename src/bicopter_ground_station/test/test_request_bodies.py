"""The ground station's JSON requests: a setpoint outside what the vehicle takes is refused with
400 and the reason, not passed on to be clamped downstream (issue 25)."""

import json
import urllib.error
import urllib.request

import pytest

from bicopter_common.config import share_dir
from bicopter_ground_station.web_server import GroundStationServer


class Backend:
    """Records the setpoints that reach it."""

    def __init__(self):
        self.setpoints = []

    def setpoint(self, fields):
        self.setpoints.append(fields)
        return True, ''


@pytest.fixture
def server():
    backend = Backend()
    srv = GroundStationServer(backend, share_dir('bicopter_ground_station') / 'web', port=0)
    srv.start()
    try:
        yield srv, backend
    finally:
        srv.stop()


def post_setpoint(srv, body):
    req = urllib.request.Request(srv.url + 'api/setpoint', data=json.dumps(body).encode(),
                                 method='POST', headers={'Content-Type': 'application/json'})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


@pytest.mark.parametrize('body,words', [
    ({'throttle': 1e308}, 'throttle = 1e+308 us is outside 1000…2000 us (a throttle is an RC '
                          'pulse of 1000–2000 µs)'),
    ({'throttle': 999}, 'throttle = 999 us is outside 1000…2000 us'),
    ({'throttle': 2000.5}, 'throttle = 2000.5 us is outside'),
    ({'roll': 60}, "roll = 60 deg is outside -50…50 deg (MultiWii's angle mode commands at most "
                   '±50°)'),
    ({'pitch': -50.1, 'signs': 'aircraft'}, 'pitch = -50.1 deg is outside -50…50 deg'),
    ({'yaw': 181}, 'yaw = 181 deg is outside -180…180 deg (a heading)'),
    ({'roll': 5, 'throttle': -1e308}, 'throttle = -1e+308 us is outside'),
])
def test_an_out_of_range_setpoint_gets_400_and_the_reason(server, body, words):
    srv, backend = server
    status, reply = post_setpoint(srv, body)
    assert status == 400 and reply['ok'] is False and reply['reason'].startswith(words), reply
    assert backend.setpoints == []


def test_setpoints_at_the_limits_pass(server):
    srv, backend = server
    for body in ({'throttle': 1000}, {'throttle': 2000.0}, {'roll': -50, 'pitch': 50},
                 {'yaw': 180, 'signs': 'aircraft'}):
        assert post_setpoint(srv, body) == (200, {'ok': True, 'reason': ''}), body
    assert len(backend.setpoints) == 4
