"""The paper's fourth loop: altitude → throttle, ROS-free.

Closes on the simulator's ground-truth height (or a simulated range sensor): the MPU6050 measures
no altitude, so on the real board the throttle stays the pilot's. PID on the height error with a
hover feed-forward and tilt compensation (thrust / cos(tilt)):

    throttle = hover + (kp·(z_ref − z) + ki·∫(z_ref − z) − kd·ż) / cos(tilt)

kp in µs/m, ki µs/(m·s), kd µs·s/m; the integral is stored in µs and clamped to ±i_limit.
:func:`altitude_update` is the kernel (:mod:`bicopter_common.jit`), :class:`AltitudeHold` its
Python face.
"""

from dataclasses import dataclass
import math

from bicopter_common.board_units import MAXTHROTTLE, MINTHROTTLE
from bicopter_common.jit import kernel


@dataclass
class AltitudeGains:
    kp: float = 150.0
    ki: float = 40.0
    kd: float = 120.0
    hover: float = 1450.0
    i_limit: float = 200.0
    min_throttle: float = float(MINTHROTTLE)
    max_throttle: float = float(MAXTHROTTLE)


@kernel
def altitude_update(i_term, kp, ki, kd, hover, i_limit, min_throttle, max_throttle, z_ref, z, vz,
                    tilt, dt):
    """(throttle µs, new I term µs) of one step: height setpoint and height (m), climb rate
    (m/s), tilt (rad), dt (s); gains as :class:`AltitudeGains`."""
    err = z_ref - z
    i_term = max(-i_limit, min(i_limit, i_term + ki * err * dt))
    c = max(math.cos(tilt), 0.5)
    thr = hover + (kp * err + i_term - kd * vz) / c
    return max(min_throttle, min(max_throttle, thr)), i_term


class AltitudeHold:
    def __init__(self, gains=None):
        self.gains = gains or AltitudeGains()
        self.i_term = 0.0

    def reset(self):
        self.i_term = 0.0

    def update(self, z_ref, z, vz, tilt, dt):
        """Height setpoint and height (m), climb rate (m/s), tilt (rad), dt (s) → throttle µs."""
        g = self.gains
        thr, self.i_term = altitude_update(
            float(self.i_term), float(g.kp), float(g.ki), float(g.kd), float(g.hover),
            float(g.i_limit), float(g.min_throttle), float(g.max_throttle), float(z_ref),
            float(z), float(vz), float(tilt), float(dt))
        return thr
