#!/usr/bin/env python3
"""The run table of ``docs/experiments.md``, drawn from a ``bicopter experiment paper`` run.

    .venv/bin/python scripts/experiment_table.py --from runs/paper/results.json
        # keep that run's results.json in docs/data/experiment_paper.json, rewrite the table
    .venv/bin/python scripts/experiment_table.py --from runs/paper/results.json \
        runs/again/results.json   # the rows of a later run replace the earlier's of that name
    .venv/bin/python scripts/experiment_table.py          # rewrite the table from the kept file
    .venv/bin/python scripts/experiment_table.py --check  # exit 1 when the doc is out of date

The table between the ``experiment-table`` markers is :func:`bicopter_tools.experiments.
results_table` of the kept results.json (the same table the run wrote to its results.md), under
a line per run that says when, on which commit and by what command it was made, and which rows
it gave.
``tests/test_experiment_table.py`` checks that the doc is current.
"""

import argparse
import json
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / 'docs' / 'experiments.md'
DATA = ROOT / 'docs' / 'data' / 'experiment_paper.json'
BEGIN, END = '<!-- experiment-table:begin -->', '<!-- experiment-table:end -->'
#: Where a run's files were on the machine that made it: no use in a clone.
LOCAL = ('bag', 'plot')


def kept(sources):
    """One results.json of the ``sources`` (results.json dicts, oldest first): every run row
    from the last source that has it, in the order of the paper's runs, with the ``made`` of its
    source, without the run's local paths."""
    from bicopter_tools.experiments import JET_RUNS, PAPER_RUNS
    durations = {d['duration_s'] for d in sources}
    if len(durations) > 1:
        raise ValueError(f'the runs measured different windows ({sorted(durations)} s): '
                         'one table needs one --duration')
    rows = {}
    for data in sources:
        made = data.get('made') or {}
        if not made.get('commit') or not made.get('command'):
            raise ValueError('a results.json does not say when and how it was made (its '
                             "'made' entry); it comes from an older bicopter experiment")
        for r in data['runs']:
            rows[r['name']] = {**{k: v for k, v in r.items() if k not in LOCAL}, 'made': made}
    order = [r.name for r in PAPER_RUNS + JET_RUNS]
    return {'duration_s': durations.pop(), 'seed': sources[-1]['seed'],
            'runs': sorted(rows.values(), key=lambda r: order.index(r['name'])
                           if r['name'] in order else len(order))}


def block(data):
    """The doc's Markdown between the markers, for ``data`` (a kept results.json)."""
    from bicopter_tools.experiments import results_table
    heads = {}
    for r in data['runs']:
        made = r['made']
        heads.setdefault((made['date_utc'], made['commit'], made['command']), []).append(r)
    lines = [f'Run of {date} UTC on commit `{commit}`: `{command}` (' + ', '.join(
             f'`{r["name"]}`' for r in runs) + f'; {sum(r.get("wall_s") or 0.0 for r in runs):.0f} '
             's wall).' for (date, commit, command), runs in heads.items()]
    return '\n'.join(lines) + f'\n\n{results_table(data).strip()}'


def doc_block(text):
    """The text between the markers (None when they are missing)."""
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--from', dest='sources', nargs='+', metavar='RESULTS_JSON',
                        help='the results.json of runs to keep in '
                        f'{DATA.relative_to(ROOT)} first (a later run\'s rows replace an '
                        'earlier\'s of the same name)')
    parser.add_argument('--check', action='store_true',
                        help=f'only check that {DOC.relative_to(ROOT)} is current')
    args = parser.parse_args(argv)
    text = DOC.read_text(encoding='utf-8')
    if doc_block(text) is None:
        print(f'{DOC.relative_to(ROOT)}: missing the {BEGIN} … {END} markers')
        return 1
    try:
        if args.sources:
            data = kept([json.loads(Path(p).read_text(encoding='utf-8')) for p in args.sources])
            DATA.parent.mkdir(parents=True, exist_ok=True)
            DATA.write_text(json.dumps(data, indent=2) + '\n', encoding='utf-8')
        data = json.loads(DATA.read_text(encoding='utf-8'))
        table = block(data)
    except (OSError, ValueError, KeyError) as exc:
        print(f'error: {exc}')
        return 1
    if args.check:
        if doc_block(text) != table:
            print(f'{DOC.relative_to(ROOT)} is out of date: run scripts/experiment_table.py')
            return 1
        return 0
    head, rest = text.split(BEGIN, 1)
    DOC.write_text(f'{head}{BEGIN}\n{table}\n{END}{rest.split(END, 1)[1]}', encoding='utf-8')
    print(f'wrote the run table of {DOC.relative_to(ROOT)} from {DATA.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
