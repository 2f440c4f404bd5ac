"""The virtual board's MultiWii loop against the original MultiWii 2.4 code, cycle by cycle.

Two fixtures (READMEs there) hold the inputs and outputs of MultiWii 2.4's own code (IMU.cpp,
MultiWii.cpp, Output.cpp, built on a host) for regimes of 4 000 loop cycles each:
``tests/data/multiwii_2.4_golden/`` five in angle mode with the default settings, and
``tests/data/multiwii_2.4_golden_modes/`` four more: horizon mode, acro mode, angle mode with
``rollPitchRate``/``yawRate``/``dynThrPID`` (TPA) set, and acro with other rates and stick curve
(their settings are columns of each file). The inputs drive
:class:`bicopter_virtual_board.board_firmware.FlightLoop` — the loop the virtual board runs, on the
project's estimator, PID and mixer cores — the way the fixtures' harness drove the firmware: the
RC block when our timing says so (checked against the ``rc_block`` column), ``rcData`` from the
fixture, its one gyro value fed to both the estimator and the PID, the mode flags and ``conf``
bytes of the file. Every output column must equal the firmware's on every cycle; a failure lists,
per column, the number of differing cycles and the first one. ``tests/README.md`` says what this
covers and what not.

Run as a script to print the per-column match counts: ``python tests/test_multiwii_conformance.py
[DIR …]`` (default: both fixtures beside this file).
"""

import csv
import gzip
from pathlib import Path
import sys

import pytest

from bicopter_virtual_board.board_firmware import DEFAULT_PID, FlightLoop

DATA = Path(__file__).parent / 'data' / 'multiwii_2.4_golden'
MODES_DATA = Path(__file__).parent / 'data' / 'multiwii_2.4_golden_modes'
REGIMES = ('rest', 'slow', 'fast', 'accel', 'sticks')
MODE_REGIMES = ('horizon', 'acro', 'rates_tpa', 'acro_rates')
FIXTURES = {DATA: REGIMES, MODES_DATA: MODE_REGIMES}
#: Output columns compared, as (fixture column, what our loop produced).
COLUMNS = ('rc_block', 'angle_roll', 'angle_pitch', 'heading', 'rccmd_roll', 'rccmd_pitch',
           'rccmd_yaw', 'rccmd_throttle', 'pid_roll', 'pid_pitch', 'pid_yaw', 'motor_left',
           'motor_right', 'servo_left', 'servo_right', 'acc_gate', 'heading_ovf')
#: Columns the modes fixture adds: the firmware's horizon blend and annexCode's dynP8/dynD8.
MODE_COLUMNS = ('horizon_prop', 'dyn_p8_roll', 'dyn_p8_pitch', 'dyn_d8_roll', 'dyn_d8_pitch')
#: The modes fixture's settings, per file: the flags and ``conf`` bytes it ran with.
SETTINGS = ('angle_mode', 'horizon_mode', 'rc_rate8', 'rc_expo8', 'thr_mid8', 'thr_expo8',
            'roll_pitch_rate', 'yaw_rate', 'dyn_thr_pid')
RC = ('rc_roll', 'rc_pitch', 'rc_yaw', 'rc_throttle', 'rc_aux1', 'rc_aux2', 'rc_aux3', 'rc_aux4')


def load(directory, regime):
    """The fixture's rows of one regime as dicts of ints."""
    path = Path(directory) / f'{regime}.csv.gz'
    with gzip.open(path, 'rt', newline='') as f:
        return [{k: int(v) for k, v in row.items()} for row in csv.DictReader(f)]


def settings(rows):
    """The flags and ``conf`` bytes the firmware ran with: the modes fixture's columns (constant
    per file), else the first fixture's (MultiWii's LoadDefaults, angle mode)."""
    first = rows[0]
    if 'angle_mode' not in first:
        return dict(angle_mode=1, horizon_mode=0, rc_rate8=90, rc_expo8=65, thr_mid8=50,
                    thr_expo8=0, roll_pitch_rate=0, yaw_rate=0, dyn_thr_pid=0)
    values = {k: first[k] for k in SETTINGS}
    assert all(r[k] == v for r in rows for k, v in values.items()), 'settings change in the file'
    return values


def drive(rows):
    """Run the board's flight loop on the fixture's inputs; one dict of outputs per row.

    The fixtures' configuration: MultiWii's LoadDefaults PID table, MINTHROTTLE 1150,
    MAXTHROTTLE 1850, and the file's mode flags and ``conf`` bytes (:func:`settings`).
    """
    s = settings(rows)
    loop = FlightLoop(DEFAULT_PID, rc_rate8=s['rc_rate8'], rc_expo8=s['rc_expo8'],
                      thr_mid8=s['thr_mid8'], thr_expo8=s['thr_expo8'], minthrottle=1150,
                      maxthrottle=1850, roll_pitch_rate=s['roll_pitch_rate'],
                      yaw_rate=s['yaw_rate'], dyn_thr_pid=s['dyn_thr_pid'],
                      angle_mode=s['angle_mode'] == 1, horizon_mode=s['horizon_mode'] == 1)
    roll_pid, pitch_pid = loop.pids['roll'], loop.pids['pitch']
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
            'acc_gate': int(loop.imu.acc_used), 'heading_ovf': int(loop.imu.heading_wrapped),
            'horizon_prop': loop.horizon_prop, 'dyn_p8_roll': roll_pid.dyn_p8,
            'dyn_p8_pitch': pitch_pid.dyn_p8, 'dyn_d8_roll': roll_pid.dyn_d8,
            'dyn_d8_pitch': pitch_pid.dyn_d8})
    return out


def columns(rows):
    """The output columns a file holds."""
    return COLUMNS + (MODE_COLUMNS if 'horizon_prop' in rows[0] else ())


def compare(rows, outputs):
    """``{column: (cycles that match, first differing cycle or None)}``."""
    result = {}
    for col in columns(rows):
        bad = [r['cycle'] for r, o in zip(rows, outputs) if r[col] != o[col]]
        result[col] = (len(rows) - len(bad), bad[0] if bad else None)
    return result


@pytest.mark.parametrize('directory, regime',
                         [(d, r) for d, regimes in FIXTURES.items() for r in regimes],
                         ids=lambda v: v if isinstance(v, str) else v.name)
def test_every_column_of_every_cycle_matches_the_firmware(directory, regime):
    rows = load(directory, regime)
    assert len(rows) == 4000 and [r['cycle'] for r in rows] == list(range(4000))
    result = compare(rows, drive(rows))
    differing = {c: f'{len(rows) - n} cycles differ, first at cycle {first} (firmware '
                    f'{rows[first][c]})' for c, (n, first) in result.items() if first is not None}
    assert not differing, f'{regime}: ' + '; '.join(f'{c}: {d}' for c, d in differing.items())


def main(argv):
    directories = [Path(a) for a in argv[1:]] or list(FIXTURES)
    for directory in directories:
        regimes = sorted(p.name[:-len('.csv.gz')] for p in directory.glob('*.csv.gz'))
        if not regimes:
            print(f'{directory}: no MultiWii golden fixture here (no <regime>.csv.gz)',
                  file=sys.stderr)
            return 2
        for regime in regimes:
            rows = load(directory, regime)
            result = compare(rows, drive(rows))
            print(f'{directory.name}/{regime}: ' + ' '.join(
                f'{c} {n}' + ('' if first is None else f' (first {first})')
                for c, (n, first) in result.items()))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
