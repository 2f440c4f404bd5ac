"""MultiWii 2.4's BI mixer (``Output.cpp``, ``mixTable()``), in µs, ROS-free.

    motor_left  = throttle + roll          motor_right = throttle − roll
    servo_left  = middle_left  + dir_yaw_left·yaw  + dir_pitch_left·pitch
    servo_right = middle_right + dir_yaw_right·yaw + dir_pitch_right·pitch

Inputs are first clamped to their physical range (:data:`THROTTLE_RANGE`, ±``demand_limit``),
so that no arithmetic ever sees a value like 1e308 (which would cancel to 0 in the saturation
below); :attr:`MixResult.input_clamped` says when that happened. Servos are clamped to
[servo_min, servo_max]. Motors: when the higher motor exceeds
``max_throttle`` the excess is taken off both (MultiWii's rule, which keeps the roll difference,
i.e. attitude authority, at full throttle); when the lower one falls below ``min_throttle`` the
deficit is added to both as long as that does not push the higher one over the top (our addition,
the same idea at the bottom); then both are clamped to [min_throttle, max_throttle]. Armed with
the throttle stick below ``min_check`` (MultiWii's MINCHECK, 1100 µs), both motors idle at
``min_throttle`` with no PID authority (MultiWii's rule, ``idle_below_min_check``). Disarmed:
motors at ``min_command``, servos at their middle, or still mixed with ``mix_servos_disarmed``
(MultiWii, which keeps writing them).

:func:`mix_multiwii_int` is the firmware's ``mixTable()`` for BI: the same rules with MultiWii's
differences (no bottom lift, MINCHECK idle, servos mixed while disarmed) in its integer types
(``int16_t`` outputs, AVR's 16-bit sums that wrap), the kernel :func:`mix_multiwii_kernel`.

MultiWii's default direction bits give ``LEFT = mid + yaw + pitch``, ``RIGHT = mid + yaw − pitch``
(:data:`MULTIWII_DIRECTIONS`). On the ROS graph the PID outputs are torque demands in FLU: with the
servos mirror-mounted (PWM above centre tilts the left rotor forward and the right rotor backward)
a positive FLU yaw torque needs the left rotor back and the right one forward, so the FLU graph
uses the yaw bits reversed (:data:`FLU_DIRECTIONS`); MultiWii's yaw gyro is clockwise-positive,
which is the same reversal done on the sensor side.

The mix itself is the kernel :func:`mix_kernel` (:mod:`bicopter_common.jit`) on the limits packed
by :func:`mixer_params`; :func:`mix` is its Python face, and the whole-loop kernel calls it
directly.
"""

from dataclasses import dataclass, field

import numpy as np

from bicopter_common.board_units import MAXTHROTTLE, MIDRC, MINCHECK, MINCOMMAND, MINTHROTTLE
from bicopter_common.jit import kernel

MOTOR_NAMES = ('motor_left', 'motor_right', 'servo_left', 'servo_right')

#: (pitch_left, pitch_right, yaw_left, yaw_right) direction factors.
MULTIWII_DIRECTIONS = (1, -1, 1, 1)
FLU_DIRECTIONS = (1, -1, -1, -1)

#: Physical range of a throttle input (µs): an RC pulse, MultiWii's rcData interval [1000, 2000].
THROTTLE_RANGE = (1000.0, 2000.0)
#: Largest PID output the mixer takes (µs): the PIDs' own output clamp goes up to this.
DEMAND_LIMIT = 1000.0


@dataclass
class MixerConfig:
    """Limits, centres, trims and directions of the BI mixer (µs; directions ±1)."""

    min_throttle: float = float(MINTHROTTLE)
    max_throttle: float = float(MAXTHROTTLE)
    min_command: float = float(MINCOMMAND)
    servo_min: float = 1020.0
    servo_max: float = 2000.0
    servo_middle_left: float = float(MIDRC)
    servo_middle_right: float = float(MIDRC)
    directions: tuple = field(default=FLU_DIRECTIONS)
    keep_authority_low: bool = True
    min_check: float = float(MINCHECK)
    idle_below_min_check: bool = True
    mix_servos_disarmed: bool = False
    demand_limit: float = DEMAND_LIMIT

    def check(self):
        """A reason these limits are inconsistent, or None."""
        if not self.min_command <= self.min_throttle < self.max_throttle:
            return 'need min_command ≤ min_throttle < max_throttle'
        if not self.servo_min < self.servo_max:
            return 'need servo_min < servo_max'
        for name in ('servo_middle_left', 'servo_middle_right'):
            if not self.servo_min <= getattr(self, name) <= self.servo_max:
                return f'{name} must lie within [servo_min, servo_max]'
        if any(d not in (-1, 1) for d in self.directions):
            return 'directions must be +1 or -1'
        return None


@dataclass
class MixResult:
    """Outputs (µs) in :data:`MOTOR_NAMES` order and whether anything was clipped."""

    motor_left: float
    motor_right: float
    servo_left: float
    servo_right: float
    motor_saturated: bool = False
    servo_saturated: bool = False
    input_clamped: bool = False

    def as_tuple(self):
        return (self.motor_left, self.motor_right, self.servo_left, self.servo_right)


# the limits array of mix_kernel
(X_MIN_THROTTLE, X_MAX_THROTTLE, X_MIN_COMMAND, X_SERVO_MIN, X_SERVO_MAX, X_MIDDLE_LEFT,
 X_MIDDLE_RIGHT, X_PITCH_LEFT, X_PITCH_RIGHT, X_YAW_LEFT, X_YAW_RIGHT, X_KEEP_AUTHORITY_LOW,
 X_MIN_CHECK, X_IDLE_BELOW_MIN_CHECK, X_MIX_SERVOS_DISARMED, X_DEMAND_LIMIT) = range(16)
NX = 16


def mixer_params(config):
    """The limits array (NX,) of a :class:`MixerConfig`."""
    c = config
    pl, pr, yl, yr = c.directions
    return np.array([c.min_throttle, c.max_throttle, c.min_command, c.servo_min, c.servo_max,
                     c.servo_middle_left, c.servo_middle_right, pl, pr, yl, yr,
                     float(c.keep_authority_low), c.min_check, float(c.idle_below_min_check),
                     float(c.mix_servos_disarmed), c.demand_limit], dtype=float)


@kernel
def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


@kernel
def _changed(a, b):
    """``a`` and ``b`` differ (a NaN clamped stays itself: unchanged, as Python compares the
    very same object)."""
    return a != b and (a == a or b == b)


@kernel
def mix_kernel(c, throttle, roll, pitch, yaw, armed, has_stick, stick_throttle):
    """The BI mix on the limits ``c`` (:func:`mixer_params`): (motor_left, motor_right,
    servo_left, servo_right µs, motor_saturated, servo_saturated, input_clamped)."""
    lim = c[X_DEMAND_LIMIT]
    t = _clamp(throttle, THROTTLE_RANGE[0], THROTTLE_RANGE[1])
    r = _clamp(roll, -lim, lim)
    p = _clamp(pitch, -lim, lim)
    y = _clamp(yaw, -lim, lim)
    clamped = (_changed(throttle, t) or _changed(roll, r) or _changed(pitch, p)
               or _changed(yaw, y))
    if not armed and c[X_MIX_SERVOS_DISARMED] == 0.0:
        return (c[X_MIN_COMMAND], c[X_MIN_COMMAND], c[X_MIDDLE_LEFT], c[X_MIDDLE_RIGHT], False,
                False, clamped)
    lo_s, hi_s = c[X_SERVO_MIN], c[X_SERVO_MAX]
    sl = c[X_MIDDLE_LEFT] + c[X_YAW_LEFT] * y + c[X_PITCH_LEFT] * p
    sr = c[X_MIDDLE_RIGHT] + c[X_YAW_RIGHT] * y + c[X_PITCH_RIGHT] * p
    servo_sat = not (lo_s <= sl <= hi_s and lo_s <= sr <= hi_s)
    sl = _clamp(sl, lo_s, hi_s)
    sr = _clamp(sr, lo_s, hi_s)
    if not armed:
        return c[X_MIN_COMMAND], c[X_MIN_COMMAND], sl, sr, False, servo_sat, clamped

    lo_m, hi_m = c[X_MIN_THROTTLE], c[X_MAX_THROTTLE]
    ml = t + r
    mr = t - r
    motor_sat = False
    hi = max(ml, mr)
    if hi > hi_m:
        ml -= hi - hi_m
        mr -= hi - hi_m
        motor_sat = True
    lo = min(ml, mr)
    if c[X_KEEP_AUTHORITY_LOW] != 0.0 and lo < lo_m:
        lift = min(lo_m - lo, max(0.0, hi_m - max(ml, mr)))
        ml += lift
        mr += lift
        motor_sat = True
    if not (lo_m <= ml <= hi_m and lo_m <= mr <= hi_m):
        motor_sat = True
    ml = _clamp(ml, lo_m, hi_m)
    mr = _clamp(mr, lo_m, hi_m)
    stick = stick_throttle if has_stick else t
    if c[X_IDLE_BELOW_MIN_CHECK] != 0.0 and stick < c[X_MIN_CHECK]:
        ml = mr = lo_m
    return ml, mr, sl, sr, motor_sat, servo_sat, clamped


def mix(config, throttle, roll, pitch, yaw, armed=True, stick_throttle=None):
    """The BI mix of one sample: throttle µs, PID outputs µs → :class:`MixResult`.

    ``stick_throttle`` (µs) is what the MINCHECK rule looks at: the throttle stick, where
    ``throttle`` has been through a throttle curve (the firmware's ``rcData`` against its
    ``rcCommand``); None: ``throttle`` itself.
    """
    return MixResult(*mix_kernel(mixer_params(config), float(throttle), float(roll),
                                 float(pitch), float(yaw), bool(armed),
                                 stick_throttle is not None,
                                 0.0 if stick_throttle is None else float(stick_throttle)))


@kernel
def _int16(v):
    """Two's-complement wrap to int16: the firmware's ``int16_t`` and AVR's 16-bit ``int``."""
    return ((v + 0x8000) & 0xFFFF) - 0x8000


@kernel
def mix_multiwii_kernel(throttle, roll, pitch, yaw, armed, stick_throttle, pitch_left,
                        pitch_right, yaw_left, yaw_right, min_throttle, max_throttle, min_command,
                        servo_min, servo_max, servo_middle, min_check):
    """Output.cpp's ``mixTable()`` for BI in the firmware's integer types: (motor_left,
    motor_right, servo_left, servo_right) µs.

    ``motor[]``, ``servo[]`` and ``axisPID[]`` are ``int16_t`` and every sum is AVR's 16-bit
    ``int``: inputs wrap to int16, ``throttle ± roll``, the top rule's ``motor − (maxMotor −
    MAXTHROTTLE)`` and ``middle + yaw + pitch`` wrap before their constrain (the firmware's own
    results: e.g. throttle 1500 with roll −31252 gives the left motor 4882 before the constrain,
    so 1850, not 1150)."""
    t = _int16(throttle)
    r = _int16(roll)
    p = _int16(pitch)
    y = _int16(yaw)
    sl = _int16(servo_middle + yaw_left * y + pitch_left * p)
    sr = _int16(servo_middle + yaw_right * y + pitch_right * p)
    sl = servo_min if sl < servo_min else servo_max if sl > servo_max else sl
    sr = servo_min if sr < servo_min else servo_max if sr > servo_max else sr
    ml = _int16(t + r)
    mr = _int16(t - r)
    top = ml if ml > mr else mr
    if top > max_throttle:
        excess = _int16(top - max_throttle)
        ml = _int16(ml - excess)
        mr = _int16(mr - excess)
    ml = min_throttle if ml < min_throttle else max_throttle if ml > max_throttle else ml
    mr = min_throttle if mr < min_throttle else max_throttle if mr > max_throttle else mr
    if stick_throttle < min_check:
        ml = mr = min_throttle
    if not armed:
        ml = mr = min_command
    return ml, mr, sl, sr


def mix_multiwii_int(throttle, roll, pitch, yaw, armed=True, directions=MULTIWII_DIRECTIONS,
                     min_throttle=MINTHROTTLE, max_throttle=MAXTHROTTLE, min_command=MINCOMMAND,
                     servo_min=1020, servo_max=2000, servo_middle=MIDRC, stick_throttle=None,
                     min_check=MINCHECK):
    """The firmware's ``mixTable()`` for BI exactly (integers) for the virtual board
    (:func:`mix_multiwii_kernel`).

    ``throttle`` is ``rcCommand[THROTTLE]`` (after the throttle curve), ``stick_throttle``
    ``rcData[THROTTLE]`` (the stick, for MINCHECK; None: ``throttle``). Output.cpp: motors
    constrained to [min_throttle, max_throttle] after the top rule, then ``min_throttle`` while
    the stick is below ``min_check``, then ``min_command`` while disarmed; servos mixed and
    constrained, armed or not. Returns (motor_left, motor_right, servo_left, servo_right) ints.
    """
    pl, pr, yl, yr = (int(d) for d in directions)
    stick = throttle if stick_throttle is None else stick_throttle
    return mix_multiwii_kernel(int(throttle), int(roll), int(pitch), int(yaw), bool(armed),
                               int(stick), pl, pr, yl, yr, int(min_throttle), int(max_throttle),
                               int(min_command), int(servo_min), int(servo_max),
                               int(servo_middle), int(min_check))


def load_kernels():
    """One mix of a throwaway configuration and one altitude-hold step: their compiled kernels
    load now (from the JIT cache, or compile on a first run), not on a first sample."""
    from .altitude import AltitudeHold
    config = MixerConfig()
    mix(config, config.min_command, 0.0, 0.0, 0.0, False)
    AltitudeHold().update(1.0, 0.0, 0.0, 0.0, 0.01)
