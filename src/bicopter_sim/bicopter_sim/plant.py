"""The bicopter plant: actuators, rigid body (RK4), test-bed rig or free flight with ground
contact, wind. ROS-free; state, time step and random numbers are passed in explicitly.

Conventions (REP-103, DESIGN.md):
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

from .actuators import (InputCounts, motor_step, rotor_speed_target, sanitize, servo_step,
                        servo_target)
from .rigid_body import (cross, quat_derivative, quat_from_rpy, quat_normalize, quat_to_matrix,
                         quat_to_rpy, rk4, rotate, rotate_t)
from .testbed import inertia_matrix, invert3, rig_torque
from .wind import Wind

MODES = ('testbed', 'flight')


class PlantState(NamedTuple):
    """The plant's complete state. Tuples of floats; SI units.

    t: time (s). position: CoG in world ENU (m). velocity: CoG velocity, world (m/s).
    quaternion: [w, x, y, z] body→world. omega: body rates (rad/s). rotor_speed: (left, right)
    rad/s. tilt: (left, right) rad. pwm: the last applied (sanitised) command, µs, in
    ``CHANNELS`` order. gust: turbulence filter state. rotor_momentum_rate: ḣ_r of the last step,
    body (N·m).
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


class Plant:
    """Bicopter dynamics for one vehicle.

    ``params``: :class:`~bicopter_sim.vehicle.VehicleParams`. ``mode``: 'testbed' (rotation about
    the rig's pivot, translation locked) or 'flight' (6-DOF, ground contact at the feet and hard
    points, ground z = 0). ``wind``: :class:`~bicopter_sim.wind.Wind` or None (still air). ``rng``:
    ``numpy.random.Generator`` for the turbulence (needed only with turbulent wind).

    ``counts`` holds the bad-command counters (:class:`~bicopter_sim.actuators.InputCounts`).
    """

    def __init__(self, params, mode='testbed', wind=None, rng=None):
        if mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
        self.params = params
        self.mode = mode
        self.rng = rng
        self.counts = InputCounts()
        self._noise = None
        self.set_wind(wind if wind is not None else Wind(speed_knots=0.0, turbulence='none'))
        p = params
        self._flight = mode == 'flight'
        self._pivot = (0.0, 0.0, 0.0) if self._flight else tuple(p.rig_pivot)
        self._I = inertia_matrix(p, self._pivot)
        self._Iinv = invert3(self._I)
        self._kT, self._kQ = p.k_thrust, p.k_torque
        self._g = p.gravity
        self._feet = p.feet + p.contact_points
        self._reach = max(math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) for f in self._feet)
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
        if wind.turbulent and self._noise is None:
            self._noise = _NormalBlock(self.rng)

    # ----------------------------------------------------------------- state
    def initial_state(self, rpy=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), position=None,
                      velocity=(0.0, 0.0, 0.0), pwm=None, rotor_speed=(0.0, 0.0), tilt=None):
        """A state at rest: level (or ``rpy``, ZYX rad), rotors stopped, servos centred.

        Flight: on the ground (z = 0), settled on the feet' springs, unless ``position`` is given.
        Test bed: the CoG where the rig holds it (pivot at the world origin).
        """
        p = self.params
        q = quat_normalize(*quat_from_rpy(*rpy))
        if pwm is None:
            pwm = (p.esc_pwm_min, p.esc_pwm_min, p.servo_center_us, p.servo_center_us)
        if tilt is None:
            tilt = (servo_target(p, pwm[2], p.servo_dir_left),
                    servo_target(p, pwm[3], p.servo_dir_right))
        if self._flight:
            if position is None:
                position = (0.0, 0.0, -self._lowest - self._sag)
            vel = tuple(float(v) for v in velocity)
        else:
            position = self._rig_position(q)
            vel = (0.0, 0.0, 0.0)
        gust = self.wind.initial_state(self.rng)
        return PlantState(0.0, tuple(float(v) for v in position), vel, q,
                          tuple(float(v) for v in omega), tuple(float(v) for v in rotor_speed),
                          tuple(float(v) for v in tilt), tuple(float(v) for v in pwm), gust)

    def _rig_position(self, q):
        R = quat_to_matrix(*q)
        d = self._pivot
        return rotate(R, -d[0], -d[1], -d[2])

    # ------------------------------------------------------------------ step
    def step(self, state, pwm, dt):
        """Advance ``state`` by ``dt`` seconds under the command ``pwm`` (4 × µs); new state.

        Bad command values are held (NaN, inf) or clamped (out of range) and counted in
        :attr:`counts`.
        """
        p = self.params
        cmd = sanitize(pwm, state.pwm, p, self.counts)
        wl0, wr0 = state.rotor_speed
        gl0, gr0 = state.tilt
        tau = p.rotor_time_constant
        wl = motor_step(wl0, rotor_speed_target(p, cmd[0]), dt, tau)
        wr = motor_step(wr0, rotor_speed_target(p, cmd[1]), dt, tau)
        gl = servo_step(gl0, servo_target(p, cmd[2], p.servo_dir_left), dt, p)
        gr = servo_step(gr0, servo_target(p, cmd[3], p.servo_dir_right), dt, p)
        h0 = self._rotor_momentum(wl0, wr0, gl0, gr0)
        h1 = self._rotor_momentum(wl, wr, gl, gr)
        hdot = ((h1[0] - h0[0]) / dt, (h1[1] - h0[1]) / dt, (h1[2] - h0[2]) / dt)
        gust = state.gust
        if self.wind.turbulent:
            gust = self.wind.step(gust, dt, self._noise.take3())
        inp = self._inputs(wl, wr, gl, gr, hdot, self.wind.velocity(gust, state.t))
        y = [*state.position, *state.velocity, *state.quaternion, *state.omega]
        y = rk4(lambda s: self._deriv(s, inp), y, dt)
        q = quat_normalize(y[6], y[7], y[8], y[9])
        if self._flight:
            pos, vel = (y[0], y[1], y[2]), (y[3], y[4], y[5])
        else:
            pos, vel = self._rig_position(q), (0.0, 0.0, 0.0)
        return PlantState(state.t + dt, pos, vel, q, (y[10], y[11], y[12]), (wl, wr), (gl, gr),
                          cmd, gust, hdot)

    def _rotor_momentum(self, wl, wr, gl, gr):
        """Angular momentum of both rotors (body, N·m·s)."""
        p = self.params
        J = p.rotor_inertia
        hl = J * p.spin_left * wl
        hr = J * p.spin_right * wr
        return (hl * math.sin(gl) + hr * math.sin(gr), 0.0, hl * math.cos(gl) + hr * math.cos(gr))

    def _inputs(self, wl, wr, gl, gr, hdot, wind_world):
        """Everything the rigid-body derivative holds constant over one step."""
        p = self.params
        L, h = p.arm_length, p.rotor_height
        sl, cl, sr, cr = math.sin(gl), math.cos(gl), math.sin(gr), math.cos(gr)
        TL, TR = self._kT * wl * wl, self._kT * wr * wr
        QL, QR = self._kQ * wl * wl, self._kQ * wr * wr
        fx = TL * sl + TR * sr
        fz = TL * cl + TR * cr
        # r × F of both rotors + reaction torques −spin·Q·a − ḣ_r
        mx = L * (TL * cl - TR * cr) - p.spin_left * QL * sl - p.spin_right * QR * sr - hdot[0]
        my = h * (TL * sl + TR * sr) - hdot[1]
        mz = L * (TR * sr - TL * sl) - p.spin_left * QL * cl - p.spin_right * QR * cr - hdot[2]
        hr = self._rotor_momentum(wl, wr, gl, gr)
        return (fx, fz, mx, my, mz, hr, wind_world, wl, wr, sl, cl, sr, cr)

    def _deriv(self, y, inp):
        """Time derivative of y = [p(3), v(3), q(4), ω(3)]."""
        p = self.params
        fx, fz, mx, my, mz, hr, wind, wl, wr, sl, cl, sr, cr = inp
        qw, qx, qy, qz = y[6], y[7], y[8], y[9]
        wx, wy, wz = y[10], y[11], y[12]
        R = quat_to_matrix(qw, qx, qy, qz)
        d = self._pivot
        # velocity of the CoG relative to the air, body frame
        awx, awy, awz = rotate_t(R, wind[0], wind[1], wind[2])
        if self._flight:
            vbx, vby, vbz = rotate_t(R, y[3], y[4], y[5])
        else:
            vbx, vby, vbz = cross(wx, wy, wz, -d[0], -d[1], -d[2])
        vbx -= awx
        vby -= awy
        vbz -= awz
        Fx, Fy, Fz = fx, 0.0, fz
        Mx, My, Mz = mx, my, mz
        # body drag at the centre of pressure
        cp = p.centre_of_pressure
        ox, oy, oz = cross(wx, wy, wz, cp[0], cp[1], cp[2])
        ux, uy, uz = vbx + ox, vby + oy, vbz + oz
        speed = math.sqrt(ux * ux + uy * uy + uz * uz)
        if speed > 0.0:
            k = -0.5 * p.air_density * speed
            da = p.drag_area
            dfx, dfy, dfz = k * da[0] * ux, k * da[1] * uy, k * da[2] * uz
            tx, ty, tz = cross(cp[0], cp[1], cp[2], dfx, dfy, dfz)
            Fx += dfx
            Fy += dfy
            Fz += dfz
            Mx += tx
            My += ty
            Mz += tz
        # rotor drag (H-force) and blade flapping at each hub
        ch, cf = p.rotor_drag_coefficient, p.flapping_coefficient
        L, h = p.arm_length, p.rotor_height
        for ry, w_r, s_, c_ in ((L, wl, sl, cl), (-L, wr, sr, cr)):
            if w_r == 0.0:
                continue
            ox, oy, oz = cross(wx, wy, wz, 0.0, ry, h)
            ux, uy, uz = vbx + ox, vby + oy, vbz + oz
            along = ux * s_ + uz * c_
            px, py, pz = ux - along * s_, uy, uz - along * c_
            kf = -ch * w_r
            hfx, hfy, hfz = kf * px, kf * py, kf * pz
            tx, ty, tz = cross(0.0, ry, h, hfx, hfy, hfz)
            ax, ay, az = cross(s_, 0.0, c_, px, py, pz)
            km = -cf * w_r
            Fx += hfx
            Fy += hfy
            Fz += hfz
            Mx += tx + km * ax
            My += ty + km * ay
            Mz += tz + km * az
        I = self._I
        Lx = I[0] * wx + I[1] * wy + I[2] * wz + hr[0]
        Ly = I[3] * wx + I[4] * wy + I[5] * wz + hr[1]
        Lz = I[6] * wx + I[7] * wy + I[8] * wz + hr[2]
        gx, gy, gz = cross(wx, wy, wz, Lx, Ly, Lz)
        m = p.mass
        if self._flight:
            dvx, dvy, dvz = rotate(R, Fx / m, Fy / m, Fz / m)
            dvz -= self._g
            if y[2] < self._reach:
                cfx, cfy, cfz, ctx, cty, ctz = self._contact(y, R)
                dvx += cfx / m
                dvy += cfy / m
                dvz += cfz / m
                Mx += ctx
                My += cty
                Mz += ctz
            dpx, dpy, dpz = y[3], y[4], y[5]
        else:
            # moments about the pivot: τ_cg − d × (F + m·g_body), plus the rig's own torques
            gbx, gby, gbz = rotate_t(R, 0.0, 0.0, -m * self._g)
            tx, ty, tz = cross(d[0], d[1], d[2], Fx + gbx, Fy + gby, Fz + gbz)
            rig = rig_torque(p, (qw, qx, qy, qz), (wx, wy, wz))
            Mx += rig[0] - tx
            My += rig[1] - ty
            Mz += rig[2] - tz
            dpx = dpy = dpz = dvx = dvy = dvz = 0.0
        Mx -= gx
        My -= gy
        Mz -= gz
        Ii = self._Iinv
        dq = quat_derivative(qw, qx, qy, qz, wx, wy, wz)
        return [dpx, dpy, dpz, dvx, dvy, dvz, dq[0], dq[1], dq[2], dq[3],
                Ii[0] * Mx + Ii[1] * My + Ii[2] * Mz,
                Ii[3] * Mx + Ii[4] * My + Ii[5] * Mz,
                Ii[6] * Mx + Ii[7] * My + Ii[8] * Mz]

    def _contact(self, y, R):
        """Ground reaction (world force, body moment about the CoG) of the contact points below
        z = 0."""
        p = self.params
        k, c, mu = p.ground_stiffness, p.ground_damping, p.ground_friction
        wx, wy, wz = y[10], y[11], y[12]
        Fx = Fy = Fz = Mx = My = Mz = 0.0
        for f in self._feet:
            rx, ry, rz = rotate(R, f[0], f[1], f[2])
            z = y[2] + rz
            if z >= 0.0:
                continue
            ox, oy, oz = cross(wx, wy, wz, f[0], f[1], f[2])
            vx, vy, vz = rotate(R, ox, oy, oz)
            vx += y[3]
            vy += y[4]
            vz += y[5]
            fn = -k * z - c * vz
            if fn <= 0.0:
                continue
            vt = math.sqrt(vx * vx + vy * vy)
            ft = c * vt
            if ft > mu * fn:
                ft = mu * fn
            fx = -ft * vx / vt if vt > 0 else 0.0
            fy = -ft * vy / vt if vt > 0 else 0.0
            bx, by, bz = rotate_t(R, fx, fy, fn)
            tx, ty, tz = cross(f[0], f[1], f[2], bx, by, bz)
            Fx += fx
            Fy += fy
            Fz += fn
            Mx += tx
            My += ty
            Mz += tz
        return Fx, Fy, Fz, Mx, My, Mz

    # ---------------------------------------------------------------- output
    def _state_derivative(self, state):
        (wl, wr), (gl, gr) = state.rotor_speed, state.tilt
        inp = self._inputs(wl, wr, gl, gr, state.rotor_momentum_rate,
                           self.wind.velocity(state.gust, state.t))
        y = [*state.position, *state.velocity, *state.quaternion, *state.omega]
        return self._deriv(y, inp)

    def accelerations(self, state):
        """(CoG acceleration, world m/s²; angular acceleration ω̇, body rad/s²) at ``state``,
        with its actuator states and wind. In test-bed mode the first is (0, 0, 0): the rig
        holds the vehicle (the CoG's motion about the pivot shows in :meth:`ideal_imu`)."""
        dy = self._state_derivative(state)
        return (dy[3], dy[4], dy[5]), (dy[10], dy[11], dy[12])

    def ideal_imu(self, state):
        """True (specific force in base_link (m/s²), body rates (rad/s)) at ``state``, no noise.

        Specific force = acceleration of the CoG minus gravity, in the body frame: +g on z at
        rest. Evaluated with the actuator states and wind held in ``state``.
        """
        dy = self._state_derivative(state)
        R = quat_to_matrix(*state.quaternion)
        wx, wy, wz = state.omega
        if self._flight:
            ax, ay, az = dy[3], dy[4], dy[5] + self._g
            f = rotate_t(R, ax, ay, az)
        else:
            d = self._pivot
            ex, ey, ez = cross(dy[10], dy[11], dy[12], -d[0], -d[1], -d[2])
            cx, cy, cz = cross(wx, wy, wz, *cross(wx, wy, wz, -d[0], -d[1], -d[2]))
            gx, gy, gz = rotate_t(R, 0.0, 0.0, self._g)
            f = (ex + cx + gx, ey + cy + gy, ez + cz + gz)
        return f, (wx, wy, wz)

    def thrusts(self, state):
        """(T_left, T_right) in N of ``state``'s rotor speeds."""
        wl, wr = state.rotor_speed
        return self._kT * wl * wl, self._kT * wr * wr

    def wind_velocity(self, state):
        """Air velocity (m/s, world) of ``state``."""
        return self.wind.velocity(state.gust, state.t)

    @staticmethod
    def rpy(state):
        """ZYX Euler angles (roll, pitch, yaw) in rad of ``state`` (FLU signs)."""
        return quat_to_rpy(*state.quaternion)


class _NormalBlock:
    """Standard normals drawn from ``rng`` in blocks (one numpy call per 3000 values)."""

    def __init__(self, rng, size=3000):
        self._rng = rng
        self._size = size
        self._buf = []
        self._i = 0

    def take3(self):
        if self._i + 3 > len(self._buf):
            self._buf = self._rng.standard_normal(self._size).tolist()
            self._i = 0
        i = self._i
        self._i = i + 3
        return self._buf[i:i + 3]
