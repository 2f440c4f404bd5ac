"""Mean wind plus Dryden turbulence, in the world frame (ENU), seeded.

The wind is the air's velocity w (m/s, world). ``direction`` is where the wind comes FROM,
measured counter-clockwise from world +x (rad): 0 = blowing at the nose of a vehicle at yaw 0,
like the paper's fan in front of the test bed. Mean velocity: −V·(cos d, sin d, 0).

Turbulence (Dryden, MIL-F-8785C form, frozen-field with the mean wind speed V as the transport
speed): along-wind u, cross-wind v (horizontal) and vertical w components with standard
deviation σ = intensity·V and length scale L, time constant T = L/V:
    H_u(s) = σ·√(2T/π)/(1 + T s),   H_v(s) = H_w(s) = σ·√(T/π)·(1 + √3 T s)/(1 + T s)².
Realised exactly per step: u is an Ornstein–Uhlenbeck process; v and w are √3·a + (1 − √3)·b
with a an OU process of variance σ²/2 and b = a/(1 + T s), which gives variance σ² and the Dryden
spectrum. 8, 9 and 10 knots are the paper's fan settings (``tab:RMSE static noise``).

The fan's jet (``turbulence='jet'``): the Dryden turbulence above, which the whole vehicle sees
at its centre, plus what a real jet adds across the 2L span between the rotor hubs, where a
uniform wind has nothing: the jet's turbulence is only partly correlated over that span, and
the vehicle sits ``offset`` (m, world +y) off the jet's axis in a profile of ``half_width`` (m,
Gaussian, U(r) = U_c·2^(−r²/b²)), so its hubs also see different mean speeds. Each hub's gust
differs from the centre's by ± a span-differential along-wind gust u_d and vertical gust w_d,
each an Ornstein–Uhlenbeck process of the Dryden time constant T = L/V and standard deviation
σ_j·√((1 − g(2L))/2), σ_j = ``jet_intensity``·V the turbulence in the jet's shear layer where
the hubs are (the ``intensity`` at the centre unless given), with g(r) = (1 − r/2L)·e^(−r/L)
the lateral correlation of isotropic turbulence (the Dryden transverse form); the mean
half-difference is
V·(2^(−((y₀+L)² − y₀²)/b²) − 2^(−((y₀−L)² − y₀²)/b²))/2, taken at yaw 0. The plant turns them
into a thrust difference through the rotors' gust sensitivities (``VehicleParams.
thrust_gust_edgewise``, ``thrust_gust_axial``): a rolling moment a uniform wind cannot make.
docs/simulator.md has the sources of the numbers.
"""

from dataclasses import dataclass
import math

from bicopter_common.jit import kernel

from .vehicle import KNOT

SQRT3 = math.sqrt(3.0)
TURBULENCE_MODELS = ('none', 'dryden', 'jet')
LN2 = math.log(2.0)


@dataclass(frozen=True)
class Wind:
    """Wind settings. ``speed_knots`` mean speed (kn), ``direction`` from-direction (rad, world),
    ``turbulence`` 'dryden' or 'none', ``intensity`` σ/V (dimensionless), ``length_scale`` L (m),
    ``onset`` the sim time (s) at which the fan is switched on: still air before it (the paper's
    fan starts while the bicopter already holds its attitude). With ``turbulence='jet'``:
    ``offset`` (m) of the vehicle's centre from the jet's axis (world +y), the jet's
    ``half_width`` (m, where its speed is half the axis's) and ``jet_intensity`` (σ/V at the
    hubs; None: ``intensity``), module docstring.

    The defaults describe a desk fan's jet: 15 % turbulence with eddies of its diameter.
    """

    speed_knots: float = 0.0
    direction: float = 0.0
    turbulence: str = 'dryden'
    intensity: float = 0.15
    length_scale: float = 0.5
    onset: float = 0.0
    offset: float = 0.0
    half_width: float = 0.3
    jet_intensity: float = None

    def __post_init__(self):
        if self.turbulence not in TURBULENCE_MODELS:
            raise ValueError(
                f'turbulence must be one of {TURBULENCE_MODELS}, got {self.turbulence!r}')
        for name in ('speed_knots', 'intensity', 'length_scale', 'onset'):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise ValueError(f'wind {name} must be a finite number ≥ 0, got {v}')
        if self.length_scale == 0:
            raise ValueError('wind length_scale must be > 0')
        if self.jet_intensity is not None and not (math.isfinite(self.jet_intensity)
                                                   and self.jet_intensity >= 0):
            raise ValueError(f'wind jet_intensity must be a finite number ≥ 0, got '
                             f'{self.jet_intensity}')
        if not (math.isfinite(self.offset) and math.isfinite(self.half_width)
                and self.half_width > 0):
            raise ValueError('wind offset must be finite and half_width > 0, got '
                             f'{self.offset}, {self.half_width}')

    @property
    def speed(self):
        """Mean speed, m/s."""
        return self.speed_knots * KNOT

    @property
    def turbulent(self):
        return self.turbulence in ('dryden', 'jet') and self.speed > 0 and self.intensity > 0

    @property
    def jet(self):
        """Whether the hubs see the jet's span-differential gusts (module docstring)."""
        return self.turbulent and self.turbulence == 'jet'

    def jet_sigma(self, arm_length):
        """σ (m/s) of each span-differential gust for hubs ``arm_length`` (m) either side."""
        hub = self.intensity if self.jet_intensity is None else self.jet_intensity
        return hub * self.speed * math.sqrt(
            (1.0 - lateral_correlation(2.0 * arm_length, self.length_scale)) / 2.0)

    def jet_mean(self, arm_length):
        """Steady half-difference (m/s) of the left and the right hub's mean speeds in the jet's
        profile (left = +y), at yaw 0."""
        if self.turbulence != 'jet':
            return 0.0
        b2, y0, L = self.half_width ** 2, self.offset, arm_length
        left = 2.0 ** (-((y0 + L) ** 2 - y0 * y0) / b2)
        right = 2.0 ** (-((y0 - L) ** 2 - y0 * y0) / b2)
        return self.speed * (left - right) / 2.0

    def jet_state(self, arm_length, rng=None):
        """The span-differential gusts (u_d, w_d) drawn from their stationary law (zeros without
        the jet)."""
        if not self.jet or rng is None:
            return (0.0, 0.0)
        s = self.jet_sigma(arm_length)
        n = rng.standard_normal(2)
        return (s * float(n[0]), s * float(n[1]))

    def initial_state(self, rng=None):
        """Turbulence filter state (u, a_v, b_v, a_w, b_w), drawn from the stationary law."""
        if not self.turbulent or rng is None:
            return (0.0, 0.0, 0.0, 0.0, 0.0)
        s = self.intensity * self.speed
        n = rng.standard_normal(5)
        a = s / math.sqrt(2.0)
        # stationary law of a v/w filter pair: var a = s_a², var b = s_a²/2, cov(a, b) = s_a²/2,
        # i.e. a = s_a·n1, b = s_a·(n1 + n2)/2, with s_a = σ/√2.
        return (s * float(n[0]), a * float(n[1]), a * (float(n[1]) + float(n[2])) / 2.0,
                a * float(n[3]), a * (float(n[3]) + float(n[4])) / 2.0)

    def step(self, state, dt, noise):
        """Advance the turbulence by ``dt`` (s) with three standard normals ``noise``."""
        if not self.turbulent:
            return state
        return dryden_step(*state, self.speed, self.intensity, self.length_scale, dt,
                           float(noise[0]), float(noise[1]), float(noise[2]))

    def velocity(self, state, t=None):
        """Air velocity (m/s, world ENU) = mean + turbulence; still air before ``onset`` when the
        sim time ``t`` (s) is given."""
        if t is not None and t < self.onset:
            return (0.0, 0.0, 0.0)
        return air_velocity(*state, self.speed, math.cos(self.direction),
                            math.sin(self.direction))


@kernel
def dryden_step(u, av, bv, aw, bw, V, intensity, length_scale, dt, n0, n1, n2):
    """Turbulence state (u, a_v, b_v, a_w, b_w) after ``dt`` (s) with three standard normals,
    for mean speed ``V`` (m/s), ``intensity`` σ/V and ``length_scale`` L (m)."""
    return dryden_advance(u, av, bv, aw, bw, dryden_coefficients(V, intensity, length_scale, dt),
                          n0, n1, n2)


@kernel
def dryden_coefficients(V, intensity, length_scale, dt):
    """What one :func:`dryden_step` of ``dt`` (s) needs of the settings: (σ, σ/√2, φ = e^(−dt/T),
    √(1 − φ²)); the same for every step of that ``dt``."""
    s = intensity * V
    T = length_scale / V
    phi = math.exp(-dt / T)
    return s, s / math.sqrt(2.0), phi, math.sqrt(1.0 - phi * phi)


@kernel
def dryden_advance(u, av, bv, aw, bw, coefficients, n0, n1, n2):
    """:func:`dryden_step` given its :func:`dryden_coefficients`."""
    s, a_sd, phi, kick = coefficients
    u = phi * u + s * kick * n0
    bv = phi * bv + (1.0 - phi) * av
    bw = phi * bw + (1.0 - phi) * aw
    av = phi * av + a_sd * kick * n1
    aw = phi * aw + a_sd * kick * n2
    return (u, av, bv, aw, bw)


def lateral_correlation(r, length_scale):
    """g(r): correlation of a velocity component at two points ``r`` (m) apart across it, for
    isotropic turbulence of integral ``length_scale`` (m) with an exponential longitudinal
    correlation (the Dryden form)."""
    return (1.0 - r / (2.0 * length_scale)) * math.exp(-r / length_scale)


@kernel
def air_velocity(u, av, bv, aw, bw, V, cos_dir, sin_dir):
    """Air velocity (m/s, world ENU) of mean speed ``V`` from the direction (cos, sin) plus the
    turbulence state."""
    c, s = cos_dir, sin_dir
    gv = SQRT3 * av + (1.0 - SQRT3) * bv
    gw = SQRT3 * aw + (1.0 - SQRT3) * bw
    # along-wind axis is −(c, s, 0); cross-wind axis (−s, c, 0); vertical +z
    along = V + u
    return (-c * along - s * gv, -s * along + c * gv, gw)
