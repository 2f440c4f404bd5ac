"""ESC + motor and tilt-servo models, and the sanitising of actuator commands.

Inputs are PWM pulse widths in µs, as the board drives them. Channel order everywhere:
``(motor_left, motor_right, servo_left, servo_right)``.
"""

import math

CHANNELS = ('motor_left', 'motor_right', 'servo_left', 'servo_right')


class InputCounts:
    """How many command values were bad, per kind: ``nonfinite`` (NaN/inf, last good value held),
    ``clamped`` (outside the accepted pulse range)."""

    __slots__ = ('nonfinite', 'clamped')

    def __init__(self):
        self.nonfinite = 0
        self.clamped = 0

    def as_dict(self):
        return {'nonfinite': self.nonfinite, 'clamped': self.clamped}


def sanitize(pwm, held, params, counts):
    """The command the hardware would act on, as a 4-tuple of µs.

    A NaN, infinite or non-numeric value keeps the channel's previous pulse ``held[i]`` (an ESC or
    servo keeps its last valid pulse); a value outside the ESC range ``[esc_pwm_min,
    esc_pwm_max]`` or the servo range ``[servo_pwm_min, servo_pwm_max]`` is clamped to it. Each bad
    value increments ``counts``.
    """
    lo_m, hi_m = params.esc_pwm_min, params.esc_pwm_max
    lo_s, hi_s = params.servo_pwm_min, params.servo_pwm_max
    out = []
    for i in range(4):
        try:
            v = float(pwm[i])
        except (TypeError, ValueError, IndexError):
            v = math.nan
        if not math.isfinite(v):
            counts.nonfinite += 1
            out.append(held[i])
            continue
        lo, hi = (lo_m, hi_m) if i < 2 else (lo_s, hi_s)
        if v < lo or v > hi:
            counts.clamped += 1
            v = lo if v < lo else hi
        out.append(v)
    return tuple(out)


def rotor_speed_target(params, pwm):
    """Steady-state rotor speed (rad/s) of an ESC pulse (µs), linear from min to max pulse."""
    frac = (pwm - params.esc_pwm_min) / (params.esc_pwm_max - params.esc_pwm_min)
    frac = 0.0 if frac < 0 else (1.0 if frac > 1 else frac)
    return frac * params.max_rotor_speed


def motor_step(omega, target, dt, tau):
    """Rotor speed after ``dt`` of first-order lag (time constant ``tau``) toward ``target``."""
    return target + (omega - target) * math.exp(-dt / tau)


def servo_target(params, pwm, direction):
    """Commanded tilt (rad) of a servo pulse (µs): direction·(pwm − centre)/(µs per rad), within
    the mechanical range."""
    g = direction * (pwm - params.servo_center_us) / params.servo_us_per_rad
    r = params.servo_range
    return r if g > r else (-r if g < -r else g)


def servo_step(angle, target, dt, params):
    """Tilt (rad) after ``dt``: first-order lag toward ``target``, rate-limited, dead band.

    The servo stands still while the error is within half the dead band (``servo_deadband_us``
    converted to rad) — the MG90S's ~5 µs.
    """
    err = target - angle
    half_band = 0.5 * params.servo_deadband_us / params.servo_us_per_rad
    if -half_band <= err <= half_band:
        return angle
    move = err * (1.0 - math.exp(-dt / params.servo_time_constant))
    limit = params.servo_rate_max * dt
    if move > limit:
        move = limit
    elif move < -limit:
        move = -limit
    return angle + move
