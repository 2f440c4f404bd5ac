"""``bicopter autotune --apply``: gains set on running PID nodes and on a board behind
serial_bridge, with their read-back and one-line refusals."""

import pytest

from bicopter_cli.main import main as cli_main
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_tools.tuning.gains import GainSet


def _tuned_file(tmp_path, name, gains):
    path = tmp_path / name
    gains.dump(path, 'test')
    return str(path)


@pytest.mark.process
def test_apply_sets_running_pid_nodes_all_or_nothing_and_refuses_in_one_line(
        ros_graph, tmp_path, capsys, monkeypatch):  # noqa: F811
    from bicopter_common.config import config_file
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_pitch',
                    '--params-file', config_file('bicopter_control', 'pid_testbed.yaml'))
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_roll',
                    '--params-file', config_file('bicopter_control', 'pid_textbook.yaml'))
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_graph.domain_id))
    probe = ros_graph.probe
    for node in ('pid_pitch', 'pid_roll'):
        probe.get_parameters(node, ['kp'], timeout=60)  # waits for the node's services
    good = GainSet.preset('testbed').replace(**{'pitch.kp': 4.7, 'pitch.kd': 31.0,
                                                'pitch.level_kp': 12.3, 'pitch.level_ki': 0.05})
    rc = cli_main(['autotune', '--tuned', _tuned_file(tmp_path, 'good.yaml', good),
                   '--apply', 'nodes', '--axes', 'roll', 'pitch', '--apply-timeout', '30'])
    out, err = capsys.readouterr()
    assert rc == 1
    assert 'pid_pitch: set and read back kp 4.7' in out and 'level_kp 12.3' in out
    assert err.count('\n') == 1 and 'pid_roll: refused: it runs the textbook form' in err
    assert probe.get_parameters('pid_pitch', ['kp', 'kd', 'level_ki']) == {
        'kp': 4.7, 'kd': 31.0, 'level_ki': 0.05}
    # the node refuses TPA beyond 100 %; nothing of the set is taken
    bad = good.replace(**{'pitch.kp': 2.0, 'pitch.dyn_thr_pid': 150})
    rc = cli_main(['autotune', '--tuned', _tuned_file(tmp_path, 'bad.yaml', bad),
                   '--apply', 'nodes', '--axes', 'pitch', '--apply-timeout', '30'])
    out, err = capsys.readouterr()
    assert rc == 1 and err.count('\n') == 1
    assert err.startswith('pid_pitch: refused:') and 'dyn_thr_pid' in err
    assert probe.get_parameters('pid_pitch', ['kp']) == {'kp': 4.7}


@pytest.mark.process
def test_apply_writes_a_board_through_serial_bridge_and_reads_it_back(
        ros_graph, tmp_path, capsys, monkeypatch):  # noqa: F811
    path = tmp_path / 'board'
    board = ros_graph.start('bicopter_virtual_board', 'virtual_board', '--pty', str(path))
    ros_graph.probe.wait_until(lambda: path.exists() or not board.alive(), 30.0, 'the pty')
    # a start-up gain unlike the board's: its mirror (3.3) says the board's table has been read
    # (the preset's own 3.3 would match before the bridge has even connected)
    ros_graph.start('bicopter_bridge', 'serial_bridge', '--ros-args', '-p', f'port:={path}',
                    '-p', 'roll.kp:=5.0')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_graph.domain_id))
    probe = ros_graph.probe
    probe.get_parameters('serial_bridge', ['roll.kp'], timeout=60)  # waits for the services
    probe.wait_until(lambda: probe.get_parameters('serial_bridge', ['roll.kp']) == {
        'roll.kp': pytest.approx(3.3)}, 60.0, 'the board gains mirrored into the parameters')
    level = {f'{a}.level_{t}': v for a in ('roll', 'pitch')
             for t, v in (('kp', 11.0), ('ki', 0.04), ('kd', 100.0))}
    tuned = GainSet.preset('testbed').replace(**{'pitch.kp': 5.1, 'pitch.ki': 0.061,
                                                 'roll.kd': 30.0, **level})
    rc = cli_main(['autotune', '--tuned', _tuned_file(tmp_path, 'tuned.yaml', tuned),
                   '--apply', 'board', '--apply-timeout', '30'])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert 'serial_bridge: set and read back' in out and 'level.kp 11' in out
    assert probe.get_parameters('serial_bridge', ['pitch.kp', 'pitch.ki', 'roll.kd',
                                                  'level.ki']) == {
        'pitch.kp': pytest.approx(5.1), 'pitch.ki': pytest.approx(0.061),
        'roll.kd': pytest.approx(30.0), 'level.ki': pytest.approx(0.04)}
    # two LEVEL tables cannot go on the board's one
    split = tuned.replace(**{'pitch.level_kp': 14.0})
    rc = cli_main(['autotune', '--tuned', _tuned_file(tmp_path, 'split.yaml', split),
                   '--apply', 'board', '--apply-timeout', '30'])
    out, err = capsys.readouterr()
    assert rc == 1 and err.count('\n') == 1 and 'one LEVEL PID' in err
    assert probe.get_parameters('serial_bridge', ['level.kp']) == {'level.kp': pytest.approx(11)}
