"""Every option and argument of every verb says what it is in ``--help``; the listings that
``run --help`` and ``launch --list`` print are the project's, aligned."""

import argparse

from bicopter_cli import run_verb
from bicopter_cli.main import build_parser, main as cli_main


def _parsers(parser, name='bicopter'):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f'{name} {sub_name}')


# the introspection verbs are being reworked on another branch (issue 27 items 5-8): the lead
# takes them in here once that is merged
ELSEWHERE = ('bicopter node', 'bicopter param', 'bicopter topic')


def test_every_option_of_every_verb_has_a_help_text():
    missing = [f'{name} {"/".join(a.option_strings) or a.dest}'
               for name, parser in _parsers(build_parser()) if not name.startswith(ELSEWHERE)
               for a in parser._actions
               if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
               and not (a.help or '').strip()]
    assert not missing, 'no help text: ' + ', '.join(missing)


def test_sweep_help_names_only_options_it_has():
    sweep = dict(_parsers(build_parser()))['bicopter sweep']
    gains = next(a for a in sweep._actions if '--gains' in a.option_strings)
    assert '--form' not in gains.help and '--form' not in sweep._option_string_actions


def test_run_lists_the_project_packages_only(capsys):
    assert run_verb.run(['--help']) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()
              if line.startswith('  ')]
    assert 'bicopter_sim' in listed
    assert all(pkg.replace('_', '').isalnum() and pkg.islower() for pkg in listed), listed


def test_launch_list_is_aligned(capsys):
    assert cli_main(['launch', '--list']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith('testbed_textbook ') for line in lines)
    starts = {len(line) - len(line.split(None, 1)[1]) for line in lines}
    assert len(starts) == 1, lines
