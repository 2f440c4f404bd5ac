"""ESC + motor and tilt-servo models, and the sanitising of actuator commands.

Inputs are PWM pulse widths in µs, as the board drives them. Channel order everywhere:
``(motor_left, motor_right, servo_left, servo_right)``. The model functions are kernels
(:mod:`.jit`) on scalars, compiled into the plant and callable from Python.
"""

import math

from bicopter_common.jit import kernel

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

    def add(self, nonfinite, clamped):
        self.nonfinite += int(nonfinite)
        self.clamped += int(clamped)


def as_floats(pwm):
    """A command as four floats: a missing, non-numeric or None value becomes NaN."""
    out = []
    for i in range(4):
        try:
            out.append(float(pwm[i]))
        except (TypeError, ValueError, IndexError):
            out.append(math.nan)
    return out


@kernel
def sanitize_channel(v, held, lo, hi):
    """(pulse the hardware acts on, nonfinite 0/1, clamped 0/1) of one channel's value ``v``.

    NaN or infinite keeps the previous pulse ``held`` (an ESC or servo keeps its last valid
    pulse); outside [lo, hi] is clamped to it.
    """
    if not math.isfinite(v):
        return held, 1, 0
    if v < lo or v > hi:
        return (lo if v < lo else hi), 0, 1
    return v, 0, 0


def sanitize(pwm, held, params, counts):
    """The command the hardware would act on, as a 4-tuple of µs.

    A NaN, infinite or non-numeric value keeps the channel's previous pulse ``held[i]``; a value
    outside the ESC range ``[esc_pwm_min, esc_pwm_max]`` or the servo range ``[servo_pwm_min,
    servo_pwm_max]`` is clamped to it. Each bad value increments ``counts``.
    """
    v = as_floats(pwm)
    out = []
    for i in range(4):
        lo, hi = ((params.esc_pwm_min, params.esc_pwm_max) if i < 2
                  else (params.servo_pwm_min, params.servo_pwm_max))
        x, bad, clamped = sanitize_channel(v[i], float(held[i]), float(lo), float(hi))
        counts.add(bad, clamped)
        out.append(x)
    return tuple(out)


@kernel
def rotor_speed_target(pwm, pwm_min, pwm_max, max_speed):
    """Steady-state rotor speed (rad/s) of an ESC pulse (µs), linear from min to max pulse."""
    frac = (pwm - pwm_min) / (pwm_max - pwm_min)
    frac = 0.0 if frac < 0 else (1.0 if frac > 1 else frac)
    return frac * max_speed


@kernel
def lag_decay(dt, tau):
    """exp(−dt/τ): the share of a first-order lag's error left after ``dt``."""
    return math.exp(-dt / tau)


@kernel
def motor_step(omega, target, decay):
    """Rotor speed after one step of first-order lag toward ``target``; ``decay`` =
    :func:`lag_decay` (dt, time constant)."""
    return target + (omega - target) * decay


@kernel
def servo_target(pwm, direction, center, us_per_rad, servo_range):
    """Commanded tilt (rad) of a servo pulse (µs): direction·(pwm − centre)/(µs per rad), within
    the mechanical range ±``servo_range``."""
    g = direction * (pwm - center) / us_per_rad
    r = servo_range
    return r if g > r else (-r if g < -r else g)


@kernel
def servo_step(angle, target, dt, deadband_us, us_per_rad, decay, rate_max):
    """Tilt (rad) after ``dt``: first-order lag toward ``target`` (``decay`` = :func:`lag_decay`
    of dt and the servo's time constant), rate-limited, dead band.

    The servo stands still while the error is within half the dead band (``deadband_us``
    converted to rad) — the MG90S's ~5 µs.
    """
    err = target - angle
    half_band = 0.5 * deadband_us / us_per_rad
    if -half_band <= err <= half_band:
        return angle
    move = err * (1.0 - decay)
    limit = rate_max * dt
    if move > limit:
        move = limit
    elif move < -limit:
        move = -limit
    return angle + move


def servo_tilt(params, pwm, direction):
    """:func:`servo_target` with a :class:`~bicopter_sim.vehicle.VehicleParams`."""
    return servo_target(float(pwm), float(direction), params.servo_center_us,
                        params.servo_us_per_rad, params.servo_range)
