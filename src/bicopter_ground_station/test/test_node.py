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
