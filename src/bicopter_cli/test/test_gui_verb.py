"""``bicopter gui``: its options become the ground-station node's parameters, and a port in use
is one line and exit 2 through the verb too."""

import socket
import sys

from bicopter_cli import gui_verb, main as cli_main
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401


def test_gui_verb_options_become_node_parameters():
    args = cli_main.build_parser().parse_args(
        ['gui', '--port', '9000', '--no-foxglove', '--namespace', 'bicopter1'])
    argv = gui_verb.node_argv(args)
    assert argv[:2] == ['ground_station', '--ros-args']
    assert 'host:=127.0.0.1' in argv and 'port:=9000' in argv and 'foxglove:=false' in argv
    assert argv[-2:] == ['-r', '__ns:=/bicopter1']


def test_port_in_use_is_one_line_and_exit_2(ros_graph):  # noqa: F811
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = ros_graph.start_command(
            [sys.executable, '-m', 'bicopter_cli.main', 'gui', '--port', str(port),
             '--no-foxglove'], label='gui')
        ros_graph.probe.wait_until(lambda: not proc.alive(), 60, 'bicopter gui to exit')
    out = proc.output()
    assert proc.proc.returncode == 2, out
    assert f'cannot serve the page on 127.0.0.1:{port}' in out
    assert 'Traceback' not in out
