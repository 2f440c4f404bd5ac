"""The bicopter plant: actuators, rigid body (RK4), test-bed rig or free flight with ground
contact, wind. ROS-free; state, time step and random numbers are passed in explicitly.

:class:`Plant` is the Python face of the compiled kernels in :mod:`.plant_kernel` (one
implementation, compiled with numba): it packs :class:`PlantState` into the state array of
:mod:`.layout`, calls the kernel and unpacks the result.

Conventions (REP-103, docs/design.md):
- body ``base_link`` FLU, origin at the CoG; world ENU, z up, gravity (0, 0, −g);
- quaternion [w, x, y, z] body→world; ``omega`` body rates (rad/s); ``velocity`` world (m/s);
- rotor hubs at (0, ±L, h) (left at +y), tilting about body +y; γ > 0 points the thrust toward
  +x: F = T·(sin γ, 0, cos γ). The moments about the CoG are the full r × F,
      τx = L(T_L cos γ_L − T_R cos γ_R),  τy = h(T_L sin γ_L + T_R sin γ_R),
      τz = L(T_R sin γ_R − T_L sin γ_L)  + propeller reaction −spin·Q·(sin γ, 0, cos γ),
  plus rotor gyroscopics −ω × h_r − ḣ_r, wind (body drag, rotor drag, blade flapping).
  So more left thrust rolls positive (right side down), both rotors tilted forward pitch positive
  (nose down), the left rotor tilted forward yaws negative (nose right).
- command ``pwm = (motor_left, motor_right, servo_left, servo_right)`` in µs. With the default
  mirror mounting (servo_dir_left = +1, servo_dir_right = −1) a pulse above centre tilts the left
  rotor forward and the right rotor backward; MultiWii's BI mixer (LEFT = mid + yaw + pitch,
  RIGHT = mid + yaw − pitch) therefore tilts both rotors the same way for pitch.

Order within one ``step``: the command is sanitised, the actuators (motor lag, servo) advance by
dt, the turbulence advances by dt; then the rigid body takes one RK4 step with those actuator
states and that wind held (zero-order hold).

The paper's roll model (``roll modelTF``) in these terms: at γ = 0 and small angles,
φ̈ = (L/Ixx)·U₂ with U₂ = T_L − T_R in newtons (the paper's F_R − F_L with the sign of r × F in
FLU), which is 1939.7/s² with the paper profile.
"""

import math
from typing import NamedTuple

import numpy as np

from bicopter_common.rotations import (quat_from_rpy, quat_normalize, quat_to_matrix, quat_to_rpy,
                                       rotate)

from . import plant_kernel as K
from .actuators import InputCounts, as_floats, servo_tilt
from .layout import (MAX_CONTACTS, NP, NX, P_CONTACTS, P_COP, P_DRAG_AREA, P_INERTIA,
                     P_INERTIA_INV, P_PIVOT, P_RIG_COULOMB, P_RIG_LIMITS, P_RIG_VISCOUS,
                     P_SERVO_DIR_L, P_SERVO_DIR_R, P_WIND_COS, P_WIND_INTENSITY, P_WIND_LENGTH,
                     P_RIG_NEAR_COS, P_WIND_ONSET, P_WIND_SIN, P_WIND_SPEED, P_WIND_TURBULENT,
                     X_GUST, X_HDOT,
                     X_OMEGA, X_POS, X_PWM, X_QUAT, X_ROTOR, X_T, X_TILT, X_VEL)
from .layout import (P_ARM, P_ESC_MAX, P_ESC_MIN, P_FLAPPING, P_FLIGHT, P_GRAVITY, P_GROUND_C,
                     P_GROUND_K, P_GROUND_MU, P_HEIGHT, P_KQ, P_KT, P_MASS, P_MAX_SPEED,
                     P_N_CONTACTS, P_REACH, P_RHO, P_RIG_STOP_C, P_RIG_STOP_K, P_ROTOR_DRAG,
                     P_ROTOR_J, P_ROTOR_TAU, P_SERVO_CENTER, P_SERVO_DEADBAND, P_SERVO_MAX,
                     P_SERVO_MIN, P_SERVO_RANGE, P_SERVO_RATE, P_SERVO_TAU, P_SERVO_US_PER_RAD,
                     P_SPIN_L, P_SPIN_R)
from .layout import (P_GUST_AXIAL, P_GUST_EDGEWISE, P_JET, P_JET_MEAN, P_JET_SIGMA, X_JET)
from .noise import NormalStream
from .testbed import inertia_matrix, invert3, near_stop_cosine
from .wind import Wind

MODES = ('testbed', 'flight')
WIND_BLOCK = 3000  # standard normals drawn per numpy call for the turbulence


class PlantState(NamedTuple):
    """The plant's complete state. Tuples of floats; SI units.

    t: time (s). position: CoG in world ENU (m). velocity: CoG velocity, world (m/s).
    quaternion: [w, x, y, z] body→world. omega: body rates (rad/s). rotor_speed: (left, right)
    rad/s. tilt: (left, right) rad. pwm: the last applied (sanitised) command, µs, in
    ``CHANNELS`` order. gust: turbulence filter state. rotor_momentum_rate: ḣ_r of the last step,
    body (N·m). jet: the fan jet's span-differential gusts (u_d, w_d) at the hubs (m/s).
    """

    t: float
    position: tuple
    velocity: tuple
    quaternion: tuple
    omega: tuple
    rotor_speed: tuple
    tilt: tuple
    pwm: tuple
    gust: tuple
    rotor_momentum_rate: tuple = (0.0, 0.0, 0.0)
    jet: tuple = (0.0, 0.0)


def pack_state(state, out=None):
    """A :class:`PlantState` as the state array (NX,) of :mod:`.layout`."""
    x = np.empty(NX) if out is None else out
    x[X_T] = state.t
    x[X_POS:X_POS + 3] = state.position
    x[X_VEL:X_VEL + 3] = state.velocity
    x[X_QUAT:X_QUAT + 4] = state.quaternion
    x[X_OMEGA:X_OMEGA + 3] = state.omega
    x[X_ROTOR:X_ROTOR + 2] = state.rotor_speed
    x[X_TILT:X_TILT + 2] = state.tilt
    x[X_PWM:X_PWM + 4] = state.pwm
    x[X_GUST:X_GUST + 5] = state.gust
    x[X_HDOT:X_HDOT + 3] = state.rotor_momentum_rate
    x[X_JET:X_JET + 2] = state.jet
    return x


def unpack_state(x):
    """The state array (NX,) as a :class:`PlantState`."""
    v = x.tolist()
    return PlantState(v[X_T], tuple(v[X_POS:X_POS + 3]), tuple(v[X_VEL:X_VEL + 3]),
                      tuple(v[X_QUAT:X_QUAT + 4]), tuple(v[X_OMEGA:X_OMEGA + 3]),
                      tuple(v[X_ROTOR:X_ROTOR + 2]), tuple(v[X_TILT:X_TILT + 2]),
                      tuple(v[X_PWM:X_PWM + 4]), tuple(v[X_GUST:X_GUST + 5]),
                      tuple(v[X_HDOT:X_HDOT + 3]), tuple(v[X_JET:X_JET + 2]))


def plant_params(params, mode, wind):
    """The parameter array (NP,) of :mod:`.layout` for one vehicle (:class:`VehicleParams`) in
    ``mode`` ('testbed' or 'flight') with ``wind`` (:class:`Wind`)."""
    p = params
    out = np.zeros(NP)
    flight = mode == 'flight'
    pivot = (0.0, 0.0, 0.0) if flight else tuple(p.rig_pivot)
    inertia = inertia_matrix(p, pivot)
    contacts = tuple(p.feet) + tuple(p.contact_points)
    if len(contacts) > MAX_CONTACTS:
        raise ValueError(f'at most {MAX_CONTACTS} feet and contact points, got {len(contacts)}')
    scalars = {
        P_MASS: p.mass, P_GRAVITY: p.gravity, P_KT: p.k_thrust, P_KQ: p.k_torque,
        P_ARM: p.arm_length, P_HEIGHT: p.rotor_height, P_ROTOR_J: p.rotor_inertia,
        P_SPIN_L: p.spin_left, P_SPIN_R: p.spin_right, P_ROTOR_TAU: p.rotor_time_constant,
        P_MAX_SPEED: p.max_rotor_speed, P_ESC_MIN: p.esc_pwm_min, P_ESC_MAX: p.esc_pwm_max,
        P_SERVO_MIN: p.servo_pwm_min, P_SERVO_MAX: p.servo_pwm_max,
        P_SERVO_CENTER: p.servo_center_us, P_SERVO_US_PER_RAD: p.servo_us_per_rad,
        P_SERVO_RANGE: p.servo_range, P_SERVO_RATE: p.servo_rate_max,
        P_SERVO_TAU: p.servo_time_constant, P_SERVO_DEADBAND: p.servo_deadband_us,
        P_SERVO_DIR_L: p.servo_dir_left, P_SERVO_DIR_R: p.servo_dir_right,
        P_RHO: p.air_density, P_ROTOR_DRAG: p.rotor_drag_coefficient,
        P_FLAPPING: p.flapping_coefficient, P_GUST_EDGEWISE: p.thrust_gust_edgewise,
        P_GUST_AXIAL: p.thrust_gust_axial, P_RIG_STOP_K: p.rig_stop_stiffness,
        P_RIG_STOP_C: p.rig_stop_damping, P_GROUND_K: p.ground_stiffness,
        P_GROUND_C: p.ground_damping, P_GROUND_MU: p.ground_friction,
        P_FLIGHT: 1.0 if flight else 0.0,
        P_REACH: max(math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) for f in contacts),
        P_N_CONTACTS: len(contacts),
    }
    for i, v in scalars.items():
        out[i] = v
    for offset, values in ((P_DRAG_AREA, p.drag_area), (P_COP, p.centre_of_pressure),
                           (P_PIVOT, pivot), (P_INERTIA, inertia),
                           (P_INERTIA_INV, invert3(inertia)), (P_RIG_VISCOUS, p.rig_viscous),
                           (P_RIG_COULOMB, p.rig_coulomb), (P_RIG_LIMITS, p.rig_limits)):
        out[offset:offset + len(values)] = values
    for j, f in enumerate(contacts):
        out[P_CONTACTS + 3 * j:P_CONTACTS + 3 * j + 3] = f
    out[P_RIG_NEAR_COS] = near_stop_cosine(p.rig_limits)
    set_wind(out, wind)
    return out


def set_wind(p, wind):
    """Write ``wind`` (:class:`Wind`) into the parameter array ``p`` (in place)."""
    p[P_WIND_SPEED] = wind.speed
    p[P_WIND_COS] = math.cos(wind.direction)
    p[P_WIND_SIN] = math.sin(wind.direction)
    p[P_WIND_INTENSITY] = wind.intensity
    p[P_WIND_LENGTH] = wind.length_scale
    p[P_WIND_ONSET] = wind.onset
    p[P_WIND_TURBULENT] = 1.0 if wind.turbulent else 0.0
    p[P_JET] = 1.0 if wind.jet else 0.0
    p[P_JET_SIGMA] = wind.jet_sigma(p[P_ARM]) if wind.jet else 0.0
    p[P_JET_MEAN] = wind.jet_mean(p[P_ARM])


def wind_normals(p):
    """Standard normals one physics step reads with the parameter array ``p``: 3 for the
    Dryden turbulence, 2 more for the jet's hub gusts, none in a steady wind."""
    if p[P_WIND_TURBULENT] == 0.0:
        return 0
    return 5 if p[P_JET] != 0.0 else 3


class Plant:
    """Bicopter dynamics for one vehicle.

    ``params``: :class:`~bicopter_sim.vehicle.VehicleParams`. ``mode``: 'testbed' (rotation about
    the rig's pivot, translation locked) or 'flight' (6-DOF, ground contact at the feet and hard
    points, ground z = 0). ``wind``: :class:`~bicopter_sim.wind.Wind` or None (still air). ``rng``:
    ``numpy.random.Generator`` for the turbulence (needed only with turbulent wind).

    ``counts`` holds the bad-command counters (:class:`~bicopter_sim.actuators.InputCounts`).
    ``p`` is the parameter array the kernels read (:mod:`.layout`); assigning ``params`` or
    calling :meth:`set_wind` rewrites it.
    """

    def __init__(self, params, mode='testbed', wind=None, rng=None):
        if mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
        self.mode = mode
        self.rng = rng
        self.counts = InputCounts()
        self.noise = None
        self._flight = mode == 'flight'
        self.wind = wind if wind is not None else Wind(speed_knots=0.0, turbulence='none')
        self.params = params
        self.set_wind(self.wind)
        self._x = np.empty(NX)
        self._out = np.empty(NX)

    @property
    def params(self):
        """The :class:`~bicopter_sim.vehicle.VehicleParams` (assignable: repacks :attr:`p`)."""
        return self._params

    @params.setter
    def params(self, params):
        p = params
        self._params = p
        self.p = plant_params(p, self.mode, self.wind)
        lowest = min(f[2] for f in p.feet)
        standing = sum(1 for f in p.feet if f[2] == lowest)
        self._sag = p.mass * p.gravity / (standing * p.ground_stiffness)
        self._lowest = lowest

    def set_wind(self, wind):
        """Change the wind from the next step on (the turbulence state in the plant state is
        kept; a new intensity or speed rescales it from then on)."""
        if wind.turbulent and self.rng is None:
            raise ValueError('turbulent wind needs an rng (numpy.random.Generator)')
        self.wind = wind
        set_wind(self.p, wind)
        if wind.turbulent and self.noise is None:
            self.noise = NormalStream(self.rng, WIND_BLOCK)

    def set_servo_dirs(self, left, right):
        """Change the servo mounting directions (±1) from the next step on."""
        self._params = self._params.with_servo_dirs(left, right)
        self.p[P_SERVO_DIR_L] = left
        self.p[P_SERVO_DIR_R] = right

    # ----------------------------------------------------------------- state
    def initial_state(self, rpy=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), position=None,
                      velocity=(0.0, 0.0, 0.0), pwm=None, rotor_speed=(0.0, 0.0), tilt=None):
        """A state at rest: level (or ``rpy``, ZYX rad), rotors stopped, servos centred.

        Flight: on the ground (z = 0), settled on the feet' springs, unless ``position`` is given.
        Test bed: the CoG where the rig holds it (pivot at the world origin).
        """
        p = self.params
        q = quat_normalize(*(float(v) for v in quat_from_rpy(*rpy)))
        if pwm is None:
            pwm = (p.esc_pwm_min, p.esc_pwm_min, p.servo_center_us, p.servo_center_us)
        if tilt is None:
            tilt = (servo_tilt(p, pwm[2], p.servo_dir_left),
                    servo_tilt(p, pwm[3], p.servo_dir_right))
        if self._flight:
            if position is None:
                position = (0.0, 0.0, -self._lowest - self._sag)
            vel = tuple(float(v) for v in velocity)
        else:
            position = self._rig_position(q)
            vel = (0.0, 0.0, 0.0)
        gust = self.wind.initial_state(self.rng)
        jet = self.wind.jet_state(p.arm_length, self.rng)
        return PlantState(0.0, tuple(float(v) for v in position), vel, q,
                          tuple(float(v) for v in omega), tuple(float(v) for v in rotor_speed),
                          tuple(float(v) for v in tilt), tuple(float(v) for v in pwm), gust,
                          (0.0, 0.0, 0.0), jet)

    def _rig_position(self, q):
        R = quat_to_matrix(*q)
        d = self.p[P_PIVOT:P_PIVOT + 3].tolist()
        return rotate(R, -d[0], -d[1], -d[2])

    # ------------------------------------------------------------------ step
    def noise_for(self, n_steps):
        """(buffer, index) of the turbulence normals ``n_steps`` physics steps need."""
        if self.noise is None or self.p[P_WIND_TURBULENT] == 0.0:
            return _NO_NOISE, 0
        return self.noise.reserve(wind_normals(self.p) * n_steps)

    def step(self, state, pwm, dt):
        """Advance ``state`` by ``dt`` seconds under the command ``pwm`` (4 × µs); new state.

        Bad command values are held (NaN, inf) or clamped (out of range) and counted in
        :attr:`counts`.
        """
        x = pack_state(state, self._x)
        buf, i = self.noise_for(1)
        i, bad, clamped = K.step_command(x, self.p, tuple(as_floats(pwm)), float(dt), buf, i,
                                         self._out)
        if buf is not _NO_NOISE:
            self.noise.advance(i)
        if bad or clamped:
            self.counts.add(bad, clamped)
        return unpack_state(self._out)

    # ---------------------------------------------------------------- output
    def accelerations(self, state):
        """(CoG acceleration, world m/s²; angular acceleration ω̇, body rad/s²) at ``state``,
        with its actuator states and wind held (test bed: the CoG's acceleration is not
        returned, the CoG's motion about the pivot shows in :meth:`ideal_imu`)."""
        dy = K.state_derivative(pack_state(state, self._x), self.p)
        return (dy[3], dy[4], dy[5]), (dy[10], dy[11], dy[12])

    def ideal_imu(self, state):
        """True (specific force in base_link (m/s²), body rates (rad/s)) at ``state``, no noise.

        Specific force = acceleration of the CoG minus gravity, in the body frame: +g on z at
        rest. Evaluated with the actuator states and wind held in ``state``.
        """
        f0, f1, f2, w0, w1, w2 = K.ideal_imu(pack_state(state, self._x), self.p)
        return (f0, f1, f2), (w0, w1, w2)

    def thrusts(self, state):
        """(T_left, T_right) in N of ``state``'s rotor speeds."""
        wl, wr = state.rotor_speed
        kT = self.params.k_thrust
        return kT * wl * wl, kT * wr * wr

    def wind_velocity(self, state):
        """Air velocity (m/s, world) of ``state``."""
        return self.wind.velocity(state.gust, state.t)

    @staticmethod
    def rpy(state):
        """ZYX Euler angles (roll, pitch, yaw) in rad of ``state`` (FLU signs)."""
        return quat_to_rpy(*state.quaternion)


_NO_NOISE = np.zeros(0)


def load_kernels(vehicle=None, mode='testbed', wind=None):
    """One step of a throwaway plant: its compiled kernels load now (from the JIT cache, or
    compile on a first run), not on the first step of a run; its own generator leaves a run's
    random numbers untouched. ``vehicle`` defaults to the default profile."""
    if vehicle is None:
        from .vehicle import load_profile
        vehicle = load_profile('default')
    plant = Plant(vehicle, mode, wind, np.random.default_rng(0))
    state = plant.initial_state()
    plant.ideal_imu(plant.step(state, state.pwm, 0.0007))
