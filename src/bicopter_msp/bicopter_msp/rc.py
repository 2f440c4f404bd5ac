"""RC frames for SET_RAW_RC: setpoints → channel pulses, stick commands for arming.

Angle mode on MultiWii: the roll/pitch target is 2·stick in 0.1° (stick = pulse − 1500 after the
board's RC rate and expo, clamped to ±500, i.e. ±50°), so with RC rate 1.0 and expo 0 one µs is
0.2°. ``deg_per_us`` carries that factor. Throttle is the pulse itself. Yaw on MultiWii is a rate
command; the bridge holds the yaw stick centred (heading is the pilot's).

Channel order on the wire: MultiWii takes roll, pitch, yaw, throttle, aux1–4; Betaflight maps
SET_RAW_RC through its rcmap (default ``AETR1234``: roll, pitch, throttle, yaw, aux…).
"""

import math

from .payloads import BETAFLIGHT, MULTIWII

from bicopter_common.board_units import MAXCHECK, MIDRC as MID, MINCHECK  # noqa: F401

MIN_PULSE = 1000
MAX_PULSE = 2000

#: Logical channels: roll, pitch, yaw, throttle, aux1..aux4 (``R``, ``P``, ``Y``, ``T``, 1-4).
LOGICAL = ('roll', 'pitch', 'yaw', 'throttle', 'aux1', 'aux2', 'aux3', 'aux4')
DEFAULT_ORDER = {MULTIWII: 'AERT1234', BETAFLIGHT: 'AETR1234'}
_LETTER = {'A': 'roll', 'E': 'pitch', 'R': 'yaw', 'T': 'throttle',
           '1': 'aux1', '2': 'aux2', '3': 'aux3', '4': 'aux4'}


def check_order(order):
    """Reason an rcmap string is unusable, or None (8 distinct letters of ``AERT1234``)."""
    if len(order) != 8 or sorted(order) != sorted('AERT1234'):
        return f'channel order {order!r} must be a permutation of AERT1234'
    return None


def clamp_pulse(us):
    return int(min(MAX_PULSE, max(MIN_PULSE, round(us))))


class RcMapper:
    """Builds SET_RAW_RC channel tuples.

    ``deg_per_us``: board angle target per µs of stick (0.2 on MultiWii with RC rate 1.0, expo 0).
    ``order``: rcmap string, ``''`` for the dialect's default.
    """

    def __init__(self, dialect=MULTIWII, deg_per_us=0.2, order=''):
        self.dialect = dialect
        self.deg_per_us = float(deg_per_us)
        self.order = order or DEFAULT_ORDER[dialect]
        reason = check_order(self.order)
        if reason:
            raise ValueError(reason)

    def wire(self, logical):
        """Logical ``{name: µs}`` → the 8 pulses in wire order."""
        return tuple(clamp_pulse(logical[_LETTER[c]]) for c in self.order)

    def setpoint(self, roll, pitch, throttle, aux=(1000, 1000, 1000, 1000)):
        """Attitude setpoint (rad, FLU = board signs) and throttle (µs) → wire pulses."""
        k = 1.0 / (self.deg_per_us * math.pi / 180.0)
        logical = {'roll': MID + roll * k, 'pitch': MID + pitch * k, 'yaw': MID,
                   'throttle': throttle}
        logical.update(zip(LOGICAL[4:], aux))
        return self.wire(logical)

    def sticks(self, yaw, throttle=MIN_PULSE, aux=(1000, 1000, 1000, 1000)):
        """Roll/pitch centred, given yaw and throttle (for MultiWii's stick arming)."""
        logical = {'roll': MID, 'pitch': MID, 'yaw': yaw, 'throttle': throttle}
        logical.update(zip(LOGICAL[4:], aux))
        return self.wire(logical)

    def arm_sticks(self):
        """MultiWii stick arming: throttle low, yaw right, held ~0.5 s."""
        return self.sticks(MAX_PULSE)

    def disarm_sticks(self):
        """MultiWii stick disarming: throttle low, yaw left."""
        return self.sticks(MIN_PULSE)
