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

:func:`mix_multiwii_int` is the firmware's ``mixTable()`` for BI: the same function with
MultiWii's rules (no bottom lift, MINCHECK idle, servos mixed while disarmed) on integers.

MultiWii's default direction bits give ``LEFT = mid + yaw + pitch``, ``RIGHT = mid + yaw − pitch``
(:data:`MULTIWII_DIRECTIONS`). On the ROS graph the PID outputs are torque demands in FLU: with the
servos mirror-mounted (PWM above centre tilts the left rotor forward and the right rotor backward)
a positive FLU yaw torque needs the left rotor back and the right one forward, so the FLU graph
uses the yaw bits reversed (:data:`FLU_DIRECTIONS`); MultiWii's yaw gyro is clockwise-positive,
which is the same reversal done on the sensor side.
"""

from dataclasses import dataclass, field

from bicopter_common.board_units import MAXTHROTTLE, MIDRC, MINCHECK, MINCOMMAND, MINTHROTTLE

MOTOR_NAMES = ('motor_left', 'motor_right', 'servo_left', 'servo_right')

#: (pitch_left, pitch_right, yaw_left, yaw_right) direction factors.
MULTIWII_DIRECTIONS = (1, -1, 1, 1)
FLU_DIRECTIONS = (1, -1, -1, -1)

#: Physical range of a throttle input (µs): an RC pulse, MultiWii's rcData interval [1000, 2000].
THROTTLE_RANGE = (1000.0, 2000.0)
#: Largest PID output the mixer takes (µs): the PIDs' own output clamp goes up to this.
DEMAND_LIMIT = 1000.0
#: The firmware's ``axisPID`` are int16: :func:`mix_multiwii_int` takes what they can hold.
INT16_LIMIT = 32767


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


def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


def mix(config, throttle, roll, pitch, yaw, armed=True, stick_throttle=None):
    """The BI mix of one sample: throttle µs, PID outputs µs → :class:`MixResult`.

    ``stick_throttle`` (µs) is what the MINCHECK rule looks at: the throttle stick, where
    ``throttle`` has been through a throttle curve (the firmware's ``rcData`` against its
    ``rcCommand``); None: ``throttle`` itself.
    """
    c = config
    inputs = (throttle, roll, pitch, yaw)
    throttle = _clamp(throttle, *THROTTLE_RANGE)
    roll, pitch, yaw = (_clamp(v, -c.demand_limit, c.demand_limit) for v in (roll, pitch, yaw))
    clamped = inputs != (throttle, roll, pitch, yaw)
    if not armed and not c.mix_servos_disarmed:
        return MixResult(c.min_command, c.min_command, c.servo_middle_left, c.servo_middle_right,
                         input_clamped=clamped)
    pl, pr, yl, yr = c.directions
    sl = c.servo_middle_left + yl * yaw + pl * pitch
    sr = c.servo_middle_right + yr * yaw + pr * pitch
    servo_sat = not (c.servo_min <= sl <= c.servo_max and c.servo_min <= sr <= c.servo_max)
    sl = _clamp(sl, c.servo_min, c.servo_max)
    sr = _clamp(sr, c.servo_min, c.servo_max)
    if not armed:
        return MixResult(c.min_command, c.min_command, sl, sr, False, servo_sat, clamped)

    ml = throttle + roll
    mr = throttle - roll
    motor_sat = False
    hi = max(ml, mr)
    if hi > c.max_throttle:
        ml -= hi - c.max_throttle
        mr -= hi - c.max_throttle
        motor_sat = True
    lo = min(ml, mr)
    if c.keep_authority_low and lo < c.min_throttle:
        lift = min(c.min_throttle - lo, max(0.0, c.max_throttle - max(ml, mr)))
        ml += lift
        mr += lift
        motor_sat = True
    if not (c.min_throttle <= ml <= c.max_throttle and c.min_throttle <= mr <= c.max_throttle):
        motor_sat = True
    ml = _clamp(ml, c.min_throttle, c.max_throttle)
    mr = _clamp(mr, c.min_throttle, c.max_throttle)
    stick = throttle if stick_throttle is None else stick_throttle
    if c.idle_below_min_check and stick < c.min_check:
        ml = mr = c.min_throttle
    return MixResult(ml, mr, sl, sr, motor_sat, servo_sat, clamped)


def mix_multiwii_int(throttle, roll, pitch, yaw, armed=True, directions=MULTIWII_DIRECTIONS,
                     min_throttle=MINTHROTTLE, max_throttle=MAXTHROTTLE, min_command=MINCOMMAND,
                     servo_min=1020, servo_max=2000, servo_middle=MIDRC, stick_throttle=None,
                     min_check=MINCHECK):
    """The firmware's ``mixTable()`` for BI exactly (integers) for the virtual board.

    ``throttle`` is ``rcCommand[THROTTLE]`` (after the throttle curve), ``stick_throttle``
    ``rcData[THROTTLE]`` (the stick, for MINCHECK; None: ``throttle``). Output.cpp: motors
    constrained to [min_throttle, max_throttle] after the top rule, then ``min_throttle`` while
    the stick is below ``min_check``, then ``min_command`` while disarmed; servos mixed and
    constrained, armed or not. Returns (motor_left, motor_right, servo_left, servo_right) ints.
    """
    cfg = MixerConfig(min_throttle, max_throttle, min_command, servo_min, servo_max,
                      servo_middle, servo_middle, tuple(directions), keep_authority_low=False,
                      min_check=min_check, idle_below_min_check=True, mix_servos_disarmed=True,
                      demand_limit=INT16_LIMIT)
    r = mix(cfg, int(throttle), int(roll), int(pitch), int(yaw), armed,
            None if stick_throttle is None else int(stick_throttle))
    return tuple(int(v) for v in r.as_tuple())
