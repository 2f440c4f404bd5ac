"""The bridge's gain parameters ``roll.kp`` … ``level.kd`` ↔ a board's PID table.

The conversion of one gain between the GUI's units and the board's integer, with its reasons
for refusal, is :func:`bicopter_common.board_units.gain_to_board` (the same one ``pid_roll``
uses); this module applies it to the bridge's parameter names and MSP's PID rows.
"""

from bicopter_common.board_units import (TERMS, gain_from_board as from_board,
                                         gain_to_board as to_board)

from .payloads import PID_AXES

#: Axes the bridge exposes as ``<axis>.kp`` … parameters.
AXES = ('roll', 'pitch', 'yaw', 'level')


def names():
    """The gain parameter names, ``roll.kp`` … ``level.kd``."""
    return [f'{a}.{t}' for a in AXES for t in TERMS]


def reasons(values, dialect):
    """Why some of ``values`` (``{'roll.kp': 3.3, …}``) cannot be held by the board, or None."""
    for axis in AXES:
        if axis not in PID_AXES[dialect]:
            continue
        for term in TERMS:
            name = f'{axis}.{term}'
            if name in values:
                _, reason = to_board(values[name], term, dialect)
                if reason:
                    return f'{name}: {reason}'
    return None


def table_with(pid, values, dialect):
    """The PID table ``pid`` (:class:`~.payloads.Pid`) with the gains of ``values`` put in, or
    ``(None, reason)``; rows the parameters do not cover are kept as read."""
    for axis in AXES:
        if axis not in PID_AXES[dialect]:
            continue
        row = []
        for term in TERMS:
            name = f'{axis}.{term}'
            n, reason = to_board(values[name], term, dialect)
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
