"""The tuning verbs on a real graph and on disk: a gain-set result file taken by a PID node at start
(rcl's own params-file parser) and by ``bicopter param load``, ``bicopter sweep``'s outputs and
``bicopter autotune --no-search``."""

import json

from bicopter_cli.main import main as cli_main
from bicopter_common.config import config_file
from bicopter_testing.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_tools.tuning.gains import GainSet


def test_the_result_file_is_taken_by_a_pid_node_at_start_and_by_param_load(
        ros_graph, tmp_path, capsys, monkeypatch):  # noqa: F811
    tuned = GainSet.preset('testbed').replace(**{'pitch.kp': 4.7, 'pitch.kd': 31.0,
                                                 'pitch.level_kp': 12.3})
    first = tmp_path / 'tuned.yaml'
    tuned.dump(first, 'test')
    # rcl's own params-file parser, at start, over the profile's file
    ros_graph.start('bicopter_control', 'pid', '--ros-args', '-r', '__node:=pid_pitch',
                    '--params-file', config_file('bicopter_control', 'pid_testbed.yaml'),
                    '--params-file', str(first))
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_graph.domain_id))

    def get(name):
        capsys.readouterr()
        assert cli_main(['param', 'get', 'pid_pitch', name, '--hide-type',
                         '--timeout', '30']) == 0
        return float(capsys.readouterr().out)

    ros_graph.probe.wait_until(
        lambda: ('pid_pitch', '/') in ros_graph.probe.node.get_node_names_and_namespaces(),
        timeout=60, what='the pid_pitch node')
    assert (get('kp'), get('kd'), get('level_kp')) == (4.7, 31.0, 12.3)
    files = tuned.replace(**{'pitch.kp': 2.2, 'pitch.ki': 0.05}).dump_per_node(
        tmp_path / 'again.yaml')
    capsys.readouterr()
    assert cli_main(['param', 'load', 'pid_pitch', str(files['pitch']), '--timeout', '30']) == 0
    out = capsys.readouterr().out
    assert 'Set parameter kp successful' in out
    assert (get('kp'), get('ki')) == (2.2, 0.05)
    # what `ros2 param load /pid_pitch FILE` runs in Jazzy: rclpy's parameter client, which
    # sets every section of the file on the node — hence one file per node
    from rclpy.parameter_client import AsyncParameterClient
    probe = ros_graph.probe
    client = AsyncParameterClient(probe.node, 'pid_pitch')
    probe.wait_until(client.services_are_ready, 30, 'the parameter services')
    files = tuned.replace(**{'pitch.kp': 5.5, 'pitch.kd': 17.0}).dump_per_node(
        tmp_path / 'third.yaml')
    future = client.load_parameter_file(str(files['pitch']))
    probe.wait_until(future.done, 30, 'set_parameters')
    assert all(r.successful for r in future.result().results)
    assert (get('kp'), get('kd'), get('ki')) == (5.5, 17.0, 0.03)


def test_sweep_writes_its_table_summary_and_plot(tmp_path, capsys):
    out = tmp_path / 'sw'
    rc = cli_main(['sweep', '--runs', '2', '--workers', '1', '--duration', '6',
                   '--wind-start', '3', '--measure-from', '3', '--within', '50',
                   '--spread', 'mass=0.2', 'servo_deadband_us=0:8', '--no-progress',
                   '--out', str(out)])
    assert rc == 0, capsys.readouterr().err
    assert (out / 'sweep.png').stat().st_size > 1000
    rows = (out / 'sweep.csv').read_text().splitlines()
    assert len(rows) == 3 and 'rmse_pitch' in rows[0] and 'servo_deadband_us' in rows[0]
    s = json.loads((out / 'summary.json').read_text())
    assert s['within']['share'] == 1.0 and s['within']['runs'] == 2
    text = (out / 'summary.md').read_text()
    # what was drawn, the distribution of the error the share counts, the worst runs
    assert '| servo_deadband_us: servo dead band (µs) | 0 … 8 |' in text
    assert '| mass: mass (kg) | nominal × (1 ± 0.2) |' in text
    assert '| error (deg): estimate √(roll² + pitch²) |' in text
    assert text.count('| run ') == 3  # header + 2 runs
    assert cli_main(['sweep', '--spread', 'nonsense=1', '--out', str(out)]) == 2
    assert 'nonsense' in capsys.readouterr().err


def test_no_search_takes_the_best_of_a_finished_study_and_says_why_not(tmp_path, capsys):
    db = tmp_path / 'a.db'
    args = ['autotune', '--axes', 'pitch', '--winds', '9', '--seeds', '1', '--duration', '3',
            '--wind-start', '1', '--measure-from', '1', '--workers', '1', '--no-progress',
            '--study', str(db), '--out', str(tmp_path / 'a.yaml')]
    assert cli_main(args + ['--trials', '2']) == 0
    searched = capsys.readouterr().out
    assert cli_main(args + ['--no-search']) == 0
    again = capsys.readouterr().out
    best = [line for line in searched.splitlines() if line.startswith('  pitch:')]
    assert best and best == [line for line in again.splitlines() if line.startswith('  pitch:')]
    assert 'of 2 trials' in again
    assert cli_main(args + ['--no-search', '--study-name', 'other']) == 2
    assert "no study 'other'" in capsys.readouterr().err
    assert cli_main(args + ['--no-search', '--study', str(tmp_path / 'none.db')]) == 2
    assert 'no study file' in capsys.readouterr().err
    assert not (tmp_path / 'none.db').exists()
    back = GainSet.load(tmp_path / 'a.pid_pitch.yaml')
    assert back.form == 'multiwii' and back.axes['pitch']['kp'] > 0
