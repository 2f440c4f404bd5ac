"""Pole placement of the paper's section ``tuning kendali PID``, ROS-free.

Double integrator y'' = b·u with a PD law u = Kp·e + Kd·ė gives the closed loop
s² + b·Kd·s + b·Kp; matching s² + 2ζωn·s + ωn² (or any s² + a1·s + a0) gives
Kd = a1 / b and Kp = a0 / b. For the paper's roll model b = L/Ixx = 1939.7 rad/s² per N and the
polynomial s² + 331 s + 1950: Kd = 0.1706, Kp = 1.0053, in the units of the model's input u
(the paper's u2 = F_R − F_L in newtons): Kp in N/rad, Kd in N·s/rad.
"""

from dataclasses import dataclass
import math


@dataclass
class PdGains:
    kp: float
    kd: float
    zeta: float
    omega_n: float
    a1: float
    a0: float


def from_polynomial(a1, a0, b):
    """s² + a1·s + a0 and plant gain b (> 0) → :class:`PdGains`."""
    if b <= 0 or a0 <= 0 or a1 <= 0:
        raise ValueError('need b > 0 and a stable polynomial (a1 > 0, a0 > 0)')
    wn = math.sqrt(a0)
    return PdGains(a0 / b, a1 / b, a1 / (2.0 * wn), wn, a1, a0)


def from_zeta_omega(zeta, omega_n, b):
    """Damping ratio and natural frequency (rad/s) → :class:`PdGains`."""
    return from_polynomial(2.0 * zeta * omega_n, omega_n ** 2, b)


def to_microseconds(gain_newton, thrust_slope):
    """A gain on the paper's u2 = F_R − F_L (N per unit) → µs per unit of the node's output.

    The mixer puts ±output on the two motors, so F_L − F_R = 2·k·output with ``thrust_slope`` k
    in N/µs at hover; the node's sign convention already holds the minus of u2 = F_R − F_L.
    """
    return gain_newton / (2.0 * thrust_slope)
