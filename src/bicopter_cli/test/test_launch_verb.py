"""``bicopter launch --strict``: a degraded run fails it, an error fails every run (the launcher
stood in by a result)."""

import argparse

from bicopter_bringup import launcher
from bicopter_bringup.launcher import RunResult
from bicopter_cli import launch_verb

DEGRADED = {'name': 'mixer: loop health', 'values': {
    'plan_hz': '357.1', 'run_rate_pct': '48.2', 'run_latency_p99_ms': '31.5',
    'run_missed_pct': '51.6', 'run_saturated_pct': '62.0', 'run_s': '30.1', 'warn_s': '24.50',
    'error_s': '3.25', 'worst': 'ERROR'}}


def _cli(monkeypatch, result, *argv):
    monkeypatch.setattr(launcher, 'launch', lambda *a, **k: result)
    parser = argparse.ArgumentParser()
    launch_verb.add_arguments(parser)
    return launch_verb.main(parser.parse_args(['testbed', *argv]))


def test_strict_fails_a_degraded_run_and_an_error_fails_every_run(monkeypatch, capsys):
    healthy = {'values': dict(DEGRADED['values'], worst='OK')}
    for health, strict, code in ((DEGRADED, False, 0), (DEGRADED, True, 1), (healthy, True, 0)):
        r = RunResult('testbed', 'realtime', 8.0, 1, 30.0, samples=10, health=health)
        assert _cli(monkeypatch, r, *(['--strict'] if strict else [])) == code
    assert 'error: --strict: the loop ran out of plan' in capsys.readouterr().err
    stray = RunResult('testbed', 'lockstep', 8.0, 1, 30.0, samples=10, error='stray publisher …')
    assert not stray.ok and _cli(monkeypatch, stray) == 1
