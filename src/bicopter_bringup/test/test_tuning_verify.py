"""``bicopter autotune``'s verification through the ROS graph, its report and ``--apply``: a short
lockstep run of one gain set (its gains reach the PID nodes, its numbers come from the bag and
are reused), the report's tables and the bar's verdict, and gains set on running PID nodes and on
a board behind serial_bridge with their read-back and one-line refusals."""

import math

import numpy as np
import pytest

from bicopter_common.pytest_fixtures import ros_graph  # noqa: F401
from bicopter_common.testing import DomainLease
from bicopter_bringup.analysis.series import load_run
from bicopter_bringup.cli.main import main as cli_main
from bicopter_bringup.tuning import report, verify
from bicopter_bringup.tuning.gains import GainSet

NO_PITCH = {f'pitch.{k}': 0.0 for k in ('kp', 'ki', 'kd', 'level_kp', 'level_ki')}


@pytest.mark.process
def test_a_set_flies_through_the_graph_with_its_gains_and_is_measured_from_the_bag(
        tmp_path, monkeypatch):
    gains = GainSet.preset('testbed').replace(label='no pitch control', **NO_PITCH)
    plan = verify.StepPlan(amplitude_deg=4.0, half_s=1.5, first_s=4.5, count=1)
    lease = DomainLease()
    try:
        got = verify.verify_set(gains, tmp_path, duration=1.0, winds=(8.0,), step_axes=('roll',),
                                step_plan=plan, launch_kwargs={'composed': 'loop'},
                                domain_id=lease.domain_id)
    finally:
        lease.release()
    [wind] = got['winds']
    assert wind['ok'], wind['message']
    assert wind['samples'] > 200 and math.isfinite(wind['rmse_estimate_deg']['pitch'])
    assert set(wind['saturation']['actuators']) == {'motor_left', 'motor_right', 'servo_left',
                                                    'servo_right'}
    # the set's gains reached the nodes: pid_pitch's P, I and D terms are zero, roll's are not
    run = load_run(wind['bag'], origin=0.0)
    assert len(run.terms['pitch'][1]) > 200
    assert not np.any(run.terms['pitch'][1]) and np.any(run.terms['roll'][1])
    [step] = got['steps']
    assert step['ok'], step['message']
    [one] = step['steps']
    assert (one['axis'], one['from_deg'], one['to_deg']) == ('roll', pytest.approx(4.0),
                                                             pytest.approx(-4.0))
    assert one['rise_s'] is not None and 0 < one['rise_s'] < plan.half_s
    assert step['rise_s'] == one['rise_s']

    # a second verification of the same set takes the stored numbers and flies nothing
    import bicopter_bringup.experiments
    import bicopter_bringup.launcher

    def no_flight(*args, **kwargs):
        raise AssertionError('flown again')
    monkeypatch.setattr(bicopter_bringup.launcher, 'launch', no_flight)
    monkeypatch.setattr(bicopter_bringup.experiments, 'run_paper', no_flight)
    again = verify.verify_set(gains, tmp_path, duration=1.0, winds=(8.0,), step_axes=('roll',),
                              step_plan=plan)
    assert again == got

    path, met = report.write_report([got], tmp_path / 'report', ['a test'], tuned_label=None)
    text = path.read_text()
    assert '| no pitch control |' in text and '## Step response' in text and met is None
    assert (tmp_path / 'report' / 'rmse.png').stat().st_size > 1000
    assert (tmp_path / 'report' / 'steps.png').stat().st_size > 1000


def _set(label, pitch_by_wind):
    return {'label': label, 'form': 'multiwii', 'steps': [], 'gains': {}, 'winds': [
        {'wind_knots': w, 'ok': p is not None, 'message': '' if p is not None else 'stalled',
         'rmse_estimate_deg': {'roll': 0.1, 'pitch': p}, 'rmse_truth_deg': {}, 'saturation': None}
        for w, p in pitch_by_wind.items()]}


def test_the_bar_needs_the_tuned_set_below_the_defaults_at_every_wind():
    base = _set(report.BAR_BASELINE, {8.0: 4.5, 9.0: 5.4, 10.0: 6.4})
    lines, met = report.bar_verdict([base, _set('autotuned', {8.0: 1.0, 9.0: 1.2, 10.0: 1.5})],
                                    'autotuned')
    assert met is True and len(lines) == 3 and all('beats it' in x for x in lines)
    _, met = report.bar_verdict([base, _set('autotuned', {8.0: 1.0, 9.0: 5.5, 10.0: 1.5})],
                                'autotuned')
    assert met is False
    _, met = report.bar_verdict([base, _set('autotuned', {8.0: 1.0, 9.0: None, 10.0: 1.5})],
                                'autotuned')
    assert met is None
    table = report.rmse_table([base], 'estimate')
    assert '| paper, hardware (board estimate) | 3.676 | 4.233 | 9.987 |' in table


def test_the_comparison_sets_are_the_papers_multiwiis_and_the_pole_placement():
    paper, defaults, poles = verify.comparison_sets()
    assert paper.axes['pitch']['ki'] == 0.108  # the paper's flight table
    assert defaults.axes['pitch']['kp'] == 3.3 and defaults.axes['yaw']['ki'] == 0.045
    # `bicopter tune`: Kp 1.0053 N/rad, Kd 0.1706 N·s/rad → 46.15 µs/rad, 7.833 µs·s/rad
    assert poles.form == 'textbook'
    for axis in ('roll', 'pitch'):
        p = poles.axes[axis]
        assert (p['kp'], p['kd'], p['ki']) == (pytest.approx(46.15, abs=0.01),
                                               pytest.approx(7.833, abs=0.001), 0.0)
    o = verify.overrides(poles)
    assert o['pid_pitch.form'] == 'textbook' and o['pid_yaw.kp'] == 300.0
    assert isinstance(verify.overrides(defaults)['pid_pitch.kd'], float)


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
    board = ros_graph.start('bicopter_bridge', 'virtual_board', '--pty', str(path))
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
