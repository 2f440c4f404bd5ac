"""One place per constant: the package modules, launch files, scripts and benchmarks do not type
again what ``bicopter_common`` holds (gravity, the board's limits, QoS profiles, stamp
conversions), and the YAML configs that must hold such a number hold the constant's value."""

import io
from pathlib import Path
import re
import tokenize

import yaml

from bicopter_common.board_units import (MAXCHECK, MAXTHROTTLE, MINCHECK, MINCOMMAND,
                                         MINTHROTTLE)
from bicopter_common.physics import GRAVITY, PAPER_GRAVITY
from bicopter_control.supervisor import ArmingConfig

ROOT = Path(__file__).resolve().parents[1]
#: number → (its home, the modules allowed to type it)
NUMBERS = {
    GRAVITY: 'bicopter_common/physics.py',
    PAPER_GRAVITY: 'bicopter_common/physics.py',
    MINCHECK: 'bicopter_common/board_units.py',
    MAXCHECK: 'bicopter_common/board_units.py',
    MINTHROTTLE: 'bicopter_common/board_units.py',
    MAXTHROTTLE: 'bicopter_common/board_units.py',
}
#: (file, number): a number that only happens to equal a constant, and what it is instead
COINCIDENCES = {
    ('benchmarks/bench_plant_timer.py', 1100.0): 'the base of a made-up PWM pattern',
}
QOS_HOME = 'bicopter_common/qos.py'
STAMPS_HOME = 'bicopter_common/stamps.py'
#: the CDR reader decodes a stamp's two wire fields: parsing, not a conversion of a stamp
STAMP_ARITHMETIC_ALLOWED = ('bicopter_common/cdr.py',)
STAMP_ARITHMETIC = re.compile(r'nanosec\s*\*\s*1e-9|\.sec\s*\*\s*(1e9|1_?000_?000_?000)')


def _sources():
    for pattern in ('src/*/bicopter_*/**/*.py', 'src/*/launch/*.py', 'scripts/*.py',
                    'benchmarks/**/*.py'):
        yield from sorted(ROOT.glob(pattern))


def _rel(path):
    return path.relative_to(ROOT).as_posix()


def _tokens(path):
    return list(tokenize.generate_tokens(io.StringIO(path.read_text()).readline))


def test_no_module_retypes_gravity_or_a_board_limit():
    copies = []
    for path in _sources():
        rel = _rel(path)
        for tok in _tokens(path):
            if tok.type != tokenize.NUMBER:
                continue
            try:
                value = float(tok.string.replace('_', ''))
            except ValueError:  # 0x…, complex
                continue
            home = NUMBERS.get(value)
            if home is None or rel.endswith(home) or (rel, value) in COINCIDENCES:
                continue
            copies.append(f'{rel}:{tok.start[0]}: {tok.string} (use the constant in {home})')
    assert not copies, '\n'.join(copies)


def test_every_qos_profile_comes_from_bicopter_common_qos():
    built = []
    for path in _sources():
        rel = _rel(path)
        if rel.endswith(QOS_HOME):
            continue
        toks = _tokens(path)
        for tok, nxt in zip(toks, toks[1:]):
            if tok.type == tokenize.NAME and tok.string == 'QoSProfile' and nxt.string == '(':
                built.append(f'{rel}:{tok.start[0]} (use keep_last / like of {QOS_HOME})')
    assert not built, '\n'.join(built)


def test_stamps_become_seconds_only_in_bicopter_common_stamps():
    copies = []
    for path in _sources():
        rel = _rel(path)
        if rel.endswith(STAMPS_HOME) or rel.endswith(STAMP_ARITHMETIC_ALLOWED):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split('#', 1)[0]
            if STAMP_ARITHMETIC.search(code):
                copies.append(f'{rel}:{n}: {line.strip()} (use {STAMPS_HOME})')
    assert not copies, '\n'.join(copies)


def test_the_mixer_config_holds_the_board_limits_and_the_arming_defaults():
    p = yaml.safe_load((ROOT / 'src/bicopter_control/config/mixer.yaml').read_text())
    p = p['mixer']['ros__parameters']
    assert p['min_throttle'] == MINTHROTTLE and p['max_throttle'] == MAXTHROTTLE
    assert p['min_command'] == MINCOMMAND and p['min_check'] == MINCHECK
    assert p['failsafe_timeout'] == ArmingConfig().failsafe_timeout
    assert p['failsafe_throttle'] == MINCOMMAND


def test_the_paper_vehicle_falls_with_the_papers_gravity():
    v = yaml.safe_load((ROOT / 'src/bicopter_sim/config/vehicle_paper.yaml').read_text())
    assert v['gravity'] == PAPER_GRAVITY


def test_the_testbed_pid_config_is_multiwiis_default_table():
    """pid_testbed.yaml holds the gains the ``pid`` node defaults to: MultiWii 2.4's table
    (``bicopter_common.board_units.MULTIWII_DEFAULT_PID``)."""
    from bicopter_control.pid_params import gain_specs
    cfg = yaml.safe_load((ROOT / 'src/bicopter_control/config/pid_testbed.yaml').read_text())
    for node, values in cfg.items():
        values = dict(values['ros__parameters'])
        axis = values.pop('axis')
        assert values.pop('form') == 'multiwii' and node == f'pid_{axis}'
        defaults = {p.name: p.default for p in gain_specs(axis, 'multiwii')}
        assert values == {k: defaults[k] for k in values}, node
