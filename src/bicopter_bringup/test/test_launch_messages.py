"""What the launcher tells a user without a graph run: the RMSE window it used, a ``--set`` of a
node the profile lacks, and how to reach a run that moved to another domain."""

import pytest

from bicopter_bringup import launcher
from bicopter_bringup.launcher import RunResult, plan
from bicopter_bringup.profiles import RMSE_SKIP_S, load_profile
from bicopter_common.params import ConfigError


def test_the_summary_prints_the_rmse_window():
    rmse = {'estimate_vs_setpoint': {'roll': 0.1, 'pitch': 5.6}}
    r = RunResult('testbed', 'lockstep', 8.0, 1, 30.0, samples=10, rmse_deg=rmse,
                  window_s=(RMSE_SKIP_S, 30.0))
    assert ('RMSE over 3–30 s after the first attitude sample (the same window: bicopter analyze '
            'BAG --start 3 --end 30)') in r.summary()


def test_the_test_bed_window_is_the_shared_default():
    assert load_profile('testbed').rmse_skip == RMSE_SKIP_S
    assert load_profile('testbed_textbook').rmse_skip == RMSE_SKIP_S


def test_a_set_of_a_node_the_profile_lacks_is_refused_naming_its_nodes():
    with pytest.raises(ConfigError) as err:
        plan('testbed', overrides={'pid_rol.kp': 3})
    message = str(err.value)
    assert "no node 'pid_rol'" in message and 'pid_roll' in message and 'mixer' in message
    assert '\n' not in message
    _, _, commands = plan('testbed', overrides={'pid_roll.kp': 3})
    assert any('kp:=3' in argv for name, argv in commands if name == 'pid_roll')


class _Lease:
    domain_id = 114

    def release(self):
        pass


class _Stop(Exception):
    pass


def test_a_run_moved_to_another_domain_says_how_to_reach_it(monkeypatch, tmp_path):
    lines = []
    monkeypatch.setattr(launcher, '_running_nodes', lambda domain, names: {'plant'})
    monkeypatch.setattr('bicopter_common.domains.DomainLease', _Lease)

    def stop(_say):
        raise _Stop
    monkeypatch.setattr(launcher, 'ensure_compiled', stop)
    with pytest.raises(_Stop):
        launcher.launch('testbed', duration=5.0, log_dir=tmp_path, echo=lines.append)
    moved = [line for line in lines if 'using domain 114' in line]
    assert len(moved) == 1 and 'ROS_DOMAIN_ID=114 bicopter topic list' in moved[0], lines
