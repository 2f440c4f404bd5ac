"""``bicopter tune --poly``: the polynomial as the paper writes it (1 331 1950) or monic (331
1950); any other count of coefficients is one line and exit 2."""

from bicopter_cli.main import main as cli_main


def test_poly_with_and_without_its_leading_one_gives_the_same_gains(capsys):
    assert cli_main(['tune', '--poly', '1', '331', '1950', '--b', '1939.7']) == 0
    with_one = capsys.readouterr().out
    assert cli_main(['tune', '--poly', '331', '1950', '--b', '1939.7']) == 0
    assert capsys.readouterr().out == with_one
    assert 'Kd = 331 / 1939.7 = 0.1706' in with_one and 'Kp = 1950 / 1939.7 = 1.0053' in with_one
    assert cli_main(['tune', '--poly', '2', '662', '3900', '--b', '1939.7']) == 0
    assert capsys.readouterr().out == with_one


def test_other_coefficient_counts_are_one_line(capsys):
    for poly in (['1', '2', '3', '4'], ['5'], ['0', '331', '1950']):
        assert cli_main(['tune', '--poly', *poly]) == 2
        captured = capsys.readouterr()
        assert captured.out == '' and len(captured.err.strip().splitlines()) == 1, captured.err
        assert '--poly takes A1 A0' in captured.err
