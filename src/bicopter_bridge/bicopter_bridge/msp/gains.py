"""Board PID gains: integer P8/I8/D8 ↔ the GUI's decimal units, with reasons for refusals.

MultiWii's GUI shows P8/10, I8/1000 and D8 (so the paper's roll 3.3 / 0.030 / 23 is 33 / 30 / 23);
Betaflight's configurator shows the integers themselves. Values that fall between two board
steps are refused rather than rounded, so what a user sets is what the board runs.
"""

from .messages import BETAFLIGHT, MULTIWII, PID_AXES

TERMS = ('kp', 'ki', 'kd')

#: Board integer per GUI unit, per term.
SCALE = {MULTIWII: {'kp': 10, 'ki': 1000, 'kd': 1},
         BETAFLIGHT: {'kp': 1, 'ki': 1, 'kd': 1}}

#: Axes the bridge exposes as ``<axis>.kp`` … parameters.
AXES = ('roll', 'pitch', 'yaw', 'level')


def to_board(value, term, dialect):
    """``(integer, None)`` for a GUI-unit gain, or ``(None, reason)`` if the board cannot hold
    it."""
    scale = SCALE[dialect][term]
    x = float(value) * scale
    n = round(x)
    if abs(x - n) > 1e-6 * max(1.0, abs(x)):
        return None, (f'{value} is not a step of the board ({term} steps of {1 / scale:g}; '
                      f'nearest {n / scale:g})')
    if not 0 <= n <= 255:
        return None, f'{value} is outside the board range 0..{255 / scale:g}'
    return int(n), None


def from_board(n, term, dialect):
    """GUI-unit value of a board integer gain."""
    return n / SCALE[dialect][term]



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
    """The PID table ``pid`` (:class:`~.messages.Pid`) with the gains of ``values`` put in, or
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
