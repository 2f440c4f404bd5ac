"""Unsafe finite values are refused with the reason: the serial bridge's parameters through the
real parameter services and at start-up (issue 25)."""

import socket

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401


def _closed_port():
    """A TCP port on 127.0.0.1 that nobody listens on now (the bridge keeps reconnecting)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


UNSAFE = {
    'setpoint_timeout': (60.0, 'until then the board flies the last setpoint: at most 2 s'),
    'rc_rate': (1.0, 'at least 20 Hz'),
    'deg_per_us': (10.0, '5° to 250° per full stick'),
}


def test_the_bridge_refuses_unsafe_values_with_the_reason(ros_graph):  # noqa: F811
    port = f'port:=socket://127.0.0.1:{_closed_port()}'
    ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p', port)
    probe = ros_graph.probe
    before = probe.get_parameters('serial_bridge', list(UNSAFE), timeout=120.0)
    for name, (value, words) in UNSAFE.items():
        [(ok, reason)] = probe.set_parameters('serial_bridge', {name: value})
        assert not ok and words in reason, (name, reason)
    assert probe.get_parameters('serial_bridge', list(UNSAFE)) == before
    proc = ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p', port,
                           '-r', '__node:=second', '-p', 'setpoint_timeout:=60')
    proc.proc.wait(120)
    lines = [line for line in proc.output().splitlines() if line.strip()]
    assert proc.proc.returncode == 2 and len(lines) == 1, proc.output()
    assert lines[0].startswith('error: parameter setpoint_timeout = 60.0 is above its maximum')
