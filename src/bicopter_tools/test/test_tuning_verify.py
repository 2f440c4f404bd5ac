"""``bicopter autotune``'s verification through the ROS graph and its report: a short lockstep run
of one gain set (its gains reach the PID nodes, its numbers come from the bag and are reused),
the report's tables and the bar's verdict."""

import math

import numpy as np
import pytest

from bicopter_testing.harness import DomainLease
from bicopter_tools.analysis.series import load_run
from bicopter_tools.tuning import report, verify
from bicopter_tools.tuning.gains import GainSet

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
    import bicopter_bringup.launcher
    import bicopter_tools.experiments

    def no_flight(*args, **kwargs):
        raise AssertionError('flown again')
    monkeypatch.setattr(bicopter_bringup.launcher, 'launch', no_flight)
    monkeypatch.setattr(bicopter_tools.experiments, 'run_paper', no_flight)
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


def _with(s, saturation=None, truth_pitch=None):
    """``s`` with the testbed preset's gains, ``saturation`` in every run and, given
    ``truth_pitch``, a true pitch RMSE that many times the estimate's."""
    s['gains'] = GainSet.preset('testbed').to_params()
    for w in s['winds']:
        w['saturation'] = saturation
        if truth_pitch is not None:
            w['rmse_truth_deg'] = {'roll': 0.4,
                                   'pitch': truth_pitch * w['rmse_estimate_deg']['pitch']}
            w['rmse_estimate_vs_truth_deg'] = {'roll': 0.38, 'pitch': 0.41}
    return s


def _rmse_figure(sets, tmp_path, monkeypatch):
    """The figure ``plot_rmse`` draws, caught where it is closed."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    caught = []
    close = plt.close
    monkeypatch.setattr(plt, 'close', lambda fig=None: (caught.append(fig), close(fig)))
    report.plot_rmse(sets, tmp_path / 'rmse.png')
    return caught[0]


def test_the_saturation_plot_has_a_percent_axis_from_zero_and_says_when_nothing_saturated(
        tmp_path, monkeypatch):
    none = {'max': 0.0, 'actuators': {'motor_left': 0.0, 'servo_left': 0.0}}
    sets = [_with(_set(report.BAR_BASELINE, {8.0: 4.5, 9.0: 5.4, 10.0: 6.4}), none),
            _with(_set('autotuned', {8.0: 1.0, 9.0: 1.2, 10.0: 1.5}), none)]
    ax = _rmse_figure(sets, tmp_path, monkeypatch).axes[2]
    low, high = ax.get_ylim()
    assert low == 0.0 and high >= 1.0
    assert any('no actuator reached a mixer limit' in t.get_text() for t in ax.texts)
    path, _ = report.write_report(sets, tmp_path / 'report', tuned_label='autotuned')
    assert 'No actuator of any set reached a mixer limit in any run.' in path.read_text()

    some = {'max': 0.05, 'actuators': {'motor_left': 0.05, 'servo_left': 0.01}}
    sets[1] = _with(sets[1], some)
    ax = _rmse_figure(sets, tmp_path, monkeypatch).axes[2]
    assert ax.get_ylim() == (0.0, pytest.approx(5.5)) and not ax.texts
    assert 'No actuator' not in report.write_report(sets, tmp_path / 'r2')[0].read_text()


def test_the_estimators_bias_note_gives_one_ratio_when_the_winds_agree():
    same = _with(_set('autotuned', {8.0: 1.0, 9.0: 1.2, 10.0: 1.5}), truth_pitch=2.2)
    (line,) = report.notes_lines([same])
    assert 'is 2.2× the estimate' in line and '2.2–2.2' not in line
    spread = _set('autotuned', {8.0: 1.0, 9.0: 1.2})
    for w, k in zip(spread['winds'], (2.1, 2.4)):
        w['rmse_truth_deg'] = {'roll': 0.4, 'pitch': k * w['rmse_estimate_deg']['pitch']}
    (line,) = report.notes_lines([spread])
    assert 'is 2.1–2.4× the estimate' in line
