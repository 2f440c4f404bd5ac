"""The ground-station node as a process (as ``ros2 run bicopter_ground_station ground_station``
starts it): loopback, subscriptions only while watched, one-line errors. ``bicopter gui`` is
bicopter_bringup's (its test_gui_verb.py)."""

import re
import socket
import urllib.request

from diagnostic_msgs.msg import DiagnosticArray

from bicopter_common.qos import RELIABLE


def start_station(graph, *params):
    args = ['--ros-args']
    for param in params:
        args += ['-p', param]
    return graph.start('bicopter_ground_station', 'ground_station', *args)


def url_of(proc, probe):
    found = probe.wait_until(lambda: re.search(r'(http://[\d.]+:\d+/)', proc.output()), 30,
                             'the ground station to print its address')
    return found.group(1)


def subscriptions(diagnostics):
    for array in reversed(diagnostics):
        for status in array.status:
            if status.name == 'ground_station: web page':
                return int({kv.key: kv.value for kv in status.values}['subscriptions'])
    return None


def test_serves_on_loopback_and_subscribes_only_while_a_page_is_open(ros_graph):
    probe = ros_graph.probe
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    proc = start_station(ros_graph, 'port:=0', 'foxglove_port:=0')
    url = url_of(proc, probe)
    assert url.startswith('http://127.0.0.1:')
    probe.wait_until(lambda: subscriptions(diagnostics) == 0, 30, 'no subscriptions without page')

    host, port = url[len('http://'):-1].split(':')
    tab = socket.create_connection((host, int(port)), timeout=10)
    tab.sendall(f'GET /events?rate=10 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
    assert tab.recv(4096).startswith(b'HTTP/1.1 200')
    probe.wait_until(lambda: (subscriptions(diagnostics) or 0) > 0, 30,
                     'subscriptions while the page is open')
    tab.close()
    probe.wait_until(lambda: subscriptions(diagnostics) == 0, 30,
                     'subscriptions dropped after the tab closed')
    with urllib.request.urlopen(url, timeout=10) as r:
        assert r.status == 200
    assert proc.stop() == 0


def test_port_in_use_is_one_line_and_exit_2(ros_graph):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = start_station(ros_graph, f'port:={port}', 'foxglove:=false')
        ros_graph.probe.wait_until(lambda: not proc.alive(), 30, 'the ground station to exit')
    out = proc.output()
    assert proc.proc.returncode == 2, out
    assert f'cannot serve the page on 127.0.0.1:{port}' in out
    assert 'Traceback' not in out


def test_setpoints_are_held_while_a_page_is_open_and_let_go_when_it_closes(ros_graph):
    """The serial bridge disarms on stale setpoints: the page's setpoints go out again at
    setpoint_rate while a page is open (an RC transmitter), and stop once the last page closed."""
    import json

    from std_msgs.msg import Float64
    probe = ros_graph.probe
    throttle = probe.collect(Float64, 'setpoint/throttle', RELIABLE)
    diagnostics = probe.collect(DiagnosticArray, '/diagnostics', RELIABLE)
    proc = start_station(ros_graph, 'port:=0', 'foxglove:=false', 'setpoint_rate:=20.0')
    url = url_of(proc, probe)
    host, port = url[len('http://'):-1].split(':')
    tab = socket.create_connection((host, int(port)), timeout=10)
    tab.sendall(f'GET /events?rate=10 HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n'.encode())
    assert tab.recv(4096).startswith(b'HTTP/1.1 200')
    probe.wait_until(lambda: pub_matched(probe, 'setpoint/throttle'), 30, 'the station publisher')
    body = json.dumps({'throttle': 1234.0}).encode()
    req = urllib.request.Request(url + 'api/setpoint', data=body, method='POST',
                                 headers={'Content-Type': 'application/json',
                                          'Origin': url.rstrip('/')})
    with urllib.request.urlopen(req, timeout=10) as r:
        assert r.status == 200
    probe.wait_until(lambda: len(throttle) >= 5, 30, 'the setpoint sent again while open')
    assert {m.data for m in throttle} == {1234.0}
    probe.wait_until(lambda: web_value(diagnostics, 'setpoints held') == 'throttle', 30,
                     'the station to say it holds the throttle')
    tab.close()
    probe.wait_until(lambda: web_value(diagnostics, 'setpoints held') == 'no', 30,
                     'the station to let go once the page closed')
    assert proc.stop() == 0


def pub_matched(probe, topic):
    return probe.node.count_publishers(topic) > 0


def web_value(diagnostics, key):
    for array in reversed(diagnostics):
        for status in array.status:
            if status.name == 'ground_station: web page':
                return {kv.key: kv.value for kv in status.values}.get(key)
    return None
