"""The bridge's gain parameters ``roll.kp`` … ``level.kd`` ↔ a board's PID table.

The conversion of one gain between the GUI's units and the board's integer, with its reasons
for refusal, is :func:`bicopter_common.board_units.gain_to_board` (the same one ``pid_roll``
uses); this module applies it to the bridge's parameter names and MSP's PID rows, and holds each
dialect's own limits (:data:`LIMITS`): a board holds any u8, but its own tools stop short of 255,
and a write beyond them is refused with the limit named.
"""

from bicopter_common.board_units import (TERMS, gain_from_board as from_board,
                                         gain_to_board as to_board)

from .payloads import BETAFLIGHT, MULTIWII, PID_AXES

#: Axes the bridge exposes as ``<axis>.kp`` … parameters.
AXES = ('roll', 'pitch', 'yaw', 'level')

_MULTIWII_CONF = {'kp': (0, 200, 'MultiWiiConf: its P box stops at 20.0'),
                  'ki': (0, 250, 'MultiWiiConf: its I box stops at 0.250'),
                  'kd': (0, 100, 'MultiWiiConf: its D box stops at 100')}
#: ``{dialect: {axis: {term: (lowest, highest board integer, where the limit comes from)}}}``.
#: MultiWii: its configurator's (MultiWiiConf 2.4) boxes, the same for the four rows. Betaflight:
#: its settings' bounds (``src/main/cli/settings.c``): ``p/i/d_roll``, ``_pitch``, ``_yaw``
#: 0–250 (``PID_GAIN_MAX``), the level row ``angle_p_gain`` 0–200, ``horizon_level_strength``
#: 0–100 and ``horizon_limit_sticks`` 10–200; its MSP_SET_PID stores any byte without them.
LIMITS = {
    MULTIWII: {axis: dict(_MULTIWII_CONF) for axis in AXES},
    BETAFLIGHT: {
        **{axis: {t: (0, 250, f'Betaflight\'s {t[1]}_{axis}, PID_GAIN_MAX') for t in TERMS}
           for axis in ('roll', 'pitch', 'yaw')},
        'level': {'kp': (0, 200, 'Betaflight\'s angle_p_gain'),
                  'ki': (0, 100, 'Betaflight\'s horizon_level_strength'),
                  'kd': (10, 200, 'Betaflight\'s horizon_limit_sticks')},
    },
}


def names():
    """The gain parameter names, ``roll.kp`` … ``level.kd``."""
    return [f'{a}.{t}' for a in AXES for t in TERMS]


def board_value(value, axis, term, dialect, held=None):
    """``(integer, None)`` for a GUI-unit gain of ``axis``, or ``(None, reason)``: not a board
    step, or (unless the board already holds it, ``held``) outside the dialect's limits, the
    limit and where it comes from named."""
    n, reason = to_board(value, term, dialect)
    if reason:
        return None, reason
    lo, hi, source = LIMITS[dialect][axis][term]
    if n != held and not lo <= n <= hi:
        bound = 'above' if n > hi else 'below'
        return None, (f'{value:g} is {bound} the limit: {from_board(lo, term, dialect):g}…'
                      f'{from_board(hi, term, dialect):g} ({source})')
    return n, None


def reasons(values, dialect):
    """Why some of ``values`` (``{'roll.kp': 3.3, …}``) cannot be written to the board, or
    None."""
    for axis in AXES:
        if axis not in PID_AXES[dialect]:
            continue
        for term in TERMS:
            name = f'{axis}.{term}'
            if name in values:
                _, reason = board_value(values[name], axis, term, dialect)
                if reason:
                    return f'{name}: {reason}'
    return None


def table_with(pid, values, dialect):
    """The PID table ``pid`` (:class:`~.payloads.Pid`) with the gains of ``values`` put in, or
    ``(None, reason)``; rows the parameters do not cover are kept as read, and a gain equal to
    what the board holds passes whatever the limits."""
    for axis in AXES:
        if axis not in PID_AXES[dialect]:
            continue
        row = []
        for term, held in zip(TERMS, pid.axis(axis, dialect)):
            name = f'{axis}.{term}'
            n, reason = board_value(values[name], axis, term, dialect, held)
            if reason:
                return None, f'{name}: {reason}'
            row.append(n)
        pid = pid.with_axis(axis, row, dialect)
    return pid, None


def values_of(pid, dialect):
    """``{'roll.kp': …}`` in GUI units of the board's PID table ``pid``."""
    out = {}
    for axis in AXES:
        if axis in PID_AXES[dialect]:
            for term, n in zip(TERMS, pid.axis(axis, dialect)):
                out[f'{axis}.{term}'] = from_board(n, term, dialect)
    return out
