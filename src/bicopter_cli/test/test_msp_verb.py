"""``bicopter msp budget|decode`` on the command line's entry points."""

import argparse

from bicopter_cli import msp_verb


def run(argv, capsys):
    p = argparse.ArgumentParser()
    msp_verb.add_arguments(p)
    rc = msp_verb.main(p.parse_args(argv))
    return rc, capsys.readouterr()


def test_budget_table(capsys):
    rc, out = run(['budget', '--plan', 'default'], capsys)
    assert rc == 0
    assert '| default | 4030 | 1750 | 35% | 225 | 63% of 357 | yes |' in out.out
    rc, out = run(['budget', '--dialect', 'betaflight'], capsys)
    assert rc == 0
    assert '| default | 935 | 760 | 8% | 60 | 60% of 100 | yes |' in out.out


def test_decode_reports_a_missing_bag_in_one_line(capsys, tmp_path):
    rc, out = run(['decode', str(tmp_path / 'nothing')], capsys)
    assert rc == 1 and out.err.count('\n') == 1 and 'no such file' in out.err
