"""Issue 27 item 11: docs/experiments.md's run table is the kept results.json of a
``bicopter experiment paper`` run, drawn by scripts/experiment_table.py, with when, on which
commit and by what command that run was made."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location('experiment_table',
                                              ROOT / 'scripts' / 'experiment_table.py')
experiment_table = importlib.util.module_from_spec(spec)
spec.loader.exec_module(experiment_table)


def test_the_doc_shows_the_kept_run():
    assert experiment_table.main(['--check']) == 0, (
        'docs/experiments.md is out of date: run scripts/experiment_table.py')
    text = experiment_table.DOC.read_text(encoding='utf-8')
    data = json.loads(experiment_table.DATA.read_text(encoding='utf-8'))
    for r in data['runs']:
        assert r['made']['commit'] in text and r['made']['command'] in text
    assert {r['name'] for r in data['runs']} >= {'testbed_8kn', 'flight', 'testbed_10kn_jet'}


def _results(roll):
    run = {'name': 'testbed_8kn', 'profile': 'testbed', 'wind_knots': 8.0, 'jet': False,
           'note': '', 'ok': True, 'message': '', 'bag': '/tmp/x/testbed_8kn', 'plot': '/tmp/p',
           'paper_rmse_deg': {'roll': 1.8868, 'pitch': 3.6764},
           'rmse_estimate_deg': {'roll': roll, 'pitch': 4.45},
           'rmse_truth_deg': {'roll': 0.42, 'pitch': 4.74},
           'rmse_estimate_vs_truth_deg': {'roll': 0.38, 'pitch': 0.41},
           'yaw_amplitude_deg': 0.1, 'samples': 9999, 'window_s': [3.0, 31.0], 'wall_s': 61.0}
    return {'duration_s': 28.0, 'seed': 1, 'runs': [run], 'made': {
        'date_utc': '2026-12-25 15:00', 'commit': 'abc1234',
        'command': 'bicopter experiment paper --out runs/paper --duration 28 --seed 1'}}


def _in_tmp(tmp_path, monkeypatch):
    doc = tmp_path / 'experiments.md'
    doc.write_text(f'# runs\n\n{experiment_table.BEGIN}\nold\n{experiment_table.END}\n\nafter\n')
    monkeypatch.setattr(experiment_table, 'DOC', doc)
    monkeypatch.setattr(experiment_table, 'DATA', tmp_path / 'data' / 'paper.json')
    monkeypatch.setattr(experiment_table, 'ROOT', tmp_path)
    return doc


def test_a_run_is_kept_and_tabled_and_a_stale_table_is_caught(tmp_path, monkeypatch, capsys):
    doc = _in_tmp(tmp_path, monkeypatch)
    source = tmp_path / 'results.json'
    source.write_text(json.dumps(_results(0.1289)))
    assert experiment_table.main(['--check']) == 1  # nothing kept yet: one line, no traceback
    assert experiment_table.main(['--from', str(source)]) == 0
    text = doc.read_text()
    assert '| testbed_8kn | 1.8868 | 0.1289 | 0.4200 | 3.6764 | 4.4500 |' in text
    assert ('Run of 2026-12-25 15:00 UTC on commit `abc1234`: `bicopter experiment paper '
            '--out runs/paper --duration 28 --seed 1` (`testbed_8kn`; 61 s wall).') in text
    assert text.startswith('# runs\n\n') and text.endswith('\n\nafter\n') and 'old' not in text
    kept = json.loads(experiment_table.DATA.read_text())
    assert 'bag' not in kept['runs'][0] and 'plot' not in kept['runs'][0]
    assert experiment_table.main(['--check']) == 0

    fresh = experiment_table.kept([_results(0.1290)])  # a fresh run kept, the doc not redrawn
    experiment_table.DATA.write_text(json.dumps(fresh))
    capsys.readouterr()
    assert experiment_table.main(['--check']) == 1
    assert 'out of date' in capsys.readouterr().out


def test_a_results_json_that_does_not_say_how_it_was_made_is_refused(tmp_path, monkeypatch,
                                                                      capsys):
    _in_tmp(tmp_path, monkeypatch)
    old = _results(0.1289)
    del old['made']
    source = tmp_path / 'results.json'
    source.write_text(json.dumps(old))
    assert experiment_table.main(['--from', str(source)]) == 1
    out = capsys.readouterr().out.strip()
    assert out.startswith('error:') and "'made'" in out and '\n' not in out


def test_a_later_run_replaces_the_rows_it_has(tmp_path, monkeypatch):
    doc = _in_tmp(tmp_path, monkeypatch)
    first = _results(0.1289)
    failed = {**first['runs'][0], 'name': 'testbed_8kn_jet', 'jet': True, 'ok': False,
              'message': 'run ended in error: a stray node', 'rmse_estimate_deg': {}}
    first['runs'].append(failed)
    again = _results(1.9)
    again['runs'][0].update(name='testbed_8kn_jet', jet=True)
    again['made'] = {**again['made'], 'date_utc': '2026-12-25 15:30',
                     'command': 'bicopter experiment paper --only testbed_8kn_jet'}
    sources = []
    for i, data in enumerate((first, again)):
        sources.append(tmp_path / f'{i}.json')
        sources[-1].write_text(json.dumps(data))
    assert experiment_table.main(['--from', *map(str, sources)]) == 0
    text = doc.read_text()
    assert '| testbed_8kn | 1.8868 | 0.1289 |' in text
    assert '| testbed_8kn_jet | 1.8868 | 1.9000 |' in text
    assert 'FAILED' not in text
    assert '--seed 1` (`testbed_8kn`; 61 s wall).' in text
    assert ('`bicopter experiment paper --only testbed_8kn_jet` (`testbed_8kn_jet`; 61 s '
            'wall).') in text
    other = _results(0.2)
    other['duration_s'] = 5.0
    sources[1].write_text(json.dumps(other))
    assert experiment_table.main(['--from', *map(str, sources)]) == 1
