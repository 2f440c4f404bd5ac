"""Unsafe finite values are refused with the reason: the virtual board's options in one line
(issue 25)."""

import subprocess

import pytest

from bicopter_testing.harness import node_command


@pytest.mark.parametrize('args,words', [
    (['--loop-hz', '0'], 'argument --loop-hz: 0 is outside 50…1000'),
    (['--wind-knots', '1e308'], 'argument --wind-knots: 1e308 is outside 0…60'),
    (['--rc-rate', '251'], 'argument --rc-rate: 251 is outside 0…250'),
    (['--ros-args', '-p', 'rc_expo:=150'], 'argument --rc-expo: 150 is outside 0…100'),
    (['--thr-mid', '0'], 'argument --thr-mid: 0 is outside 1…100'),
    (['--thr-expo', '101'], 'argument --thr-expo: 101 is outside 0…100'),
    (['--dyn-thr-pid', '129'], 'argument --dyn-thr-pid: 129 is outside 0…100'),
    (['--baud', 'fast'], "argument --baud: 'fast' is not an integer"),
])
def test_the_virtual_board_refuses_bad_options_in_one_line(args, words):
    # --tcp 0 and --duration: a board that does start stops by itself and takes no shared path
    run = subprocess.run(node_command('bicopter_virtual_board', 'virtual_board', '--tcp', '0',
                                      '--duration', '5', *args),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, (run.stdout, run.stderr)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'virtual_board: error: {words}'), run.stderr
