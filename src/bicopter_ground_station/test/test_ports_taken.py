"""Both ports of the ground station taken: one line that names the page's and Foxglove's."""

import socket

from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401


def _taken():
    s = socket.socket()
    s.bind(('127.0.0.1', 0))
    s.listen()
    return s


def test_both_ports_taken_are_named_in_one_line(ros_graph):  # noqa: F811
    with _taken() as page, _taken() as fox:
        page_port, fox_port = page.getsockname()[1], fox.getsockname()[1]
        proc = ros_graph.start('bicopter_ground_station', 'ground_station', '--ros-args',
                               '-p', f'port:={page_port}', '-p', f'foxglove_port:={fox_port}')
        ros_graph.probe.wait_until(lambda: not proc.alive(), 60, 'the ground station to exit')
    out = proc.output()
    assert proc.proc.returncode == 2, out
    lines = [line for line in out.splitlines() if 'cannot' in line]
    assert len(lines) == 1, out
    assert f'cannot serve the page on 127.0.0.1:{page_port}' in lines[0]
    assert f'cannot start the Foxglove endpoint on 127.0.0.1:{fox_port}' in lines[0]
    assert 'Traceback' not in out
