"""The paper's fourth loop: altitude → throttle, ROS-free.

Closes on the simulator's ground-truth height (or a simulated range sensor): the MPU6050 measures
no altitude, so on the real board the throttle stays the pilot's. PID on the height error with a
hover feed-forward and tilt compensation (thrust / cos(tilt)):

    throttle = hover + (kp·(z_ref − z) + ki·∫(z_ref − z) − kd·ż) / cos(tilt)

kp in µs/m, ki µs/(m·s), kd µs·s/m; the integral is stored in µs and clamped to ±i_limit.
"""

from dataclasses import dataclass
import math


@dataclass
class AltitudeGains:
    kp: float = 150.0
    ki: float = 40.0
    kd: float = 120.0
    hover: float = 1450.0
    i_limit: float = 200.0
    min_throttle: float = 1150.0
    max_throttle: float = 1850.0


class AltitudeHold:
    def __init__(self, gains=None):
        self.gains = gains or AltitudeGains()
        self.i_term = 0.0

    def reset(self):
        self.i_term = 0.0

    def update(self, z_ref, z, vz, tilt, dt):
        """Height setpoint and height (m), climb rate (m/s), tilt (rad), dt (s) → throttle µs."""
        g = self.gains
        err = z_ref - z
        self.i_term = max(-g.i_limit, min(g.i_limit, self.i_term + g.ki * err * dt))
        c = max(math.cos(tilt), 0.5)
        thr = g.hover + (g.kp * err + self.i_term - g.kd * vz) / c
        return max(g.min_throttle, min(g.max_throttle, thr))
