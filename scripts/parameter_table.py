#!/usr/bin/env python3
"""The parameter table of ``docs/control.md``, drawn from the nodes' own parameter specs.

    .venv/bin/python scripts/parameter_table.py          # rewrite the table in docs/control.md
    .venv/bin/python scripts/parameter_table.py --check  # exit 1 when the doc is out of date

Every parameter of every node (the ``Param`` lists the nodes declare, and the virtual board's
numeric options): what it accepts and why that is the bound — the same ``why`` text a refusal
gives. Written between the ``parameter-table`` markers; ``tests/test_parameter_table.py`` checks
that the doc is current, that every bound has its reason and that every shipped parameter file
keeps to the bounds.
"""

import argparse
import math
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / 'docs' / 'control.md'
BEGIN, END = '<!-- parameter-table:begin -->', '<!-- parameter-table:end -->'


def node_specs():
    """``{node: [Param]}`` of every node, as each declares them. The PIDs appear in both forms
    (``pid`` is the MultiWii form, the default; ``pid (textbook)`` lists the gains whose bounds
    differ there); the serial bridge's poll rates and board gains share one spec each."""
    from bicopter_bags import recorder_node, replay_node
    from bicopter_bridge import bridge_node
    from bicopter_control import mixer_node, pid_node, pid_params, setpoint_node
    from bicopter_estimation import estimator_node
    from bicopter_ground_station import ground_station_node
    from bicopter_sim import imu_node, plant_node
    textbook = {p.name: p for p in pid_params.gain_specs('roll', 'textbook')}
    multiwii = pid_params.gain_specs('roll', 'multiwii')
    return {
        'plant': list(plant_node.SPECS),
        'imu': list(imu_node.SPECS),
        'attitude_estimator': estimator_node.structural_specs() + estimator_node.tunable_specs(),
        'pid': pid_node._structural_specs() + multiwii,
        'pid (textbook)': [textbook[p.name] for p in multiwii
                           if textbook[p.name].why != p.why],
        'mixer': mixer_node._specs(),
        'setpoint': setpoint_node._specs(),
        'serial_bridge': bridge_node._specs(),
        'recorder': list(recorder_node.SPECS),
        'replay': list(replay_node.SPECS),
        'ground_station': list(ground_station_node.SPECS),
    }


def board_options():
    """``{option: (type, low, high, why)}`` of the virtual board's numeric options."""
    from bicopter_virtual_board.virtual_board import BOUNDS
    return dict(BOUNDS)


def _number(x):
    return f'{x:g}'


def _degrees(spec):
    """The bound in degrees too, for angles in rad."""
    if spec.unit not in ('rad', 'rad/s') or spec.min is None or spec.max is None:
        return ''
    unit = '°' if spec.unit == 'rad' else ' °/s'
    return f' ({math.degrees(spec.min):.3g} … {math.degrees(spec.max):.3g}{unit})'


def _default(spec):
    value = spec.default
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_default_item(v) for v in value) + ']'
    return f"'{value}'" if isinstance(value, str) else str(value)


def _default_item(v):
    return _number(v) if isinstance(v, float) else repr(v)


def _collapsed(specs):
    """The serial bridge's ``poll.<item>`` and ``<axis>.k*`` specs as one row each."""
    out, groups = [], {}
    for spec in specs:
        if spec.name.startswith('poll.'):
            key = 'poll.<item>'
        elif '.' in spec.name:
            key = '<axis>.kp, .ki, .kd'
        else:
            out.append((spec.name, spec))
            continue
        if key not in groups:
            groups[key] = spec
            out.append((key, spec))
    return out


def rows():
    """The table's Markdown lines."""
    lines = ['| node | parameter | default | accepted | set | why the bound is that |',
             '|---|---|---|---|---|---|']
    for node, specs in node_specs().items():
        for name, spec in _collapsed(specs):
            default = 'by plan' if name == 'poll.<item>' else (
                'by axis' if name.startswith('<axis>') else _default(spec))
            accepted = spec.bounds_text() + _degrees(spec)
            when = 'at start' if spec.read_only else 'any time'
            why = spec.why or '—'
            lines.append(f'| {node} | `{name}` | {default} | {accepted} | {when} | {why} |')
    for option, (kind, low, high, why) in board_options().items():
        lines.append(f'| virtual_board | `--{option.replace("_", "-")}` | | {_number(low)} … '
                     f'{_number(high)} | at start | {why} |')
    return [line.replace('\n', ' ') for line in lines]


def block():
    return '\n'.join(rows())


def doc_block(text):
    """The text between the markers (None when they are missing)."""
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true',
                        help='only check that docs/control.md is current')
    args = parser.parse_args(argv)
    text = DOC.read_text()
    if doc_block(text) is None:
        print(f'{DOC.relative_to(ROOT)}: missing the {BEGIN} … {END} markers')
        return 1
    if args.check:
        if doc_block(text) != block():
            print(f'{DOC.relative_to(ROOT)} is out of date: run scripts/parameter_table.py')
            return 1
        return 0
    head, rest = text.split(BEGIN, 1)
    DOC.write_text(f'{head}{BEGIN}\n{block()}\n{END}{rest.split(END, 1)[1]}')
    print(f'wrote the parameter table of {DOC.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
