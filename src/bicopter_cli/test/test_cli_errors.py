"""The CLI's own errors: a verb's argument error shows that verb's usage, and a closed stdout
(``bicopter … | head``) ends a verb quietly with 128 + SIGPIPE."""

import signal
import subprocess
import sys

import pytest

from bicopter_cli.main import main as cli_main


@pytest.mark.parametrize('argv, usage', [
    (['analyze', 'runs/x', '--plots', 'out/'], 'usage: bicopter analyze '),
    (['bag', 'info', 'runs/x', '--jsn'], 'usage: bicopter bag info '),
    (['tune', '--b', '1939.7', 'extra'], 'usage: bicopter tune '),
])
def test_an_unknown_argument_shows_the_verbs_usage(argv, usage, capsys):
    with pytest.raises(SystemExit) as stop:
        cli_main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    unknown = " ".join(argv[-2:] if argv[0] == "analyze" else argv[-1:])
    assert err.startswith(usage) and f"unrecognized arguments: {unknown}" in err, err


def test_a_closed_stdout_is_a_quiet_exit(tmp_path):
    proc = subprocess.Popen([sys.executable, '-m', 'bicopter_cli.main', 'tune'], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL)
    proc.stdout.close()  # the reader has gone before the first line, as `| head -0` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 128 + signal.SIGPIPE, err
    assert err == ''
