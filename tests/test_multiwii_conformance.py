"""The virtual board's MultiWii loop against the original MultiWii 2.4 code, cycle by cycle.

``tests/data/multiwii_2.4_golden/`` (README there) holds, for five regimes of 4 000 loop cycles,
the inputs and outputs of MultiWii 2.4's own code (IMU.cpp, MultiWii.cpp, Output.cpp, built on a
host). Its inputs drive :class:`bicopter_virtual_board.board_firmware.FlightLoop` — the loop
the virtual board runs, on the project's estimator, PID and mixer cores — the way the fixture's
harness drove the firmware: the RC block when our timing says so (checked against the
``rc_block`` column), ``rcData`` from the fixture, and its one gyro value fed to both the
estimator and the PID. Every output column must equal the firmware's on every cycle; a failure
lists, per column, the number of differing cycles and the first one. ``tests/README.md`` says
what this covers and what not.

Run as a script to print the per-column match counts: ``python tests/test_multiwii_conformance.py
[DIR]`` (default: the fixture beside this file).
"""

import csv
import gzip
from pathlib import Path
import sys

import pytest

from bicopter_virtual_board.board_firmware import DEFAULT_PID, FlightLoop

DATA = Path(__file__).parent / 'data' / 'multiwii_2.4_golden'
REGIMES = ('rest', 'slow', 'fast', 'accel', 'sticks')
#: Output columns compared, as (fixture column, what our loop produced).
COLUMNS = ('rc_block', 'angle_roll', 'angle_pitch', 'heading', 'rccmd_roll', 'rccmd_pitch',
           'rccmd_yaw', 'rccmd_throttle', 'pid_roll', 'pid_pitch', 'pid_yaw', 'motor_left',
           'motor_right', 'servo_left', 'servo_right', 'acc_gate', 'heading_ovf')
RC = ('rc_roll', 'rc_pitch', 'rc_yaw', 'rc_throttle', 'rc_aux1', 'rc_aux2', 'rc_aux3', 'rc_aux4')


def load(directory, regime):
    """The fixture's rows of one regime as dicts of ints."""
    path = Path(directory) / f'{regime}.csv.gz'
    with gzip.open(path, 'rt', newline='') as f:
        return [{k: int(v) for k, v in row.items()} for row in csv.DictReader(f)]


def drive(rows):
    """Run the board's flight loop on the fixture's inputs; one dict of outputs per row.

    The fixture's configuration: MultiWii's LoadDefaults (PID table, RC rate/expo 90/65,
    throttle mid/expo 50/0), MINTHROTTLE 1150, MAXTHROTTLE 1850, angle mode.
    """
    loop = FlightLoop(DEFAULT_PID, rc_rate8=90, rc_expo8=65, thr_mid8=50, thr_expo8=0,
                      minthrottle=1150, maxthrottle=1850)
    out = []
    for r in rows:
        due = loop.rc_due(r['t_us'])
        if due:
            loop.rc_block([r[k] for k in RC])
        gyro = (r['gyro_x'], r['gyro_y'], r['gyro_z'])
        loop.step(r['t_us'], (r['acc_x'], r['acc_y'], r['acc_z']), gyro, gyro, r['armed'] == 1)
        roll, pitch, heading = loop.angle
        cmd, pid = loop.rc_command, loop.axis_pid
        out.append({
            'rc_block': int(due), 'angle_roll': roll, 'angle_pitch': pitch, 'heading': heading,
            'rccmd_roll': cmd[0], 'rccmd_pitch': cmd[1], 'rccmd_yaw': cmd[2],
            'rccmd_throttle': cmd[3], 'pid_roll': pid[0], 'pid_pitch': pid[1], 'pid_yaw': pid[2],
            'motor_left': loop.motor[0], 'motor_right': loop.motor[1],
            'servo_left': loop.servo[4], 'servo_right': loop.servo[5],
            'acc_gate': int(loop.imu.acc_used), 'heading_ovf': int(loop.imu.heading_wrapped)})
    return out


def compare(rows, outputs):
    """``{column: (cycles that match, first differing cycle or None)}``."""
    result = {}
    for col in COLUMNS:
        bad = [r['cycle'] for r, o in zip(rows, outputs) if r[col] != o[col]]
        result[col] = (len(rows) - len(bad), bad[0] if bad else None)
    return result


@pytest.mark.parametrize('regime', REGIMES)
def test_every_column_of_every_cycle_matches_the_firmware(regime):
    rows = load(DATA, regime)
    assert len(rows) == 4000 and [r['cycle'] for r in rows] == list(range(4000))
    result = compare(rows, drive(rows))
    differing = {c: f'{len(rows) - n} cycles differ, first at cycle {first} (firmware '
                    f'{rows[first][c]})' for c, (n, first) in result.items() if first is not None}
    assert not differing, f'{regime}: ' + '; '.join(f'{c}: {d}' for c, d in differing.items())


def main(argv):
    directory = Path(argv[1]) if len(argv) > 1 else DATA
    if not all((directory / f'{r}.csv.gz').exists() for r in REGIMES):
        print(f'{directory}: no MultiWii golden fixture here (need '
              f'{", ".join(r + ".csv.gz" for r in REGIMES)})', file=sys.stderr)
        return 2
    print('regime  ' + ' '.join(COLUMNS))
    for regime in REGIMES:
        rows = load(directory, regime)
        result = compare(rows, drive(rows))
        print(f'{regime:7s} ' + ' '.join(
            f'{n}' + ('' if first is None else f'(first {first})') for n, first in result.values()))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
