"""The bicopter plant, compiled: actuators, wind, rigid body (RK4), rig or ground contact.

Kernels (:mod:`.jit`) on the explicit arrays of :mod:`.layout`: a state ``x`` (NX,) and a
parameter array ``p`` (NP,). Conventions, equations and the order of operations are those of
:mod:`.plant`, whose :class:`~bicopter_sim.plant.Plant` is the Python face of these kernels. The
random numbers come in as an array of standard normals ``noise`` with a read index, so the
numpy ``Generator`` streams stay in Python and the results equal the interpreted code's.
"""

import math

from .actuators import (lag_decay, motor_step, rotor_speed_target, sanitize_channel, servo_step,
                        servo_target)
from bicopter_common.jit import kernel
from .layout import (P_ARM, P_COP, P_CONTACTS, P_DRAG_AREA, P_ESC_MAX, P_ESC_MIN, P_FLAPPING,
                     P_FLIGHT, P_GRAVITY, P_GROUND_C, P_GROUND_K, P_GROUND_MU, P_HEIGHT,
                     P_INERTIA, P_INERTIA_INV, P_KQ, P_KT, P_MASS, P_MAX_SPEED, P_N_CONTACTS,
                     P_PIVOT, P_REACH, P_RHO, P_ROTOR_DRAG, P_ROTOR_J, P_ROTOR_TAU,
                     P_SERVO_CENTER, P_SERVO_DEADBAND, P_SERVO_DIR_L, P_SERVO_DIR_R, P_SERVO_MAX,
                     P_SERVO_MIN, P_SERVO_RANGE, P_SERVO_RATE, P_SERVO_TAU, P_SERVO_US_PER_RAD,
                     P_SPIN_L, P_SPIN_R, P_WIND_COS, P_WIND_INTENSITY, P_WIND_LENGTH,
                     P_WIND_ONSET, P_WIND_SIN, P_WIND_SPEED, P_WIND_TURBULENT, X_GUST, X_HDOT,
                     X_OMEGA, X_POS, X_PWM, X_QUAT, X_ROTOR, X_T, X_TILT, X_VEL)
from .layout import P_GUST_AXIAL, P_GUST_EDGEWISE, P_JET, P_JET_MEAN, P_JET_SIGMA, X_JET
from bicopter_common.rotations import quat_normalize, quat_to_matrix, rotate, rotate_t

from .rigid_body import cross, quat_derivative
from .testbed import rig_torque
from .wind import air_velocity, dryden_advance, dryden_coefficients


@kernel
def sanitize(p, x, c0, c1, c2, c3):
    """The command the hardware acts on: (4 pulses µs, nonfinite count, clamped count).

    NaN/inf keeps the channel's last applied pulse (in ``x``); outside the ESC or servo range is
    clamped (:func:`~bicopter_sim.actuators.sanitize_channel`).
    """
    lo_m, hi_m, lo_s, hi_s = p[P_ESC_MIN], p[P_ESC_MAX], p[P_SERVO_MIN], p[P_SERVO_MAX]
    m0, n0, k0 = sanitize_channel(c0, x[X_PWM], lo_m, hi_m)
    m1, n1, k1 = sanitize_channel(c1, x[X_PWM + 1], lo_m, hi_m)
    s0, n2, k2 = sanitize_channel(c2, x[X_PWM + 2], lo_s, hi_s)
    s1, n3, k3 = sanitize_channel(c3, x[X_PWM + 3], lo_s, hi_s)
    return m0, m1, s0, s1, n0 + n1 + n2 + n3, k0 + k1 + k2 + k3


@kernel
def tilt_trig(gl, gr):
    """(sin γ_L, cos γ_L, sin γ_R, cos γ_R) of the tilts (rad): computed once per tilt state."""
    return math.sin(gl), math.cos(gl), math.sin(gr), math.cos(gr)


@kernel
def rotor_momentum(p, wl, wr, trig):
    """Angular momentum of both rotors (body, N·m·s) at speeds (rad/s) and :func:`tilt_trig`."""
    sl, cl, sr, cr = trig
    J = p[P_ROTOR_J]
    hl = J * p[P_SPIN_L] * wl
    hr = J * p[P_SPIN_R] * wr
    return (hl * sl + hr * sr, 0.0, hl * cl + hr * cr)


@kernel
def jet_thrust(p, ud, wd, wl, wr, t):
    """(ΔT_left, ΔT_right) (N): the rotors' thrust response to the fan jet's span-differential
    gusts ``ud`` (along-wind) and ``wd`` (upward) (m/s) and its mean speed difference, at rotor
    speeds ``wl``, ``wr`` (rad/s): the left hub sees +, the right hub −, each rotor's response
    ω·(k_edgewise·Δu + k_axial·Δw). Zero without the jet or before the fan's onset."""
    if p[P_JET] == 0.0 or t < p[P_WIND_ONSET]:
        return 0.0, 0.0
    g = p[P_GUST_EDGEWISE] * (p[P_JET_MEAN] + ud) + p[P_GUST_AXIAL] * wd
    return wl * g, -wr * g


@kernel
def inputs(p, wl, wr, trig, hd0, hd1, hd2, dtl, dtr):
    """Everything the rigid-body derivative holds constant over one step: rotor force (x, z),
    moments, rotor momentum, rotor speeds and tilt sines/cosines (a 14-tuple); ``trig`` =
    :func:`tilt_trig` of the tilts; ``dtl``, ``dtr`` (N): the thrust the wind adds to each rotor
    (:func:`jet_thrust`)."""
    L, h = p[P_ARM], p[P_HEIGHT]
    kT, kQ = p[P_KT], p[P_KQ]
    spl, spr = p[P_SPIN_L], p[P_SPIN_R]
    sl, cl, sr, cr = trig
    TL, TR = kT * wl * wl + dtl, kT * wr * wr + dtr
    QL, QR = kQ * wl * wl, kQ * wr * wr
    fx = TL * sl + TR * sr
    fz = TL * cl + TR * cr
    # r × F of both rotors + reaction torques −spin·Q·a − ḣ_r
    mx = L * (TL * cl - TR * cr) - spl * QL * sl - spr * QR * sr - hd0
    my = h * (TL * sl + TR * sr) - hd1
    mz = L * (TR * sr - TL * sl) - spl * QL * cl - spr * QR * cr - hd2
    hr0, hr1, hr2 = rotor_momentum(p, wl, wr, trig)
    return (fx, fz, mx, my, mz, hr0, hr1, hr2, wl, wr, sl, cl, sr, cr)


@kernel
def wind_at(p, gust0, gust1, gust2, gust3, gust4, t):
    """Air velocity (m/s, world) of the turbulence state at sim time ``t`` (still air before the
    fan's onset)."""
    if t < p[P_WIND_ONSET]:
        return (0.0, 0.0, 0.0)
    return air_velocity(gust0, gust1, gust2, gust3, gust4, p[P_WIND_SPEED], p[P_WIND_COS],
                        p[P_WIND_SIN])


@kernel
def _hub(p, ry, w_r, s_, c_, wx, wy, wz, vbx, vby, vbz):
    """Rotor drag (H-force, body N) and its moment plus blade flapping (body N·m) of the hub at
    (0, ry, h)."""
    h = p[P_HEIGHT]
    ox, oy, oz = cross(wx, wy, wz, 0.0, ry, h)
    ux, uy, uz = vbx + ox, vby + oy, vbz + oz
    along = ux * s_ + uz * c_
    px, py, pz = ux - along * s_, uy, uz - along * c_
    kf = -p[P_ROTOR_DRAG] * w_r
    hfx, hfy, hfz = kf * px, kf * py, kf * pz
    tx, ty, tz = cross(0.0, ry, h, hfx, hfy, hfz)
    ax, ay, az = cross(s_, 0.0, c_, px, py, pz)
    km = -p[P_FLAPPING] * w_r
    return hfx, hfy, hfz, tx + km * ax, ty + km * ay, tz + km * az


@kernel
def contact(p, y, R):
    """Ground reaction (world force, body moment about the CoG) of the contact points below
    z = 0, for the 13-state ``y`` and its rotation matrix ``R``."""
    k, c, mu = p[P_GROUND_K], p[P_GROUND_C], p[P_GROUND_MU]
    wx, wy, wz = y[10], y[11], y[12]
    Fx = Fy = Fz = Mx = My = Mz = 0.0
    for j in range(int(p[P_N_CONTACTS])):
        o = P_CONTACTS + 3 * j
        f0, f1, f2 = p[o], p[o + 1], p[o + 2]
        rx, ry, rz = rotate(R, f0, f1, f2)
        z = y[2] + rz
        if z >= 0.0:
            continue
        ox, oy, oz = cross(wx, wy, wz, f0, f1, f2)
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
        tx, ty, tz = cross(f0, f1, f2, bx, by, bz)
        Fx += fx
        Fy += fy
        Fz += fn
        Mx += tx
        My += ty
        Mz += tz
    return Fx, Fy, Fz, Mx, My, Mz


@kernel
def rig_of(p, y):
    """The rig's friction and end-stop torques (body N·m) at the 13-state ``y`` (zeros in
    flight): they depend on the state alone, so a state's value serves every derivative there."""
    if p[P_FLIGHT] != 0.0:
        return (0.0, 0.0, 0.0)
    return rig_torque(p, y[6], y[7], y[8], y[9], y[10], y[11], y[12])


@kernel
def deriv(p, y, inp, wind):
    """Time derivative of the 13-tuple y = [p(3), v(3), q(4), ω(3)] under the held ``inp``
    (:func:`inputs`) and air velocity ``wind`` (world m/s)."""
    return deriv_rig(p, y, inp, wind, rig_of(p, y))


@kernel
def deriv_rig(p, y, inp, wind, rig):
    """:func:`deriv` with the rig torques at ``y`` given (``rig`` = :func:`rig_of` (p, y))."""
    fx, fz, mx, my, mz, hr0, hr1, hr2, wl, wr, sl, cl, sr, cr = inp
    qw, qx, qy, qz = y[6], y[7], y[8], y[9]
    wx, wy, wz = y[10], y[11], y[12]
    R = quat_to_matrix(qw, qx, qy, qz)
    flight = p[P_FLIGHT] != 0.0
    d0, d1, d2 = p[P_PIVOT], p[P_PIVOT + 1], p[P_PIVOT + 2]
    # velocity of the CoG relative to the air, body frame
    awx, awy, awz = rotate_t(R, wind[0], wind[1], wind[2])
    if flight:
        vbx, vby, vbz = rotate_t(R, y[3], y[4], y[5])
    else:
        vbx, vby, vbz = cross(wx, wy, wz, -d0, -d1, -d2)
    vbx -= awx
    vby -= awy
    vbz -= awz
    Fx, Fy, Fz = fx, 0.0, fz
    Mx, My, Mz = mx, my, mz
    # body drag at the centre of pressure
    cp0, cp1, cp2 = p[P_COP], p[P_COP + 1], p[P_COP + 2]
    ox, oy, oz = cross(wx, wy, wz, cp0, cp1, cp2)
    ux, uy, uz = vbx + ox, vby + oy, vbz + oz
    speed = math.sqrt(ux * ux + uy * uy + uz * uz)
    if speed > 0.0:
        k = -0.5 * p[P_RHO] * speed
        dfx = k * p[P_DRAG_AREA] * ux
        dfy = k * p[P_DRAG_AREA + 1] * uy
        dfz = k * p[P_DRAG_AREA + 2] * uz
        tx, ty, tz = cross(cp0, cp1, cp2, dfx, dfy, dfz)
        Fx += dfx
        Fy += dfy
        Fz += dfz
        Mx += tx
        My += ty
        Mz += tz
    # rotor drag (H-force) and blade flapping at each hub
    L = p[P_ARM]
    if wl != 0.0:
        hfx, hfy, hfz, tx, ty, tz = _hub(p, L, wl, sl, cl, wx, wy, wz, vbx, vby, vbz)
        Fx += hfx
        Fy += hfy
        Fz += hfz
        Mx += tx
        My += ty
        Mz += tz
    if wr != 0.0:
        hfx, hfy, hfz, tx, ty, tz = _hub(p, -L, wr, sr, cr, wx, wy, wz, vbx, vby, vbz)
        Fx += hfx
        Fy += hfy
        Fz += hfz
        Mx += tx
        My += ty
        Mz += tz
    I0 = P_INERTIA
    Lx = p[I0] * wx + p[I0 + 1] * wy + p[I0 + 2] * wz + hr0
    Ly = p[I0 + 3] * wx + p[I0 + 4] * wy + p[I0 + 5] * wz + hr1
    Lz = p[I0 + 6] * wx + p[I0 + 7] * wy + p[I0 + 8] * wz + hr2
    gx, gy, gz = cross(wx, wy, wz, Lx, Ly, Lz)
    m, g = p[P_MASS], p[P_GRAVITY]
    if flight:
        dvx, dvy, dvz = rotate(R, Fx / m, Fy / m, Fz / m)
        dvz -= g
        if y[2] < p[P_REACH]:
            cfx, cfy, cfz, ctx, cty, ctz = contact(p, y, R)
            dvx += cfx / m
            dvy += cfy / m
            dvz += cfz / m
            Mx += ctx
            My += cty
            Mz += ctz
        dpx, dpy, dpz = y[3], y[4], y[5]
    else:
        # moments about the pivot: τ_cg − d × (F + m·g_body), plus the rig's own torques
        gbx, gby, gbz = rotate_t(R, 0.0, 0.0, -m * g)
        tx, ty, tz = cross(d0, d1, d2, Fx + gbx, Fy + gby, Fz + gbz)
        r0, r1, r2 = rig
        Mx += r0 - tx
        My += r1 - ty
        Mz += r2 - tz
        dpx = dpy = dpz = dvx = dvy = dvz = 0.0
    Mx -= gx
    My -= gy
    Mz -= gz
    J0 = P_INERTIA_INV
    dq0, dq1, dq2, dq3 = quat_derivative(qw, qx, qy, qz, wx, wy, wz)
    return (dpx, dpy, dpz, dvx, dvy, dvz, dq0, dq1, dq2, dq3,
            p[J0] * Mx + p[J0 + 1] * My + p[J0 + 2] * Mz,
            p[J0 + 3] * Mx + p[J0 + 4] * My + p[J0 + 5] * Mz,
            p[J0 + 6] * Mx + p[J0 + 7] * My + p[J0 + 8] * Mz)


@kernel
def _axpy(y, c, k):
    """y + c·k for 13-tuples."""
    return (y[0] + c * k[0], y[1] + c * k[1], y[2] + c * k[2], y[3] + c * k[3],
            y[4] + c * k[4], y[5] + c * k[5], y[6] + c * k[6], y[7] + c * k[7],
            y[8] + c * k[8], y[9] + c * k[9], y[10] + c * k[10], y[11] + c * k[11],
            y[12] + c * k[12])


@kernel
def _rk4_sum(y, h6, a, b, c, d):
    """y + h/6·(k1 + 2(k2 + k3) + k4) for 13-tuples."""
    return (y[0] + h6 * (a[0] + 2.0 * (b[0] + c[0]) + d[0]),
            y[1] + h6 * (a[1] + 2.0 * (b[1] + c[1]) + d[1]),
            y[2] + h6 * (a[2] + 2.0 * (b[2] + c[2]) + d[2]),
            y[3] + h6 * (a[3] + 2.0 * (b[3] + c[3]) + d[3]),
            y[4] + h6 * (a[4] + 2.0 * (b[4] + c[4]) + d[4]),
            y[5] + h6 * (a[5] + 2.0 * (b[5] + c[5]) + d[5]),
            y[6] + h6 * (a[6] + 2.0 * (b[6] + c[6]) + d[6]),
            y[7] + h6 * (a[7] + 2.0 * (b[7] + c[7]) + d[7]),
            y[8] + h6 * (a[8] + 2.0 * (b[8] + c[8]) + d[8]),
            y[9] + h6 * (a[9] + 2.0 * (b[9] + c[9]) + d[9]),
            y[10] + h6 * (a[10] + 2.0 * (b[10] + c[10]) + d[10]),
            y[11] + h6 * (a[11] + 2.0 * (b[11] + c[11]) + d[11]),
            y[12] + h6 * (a[12] + 2.0 * (b[12] + c[12]) + d[12]))


@kernel
def rk4(p, y, inp, wind, h, rig):
    """One classical Runge–Kutta step of the 13-state ``y`` over ``h`` seconds; ``rig`` =
    :func:`rig_of` (p, y)."""
    k1 = deriv_rig(p, y, inp, wind, rig)
    k2 = deriv(p, _axpy(y, 0.5 * h, k1), inp, wind)
    k3 = deriv(p, _axpy(y, 0.5 * h, k2), inp, wind)
    k4 = deriv(p, _axpy(y, h, k3), inp, wind)
    return _rk4_sum(y, h / 6.0, k1, k2, k3, k4)


@kernel
def body(x):
    """The rigid-body part of the state ``x`` as a 13-tuple [p, v, q, ω]."""
    return (x[X_POS], x[X_POS + 1], x[X_POS + 2], x[X_VEL], x[X_VEL + 1], x[X_VEL + 2],
            x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3],
            x[X_OMEGA], x[X_OMEGA + 1], x[X_OMEGA + 2])


@kernel
def step(x, p, m0, m1, s0, s1, dt, noise, i, out):
    """Advance the state ``x`` by ``dt`` seconds under the sanitised command (m0, m1, s0, s1)
    (µs) into ``out`` (may be ``x`` itself). Turbulent wind reads three standard normals from
    ``noise[i:]``. Returns the next read index.

    Order: actuators (motor lag, servo) advance by dt, the turbulence advances by dt; then the
    rigid body takes one RK4 step with those actuator states and that wind held.
    """
    trig = tilt_trig(x[X_TILT], x[X_TILT + 1])
    i, _, _ = advance(x, p, m0, m1, s0, s1, dt, step_coefficients(p, dt), noise, i, out, trig,
                      rig_of(p, body(x)))
    return i


@kernel
def step_coefficients(p, dt):
    """What a :func:`step` of ``dt`` seconds needs of the parameters alone: the rotor and servo
    :func:`lag_decay` and the :func:`~bicopter_sim.wind.dryden_coefficients` (the same for every
    step of that dt, none for the wind in still air: the period kernel computes them once per
    period)."""
    gust = (0.0, 0.0, 1.0, 0.0)
    if p[P_WIND_TURBULENT] != 0.0:
        gust = dryden_coefficients(p[P_WIND_SPEED], p[P_WIND_INTENSITY], p[P_WIND_LENGTH], dt)
    return lag_decay(dt, p[P_ROTOR_TAU]), lag_decay(dt, p[P_SERVO_TAU]), gust


@kernel
def advance(x, p, m0, m1, s0, s1, dt, coefficients, noise, i, out, trig0, rig0):
    """:func:`step` given what is known already: ``coefficients`` = :func:`step_coefficients`
    (p, dt), ``trig0`` = :func:`tilt_trig` of the tilts of ``x`` and ``rig0`` = :func:`rig_of`
    its rigid-body state (the period kernel carries both from substep to substep instead of
    computing them again). Returns (next noise index, the :func:`inputs` held over the step,
    :func:`tilt_trig` of the new tilts)."""
    wl0, wr0 = x[X_ROTOR], x[X_ROTOR + 1]
    gl0, gr0 = x[X_TILT], x[X_TILT + 1]
    decay, sdecay, gust = coefficients
    lo, hi, top = p[P_ESC_MIN], p[P_ESC_MAX], p[P_MAX_SPEED]
    wl = motor_step(wl0, rotor_speed_target(m0, lo, hi, top), decay)
    wr = motor_step(wr0, rotor_speed_target(m1, lo, hi, top), decay)
    cen, upr, rng = p[P_SERVO_CENTER], p[P_SERVO_US_PER_RAD], p[P_SERVO_RANGE]
    band, rate = p[P_SERVO_DEADBAND], p[P_SERVO_RATE]
    gl = servo_step(gl0, servo_target(s0, p[P_SERVO_DIR_L], cen, upr, rng), dt, band, upr,
                    sdecay, rate)
    gr = servo_step(gr0, servo_target(s1, p[P_SERVO_DIR_R], cen, upr, rng), dt, band, upr,
                    sdecay, rate)
    trig = trig0 if (gl == gl0 and gr == gr0) else tilt_trig(gl, gr)
    h0 = rotor_momentum(p, wl0, wr0, trig0)
    h1 = rotor_momentum(p, wl, wr, trig)
    hd0, hd1, hd2 = (h1[0] - h0[0]) / dt, (h1[1] - h0[1]) / dt, (h1[2] - h0[2]) / dt
    u, av, bv, aw, bw = (x[X_GUST], x[X_GUST + 1], x[X_GUST + 2], x[X_GUST + 3],
                         x[X_GUST + 4])
    ud, wd = x[X_JET], x[X_JET + 1]
    if p[P_WIND_TURBULENT] != 0.0:
        u, av, bv, aw, bw = dryden_advance(u, av, bv, aw, bw, gust, noise[i], noise[i + 1],
                                           noise[i + 2])
        i += 3
        if p[P_JET] != 0.0:  # the along-wind Dryden decay and kick, with the jet's σ
            phi, kick = gust[2], gust[3] * p[P_JET_SIGMA]
            ud = phi * ud + kick * noise[i]
            wd = phi * wd + kick * noise[i + 1]
            i += 2
    t = x[X_T]
    dtl, dtr = jet_thrust(p, ud, wd, wl, wr, t)
    inp = inputs(p, wl, wr, trig, hd0, hd1, hd2, dtl, dtr)
    y = rk4(p, body(x), inp, wind_at(p, u, av, bv, aw, bw, t), dt, rig0)
    qw, qx, qy, qz = quat_normalize(y[6], y[7], y[8], y[9])
    out[X_T] = t + dt
    if p[P_FLIGHT] != 0.0:
        for j in range(3):
            out[X_POS + j] = y[j]
            out[X_VEL + j] = y[3 + j]
    else:
        R = quat_to_matrix(qw, qx, qy, qz)
        out[X_POS], out[X_POS + 1], out[X_POS + 2] = rotate(R, -p[P_PIVOT], -p[P_PIVOT + 1],
                                                            -p[P_PIVOT + 2])
        out[X_VEL] = out[X_VEL + 1] = out[X_VEL + 2] = 0.0
    out[X_QUAT], out[X_QUAT + 1], out[X_QUAT + 2], out[X_QUAT + 3] = qw, qx, qy, qz
    out[X_OMEGA], out[X_OMEGA + 1], out[X_OMEGA + 2] = y[10], y[11], y[12]
    out[X_ROTOR], out[X_ROTOR + 1] = wl, wr
    out[X_TILT], out[X_TILT + 1] = gl, gr
    out[X_PWM], out[X_PWM + 1], out[X_PWM + 2], out[X_PWM + 3] = m0, m1, s0, s1
    out[X_GUST], out[X_GUST + 1], out[X_GUST + 2] = u, av, bv
    out[X_GUST + 3], out[X_GUST + 4] = aw, bw
    out[X_HDOT], out[X_HDOT + 1], out[X_HDOT + 2] = hd0, hd1, hd2
    out[X_JET], out[X_JET + 1] = ud, wd
    return i, inp, trig


@kernel
def step_command(x, p, cmd, dt, noise, i, out):
    """:func:`sanitize` the 4-tuple ``cmd`` (µs) against ``x``, then :func:`step`.
    Returns (next noise index, nonfinite count, clamped count)."""
    m0, m1, s0, s1, bad, clamped = sanitize(p, x, cmd[0], cmd[1], cmd[2], cmd[3])
    i = step(x, p, m0, m1, s0, s1, dt, noise, i, out)
    return i, bad, clamped


@kernel
def held_inputs(x, p):
    """The :func:`inputs` stored in the state ``x`` (its actuator states, ḣ_r and jet gusts)."""
    wl, wr = x[X_ROTOR], x[X_ROTOR + 1]
    dtl, dtr = jet_thrust(p, x[X_JET], x[X_JET + 1], wl, wr, x[X_T] - 1e-12)
    return inputs(p, wl, wr, tilt_trig(x[X_TILT], x[X_TILT + 1]), x[X_HDOT], x[X_HDOT + 1],
                  x[X_HDOT + 2], dtl, dtr)


@kernel
def state_derivative(x, p):
    """The 13-state derivative at ``x`` with its actuator states, ḣ_r and wind held."""
    y = body(x)
    return _derivative_at(x, p, y, held_inputs(x, p), rig_of(p, y))


@kernel
def _derivative_at(x, p, y, inp, rig):
    wind = wind_at(p, x[X_GUST], x[X_GUST + 1], x[X_GUST + 2], x[X_GUST + 3], x[X_GUST + 4],
                   x[X_T])
    return deriv_rig(p, y, inp, wind, rig)


@kernel
def ideal_imu(x, p):
    """True (specific force in base_link (m/s²), body rates (rad/s)) at ``x``: a 6-tuple.

    Specific force = acceleration of the CoG minus gravity, in the body frame: +g on z at rest.
    """
    y = body(x)
    return ideal_imu_given(x, p, held_inputs(x, p), rig_of(p, y))


@kernel
def ideal_imu_given(x, p, inp, rig):
    """:func:`ideal_imu` with ``inp`` = :func:`held_inputs` (x, p) and ``rig`` = :func:`rig_of`
    known (right after :func:`advance`, which returns the first)."""
    dy = _derivative_at(x, p, body(x), inp, rig)
    R = quat_to_matrix(x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3])
    wx, wy, wz = x[X_OMEGA], x[X_OMEGA + 1], x[X_OMEGA + 2]
    g = p[P_GRAVITY]
    if p[P_FLIGHT] != 0.0:
        f0, f1, f2 = rotate_t(R, dy[3], dy[4], dy[5] + g)
    else:
        d0, d1, d2 = -p[P_PIVOT], -p[P_PIVOT + 1], -p[P_PIVOT + 2]
        ex, ey, ez = cross(dy[10], dy[11], dy[12], d0, d1, d2)
        c0, c1, c2 = cross(wx, wy, wz, d0, d1, d2)
        cx, cy, cz = cross(wx, wy, wz, c0, c1, c2)
        gx, gy, gz = rotate_t(R, 0.0, 0.0, g)
        f0, f1, f2 = ex + cx + gx, ey + cy + gy, ez + cz + gz
    return f0, f1, f2, wx, wy, wz
