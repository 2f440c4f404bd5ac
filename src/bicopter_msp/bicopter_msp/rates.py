"""The bridge's rate parameters ``rates.rc_rate`` … ``rates.thr_expo`` ↔ MultiWii's RC_TUNING.

MultiWii 2.4 keeps seven bytes in hundredths (``conf.rcRate8`` … ``conf.thrExpo8``,
:class:`~.payloads.RcTuning`); its configurator (MultiWiiConf) shows them /100 and sets them
within :data:`RANGES`, and so does the bridge: a value between two steps or outside its range is
refused with the range in the reason, never rounded or clamped. Beyond those ranges the
firmware's integers misbehave (docs/control.md "Integer edges"): ``rcExpo8`` above 109 turns the
stick curve's second point negative, ``thrExpo8`` above 100 makes the throttle curve fall and
wrap, ``dynThrPID`` above 128 wraps TPA's ``uint8_t``, and ``thrMid8`` 0 divides by zero.
"""

from .payloads import RcTuning

#: Parameter name (after ``rates.``) → (RC_TUNING field, lowest, highest GUI value, why).
RANGES = {
    'rc_rate': ('rc_rate8', 0.0, 2.5, 'MultiWiiConf\'s RC RATE'),
    'rc_expo': ('rc_expo8', 0.0, 1.0, 'MultiWiiConf\'s RC EXPO; above 1.09 the stick curve '
                'turns negative'),
    'roll_pitch_rate': ('roll_pitch_rate', 0.0, 1.0, 'MultiWiiConf\'s ROLL/PITCH RATE'),
    'yaw_rate': ('yaw_rate', 0.0, 1.0, 'MultiWiiConf\'s YAW RATE'),
    'dyn_thr_pid': ('dyn_thr_pid', 0.0, 1.0, 'MultiWiiConf\'s THROTTLE PID ATTENUATION; above '
                    '1.28 the firmware\'s uint8 wraps'),
    'thr_mid': ('thr_mid8', 0.01, 1.0, 'MultiWiiConf\'s THROTTLE MID; 0 divides by zero in the '
                'firmware\'s throttle curve'),
    'thr_expo': ('thr_expo8', 0.0, 1.0, 'MultiWiiConf\'s THROTTLE EXPO; above 1.00 the throttle '
                 'curve falls and wraps'),
}
#: MultiWii 2.4's LoadDefaults, in GUI units.
DEFAULTS = {'rc_rate': 0.9, 'rc_expo': 0.65, 'roll_pitch_rate': 0.0, 'yaw_rate': 0.0,
            'dyn_thr_pid': 0.0, 'thr_mid': 0.5, 'thr_expo': 0.0}
PREFIX = 'rates.'
#: A GUI value is a step when value × 100 is within this of an integer.
TOLERANCE = 1e-6


def names():
    """The rate parameter names, ``rates.rc_rate`` … ``rates.thr_expo``."""
    return [PREFIX + n for n in RANGES]


def to_board(name, value, held=None):
    """``(byte, None)`` for the GUI value of ``name`` (without the prefix), or ``(None,
    reason)`` naming the range; a value the board already holds (``held``) passes whatever the
    range."""
    _, lo, hi, why = RANGES[name]
    x = float(value) * 100.0
    n = round(x)
    if abs(x - n) > TOLERANCE * max(1.0, abs(x)):
        return None, f'{value} is not a step of the board (steps of 0.01; nearest {n / 100:g})'
    if n != held and not round(lo * 100) <= n <= round(hi * 100):
        return None, f'{value:g} is outside {lo:g}…{hi:g} ({why})'
    return int(n), None


def reasons(values):
    """Why some of ``values`` (``{'rates.rc_rate': 0.9, …}``) cannot be written, or None."""
    for name in RANGES:
        if PREFIX + name in values:
            _, reason = to_board(name, values[PREFIX + name])
            if reason:
                return f'{PREFIX}{name}: {reason}'
    return None


def tuning_with(held, values):
    """The :class:`~.payloads.RcTuning` holding ``values`` (all seven), or ``(None, reason)``;
    ``held`` is the board's, whose values pass as they are."""
    fields = {}
    for name, (field, *_) in RANGES.items():
        n, reason = to_board(name, values[PREFIX + name], getattr(held, field))
        if reason:
            return None, f'{PREFIX}{name}: {reason}'
        fields[field] = n
    return RcTuning(**fields), None


def values_of(tuning):
    """``{'rates.rc_rate': …}`` in GUI units of a board's :class:`~.payloads.RcTuning`."""
    return {PREFIX + name: getattr(tuning, field) / 100.0
            for name, (field, *_) in RANGES.items()}
