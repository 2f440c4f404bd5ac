"""The ground station on the board: serial_bridge against the virtual board over a pty.

Same page, same API: the bridge's gains (``roll.kp`` …) round-trip through its parameter
services, its rejection reason reaches the page, arming goes to ``serial_bridge/arm``, and the
stream carries the board's own attitude and outputs (``board/*``).
"""

import json
import re
import socket
import urllib.request

import pytest
from sensor_msgs.msg import Imu

from bicopter_testing.harness import wait_until


def api(url, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method='GET' if body is None else 'POST',
                                 headers={'Content-Type': 'application/json'})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read())


def stream_keys(url, wanted, timeout=60.0):
    """Series keys seen on the page's stream until all of ``wanted`` came (or the timeout)."""
    host, port = url[len('http://'):-1].split(':')
    seen = set()
    with socket.create_connection((host, int(port)), timeout=timeout) as s:
        s.sendall(f'GET /events?rate=20 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'
                  .encode())
        buf = b''

        def more():
            nonlocal buf
            buf += s.recv(65536)
            for line in buf.split(b'\n'):
                if line.startswith(b'data: {"series"'):
                    try:
                        seen.update(json.loads(line[6:])['series'])
                    except ValueError:
                        pass  # a line cut at the buffer's end: read on
            buf = buf[buf.rfind(b'\n') + 1:]
            return wanted <= seen
        wait_until(more, timeout, what=f'{wanted} on the stream')
    return seen


def test_bridge_gains_arming_and_board_plots(ros_graph, tmp_path):
    path = tmp_path / 'board'
    board = ros_graph.start('bicopter_virtual_board', 'virtual_board', '--pty', str(path))
    ros_graph.probe.wait_until(lambda: path.exists() or not board.alive(), 120.0, 'the pty')
    # The bridge's arm_timeout (2 s) is a deadline in the board's time, which this test cannot
    # give it. A stick disarm is MultiWii's: the sticks held for 20 consecutive RC cycles
    # (rcDelayCommand, 0.45 s of board time), and any cycle without a fresh RC frame (the
    # override lapses 6 cycles, 0.13 s, after the last one) changes the sticks and starts the 20
    # again. The virtual board keeps board time only while its process gets the CPU (a loop more
    # than 0.1 s late drops the backlog: the "overruns" of its last line), and the bridge sends
    # RC at 25 Hz only while its link thread runs; on a loaded machine both stretch the 0.45 s.
    # 10 s leaves room for a board at a fifth of real time and four restarts of the count.
    ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p', f'port:={path}',
                    '-p', 'arm_timeout:=10.0')
    gs = ros_graph.start('bicopter_ground_station', 'ground_station', '--ros-args',
                         '-p', 'port:=0', '-p', 'foxglove:=false')
    probe = ros_graph.probe
    url = probe.wait_until(lambda: re.search(r'http://127\.0\.0\.1:\d+/', gs.output()), 120,
                           'the ground station address').group(0)

    state = wait_until(lambda: (s := api(url, 'api/state'))['gains'].get('serial_bridge')
                       and s['services']['arm'] and s, 60, what='the bridge gains in the page')
    gains = state['gains']['serial_bridge']
    assert {'roll.kp', 'roll.ki', 'roll.kd', 'pitch.kp', 'yaw.kp'} <= set(gains)
    assert gains['roll.kp']['value'] == pytest.approx(3.3)
    assert state['services']['arm'] == 'serial_bridge/arm'  # no mixer in this graph

    # a gain goes to the board only once the bridge is connected (its IMU is flowing)
    probe.wait_messages(Imu, 'imu/data_raw', 1, 60)
    assert api(url, 'api/param', {'node': 'serial_bridge', 'name': 'roll.kp', 'value': 4.0}) == \
        {'ok': True, 'reason': ''}
    assert probe.get_parameters('serial_bridge', ['roll.kp'])['roll.kp'] == pytest.approx(4.0)
    [(ok, bridge_reason)] = probe.set_parameters('serial_bridge', {'roll.kp': 3.33})
    assert not ok
    assert api(url, 'api/param', {'node': 'serial_bridge', 'name': 'roll.kp', 'value': 3.33}) == \
        {'ok': False, 'reason': bridge_reason}

    assert stream_keys(url, {'board', 'board_motors', 'gyro'}) >= {'board', 'board_motors'}

    # as a page does: its event stream open and a setpoint sent, which the station then holds
    # (the bridge disarms a board whose setpoints went stale)
    host, port = url[len('http://'):-1].split(':')
    with socket.create_connection((host, int(port)), timeout=60) as tab:
        tab.sendall(f'GET /events?rate=5 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
        assert api(url, 'api/setpoint', {'roll': 0, 'pitch': 0, 'yaw': 0,
                                         'throttle': 1000})['ok']
        armed = api(url, 'api/arm', {'arm': True})
        assert armed['ok'], armed
        wait_until(lambda: api(url, 'api/state')['armed'] is True, 30, what='armed in the page')
        disarmed = api(url, 'api/arm', {'arm': False})
        assert disarmed['ok'], disarmed
