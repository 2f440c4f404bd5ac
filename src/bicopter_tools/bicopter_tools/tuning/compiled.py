"""The whole attitude loop compiled: backend ``compiled`` of the loop-evaluation interface.

One IMU period of one vehicle is :func:`loop_period`, in the order of the lockstep graph and of
``bicopter_tools.closed_loop.run``: the command computed from sample k (held back
``delay_steps`` more periods) drives the plant during period k+1 — 4 RK4 substeps of the plant
with the MPU6050 fed at each, the chip read — then the attitude source (the attitude_estimator
node's core, or the truth), the three PID cores through the ``pid`` node's channel rules
(``bicopter_control.pid_channel.channel_step``), the BI mixer core. Every step is the kernel the
nodes and the Python classes run (``bicopter_sim.period_kernel``, ``bicopter_estimation.
estimator_kernel``, ``bicopter_control.pid_channel`` / ``mixer`` / ``altitude``): nothing is a copy.

:func:`fleet_loop` runs V vehicles (any mix of seeds, winds, perturbed vehicles and sensors, gain
sets) for a chunk of periods in one call, vehicle after vehicle, and accumulates what
:class:`~.evaluation.RunMetrics` needs as it goes (sums of squares over the measuring window,
largest angle, saturated samples, command activity, finiteness), keeping only the window's true
roll and pitch for the oscillation measure. :class:`CompiledLoop` builds the arrays from
``(GainSet, Scenario)`` pairs — through the same ``SimulatedBicopter``, ``AttitudeEstimator``,
PID, mixer and altitude-hold objects the ``python`` backend uses — and turns the sums into
``RunMetrics``.

Against the ``python`` backend (``closed_loop.run`` + ``metrics_of``): the trajectories are the
same to the last bit; the metrics differ only in summation order (sequential sums here, numpy's
pairwise sums and ``np.convolve`` there), a few units in the 15th digit.
"""

import math
import time

import numpy as np

from bicopter_common.jit import kernel
from bicopter_common.rotations import quat_tilt, quat_to_rpy

from bicopter_control.altitude import altitude_update
from bicopter_control.mixer import mix_kernel
from bicopter_control.pid_channel import channel_step
from bicopter_estimation import estimator_kernel as EK
from bicopter_sim.layout import X_OMEGA, X_POS, X_QUAT, X_VEL
from bicopter_sim.period_kernel import period

from .evaluation import DIVERGED_DEG, OSCILLATION_WINDOW_S, RunMetrics

MAX_DELAY = 16  # extra periods a command may be held back
CHUNK = 256  # periods per kernel call (the random numbers are drawn between calls)

# -- per-vehicle settings (float64) ------------------------------------------------------------
(C_THROTTLE, C_ARM_AFTER, C_ESTIMATOR, C_MEASURE_FROM, C_MEASURE_TO, C_ALTITUDE_HOLD,
 C_ALTITUDE, C_ALT_KP, C_ALT_KI, C_ALT_KD, C_ALT_HOVER, C_ALT_I_LIMIT, C_ALT_MIN, C_ALT_MAX,
 C_TEXTBOOK, C_DELAY, C_OUT_LIMIT) = range(17)
NC = C_OUT_LIMIT + 3  # out_limit per axis
# -- per-vehicle loop state and sums (float64) -------------------------------------------------
L_CMD = 0                       # the command to apply next (4)
L_QUEUE = 4                     # commands held back (4 × MAX_DELAY)
L_HEAD = L_QUEUE + 4 * MAX_DELAY
L_K = L_HEAD + 1                # periods run
L_ALT_I = L_K + 1               # the altitude hold's I term
L_PREV_CMD = L_ALT_I + 1        # the previous command in the window (4)
L_N = L_PREV_CMD + 4            # samples in the window so far
L_EST2 = L_N + 1                # Σ estimate² roll, pitch
L_TRUE2 = L_EST2 + 2            # Σ truth² roll, pitch
L_MAX_ABS = L_TRUE2 + 2         # max |true roll or pitch| (rad)
L_SATURATED = L_MAX_ABS + 1     # samples with a motor or servo clipped
L_ACTIVITY = L_SATURATED + 1    # Σ |Δ command|
L_NONFINITE = L_ACTIVITY + 1    # 1.0 once a truth or estimate value was not finite
NL = L_NONFINITE + 1


@kernel
def loop_period(x, p, s, q, ei, ef, ws, wg, ts, tg, cs, cp, mx, c, lo, window, imu_period,
                substeps, pnoise, pi, snoise, si, truth, reading):
    """One period of one vehicle (module docstring), in place on its arrays: plant ``x``/``p``,
    sensor ``s``/``q``, estimator ``ei``/``ef``, MultiWii PIDs ``ws``/``wg`` (3, NW)/(3, NWG) or
    textbook ``ts``/``tg`` (3, NT)/(3, NTG), their channels ``cs``/``cp`` (3, NCS)/(3, NCP),
    mixer limits ``mx``, settings ``c`` (NC,), loop
    state ``lo`` (NL,), the window's true roll/pitch ``window`` (n, 2). Returns the noise read
    indices."""
    # the command of the previous sample, held back C_DELAY periods
    delay = int(c[C_DELAY])
    if delay > 0:
        h = int(lo[L_HEAD])
        o = L_QUEUE + 4 * h
        a0, a1, a2, a3 = lo[o], lo[o + 1], lo[o + 2], lo[o + 3]
        lo[o], lo[o + 1], lo[o + 2], lo[o + 3] = (lo[L_CMD], lo[L_CMD + 1], lo[L_CMD + 2],
                                                  lo[L_CMD + 3])
        lo[L_HEAD] = (h + 1) % delay
    else:
        a0, a1, a2, a3 = lo[L_CMD], lo[L_CMD + 1], lo[L_CMD + 2], lo[L_CMD + 3]
    dt = imu_period / substeps
    pi, si, _, _ = period(x, p, s, q, a0, a1, a2, a3, dt, substeps, pnoise, pi, snoise, si,
                          truth, reading)
    k = int(lo[L_K]) + 1
    lo[L_K] = k
    t = k * imu_period
    tr, tp, ty = quat_to_rpy(x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3])

    # attitude source
    if c[C_ESTIMATOR] != 0.0:
        EK.process(ei, ef, round(t * 1e9), reading[3], reading[4], reading[5], reading[0],
                   reading[1], reading[2])
        er, ep, ey = quat_to_rpy(ef[EK.O_Q], ef[EK.O_Q + 1], ef[EK.O_Q + 2], ef[EK.O_Q + 3])
        wr, wp, wy = ef[EK.O_RATES], ef[EK.O_RATES + 1], ef[EK.O_RATES + 2]
    else:
        er, ep, ey = tr, tp, ty
        wr, wp, wy = x[X_OMEGA], x[X_OMEGA + 1], x[X_OMEGA + 2]

    # throttle: constant (test bed) or the altitude hold on the true height (flight)
    thr = c[C_THROTTLE]
    if c[C_ALTITUDE_HOLD] != 0.0:
        thr = c[C_ALT_HOVER]
        if t >= c[C_ARM_AFTER]:
            tilt = quat_tilt(x[X_QUAT], x[X_QUAT + 1], x[X_QUAT + 2], x[X_QUAT + 3])
            thr, lo[L_ALT_I] = altitude_update(
                lo[L_ALT_I], c[C_ALT_KP], c[C_ALT_KI], c[C_ALT_KD], c[C_ALT_HOVER],
                c[C_ALT_I_LIMIT], c[C_ALT_MIN], c[C_ALT_MAX], c[C_ALTITUDE], x[X_POS + 2],
                x[X_VEL + 2], tilt, imu_period)

    # PIDs against the zero setpoint (a refused sample gives 0 µs, as in closed_loop.run), the
    # mixer
    stamp = round(t * 1e9)
    u0 = channel_step(cs[0], cp[0], ws[0], wg[0], ts[0], tg[0], c[C_OUT_LIMIT], er, 0.0, wr,
                      stamp, True, thr)[3]
    u1 = channel_step(cs[1], cp[1], ws[1], wg[1], ts[1], tg[1], c[C_OUT_LIMIT + 1], ep, 0.0, wp,
                      stamp, True, thr)[3]
    u2 = channel_step(cs[2], cp[2], ws[2], wg[2], ts[2], tg[2], c[C_OUT_LIMIT + 2], ey, 0.0, wy,
                      stamp, True, thr)[3]
    m0, m1, m2, m3, motor_sat, servo_sat, _ = mix_kernel(mx, thr, u0, u1, u2,
                                                         t >= c[C_ARM_AFTER], False, 0.0)
    lo[L_CMD], lo[L_CMD + 1], lo[L_CMD + 2], lo[L_CMD + 3] = m0, m1, m2, m3

    # the metrics' sums
    if not (math.isfinite(tr) and math.isfinite(tp) and math.isfinite(ty) and math.isfinite(er)
            and math.isfinite(ep) and math.isfinite(ey)):
        lo[L_NONFINITE] = 1.0
    if c[C_MEASURE_FROM] <= t <= c[C_MEASURE_TO]:
        n = int(lo[L_N])
        lo[L_EST2] += er * er
        lo[L_EST2 + 1] += ep * ep
        lo[L_TRUE2] += tr * tr
        lo[L_TRUE2 + 1] += tp * tp
        lo[L_MAX_ABS] = max(lo[L_MAX_ABS], abs(tr), abs(tp))
        if motor_sat or servo_sat:
            lo[L_SATURATED] += 1.0
        if n > 0:
            lo[L_ACTIVITY] += (abs(m0 - lo[L_PREV_CMD]) + abs(m1 - lo[L_PREV_CMD + 1])
                               + abs(m2 - lo[L_PREV_CMD + 2]) + abs(m3 - lo[L_PREV_CMD + 3]))
        lo[L_PREV_CMD], lo[L_PREV_CMD + 1], lo[L_PREV_CMD + 2], lo[L_PREV_CMD + 3] = (m0, m1, m2,
                                                                                      m3)
        if n < window.shape[0]:
            window[n, 0] = tr
            window[n, 1] = tp
        lo[L_N] = n + 1
    return pi, si


@kernel
def fleet_loop(X, P, S, Q, EI, EF, WS, WG, TS, TG, CS, CP, MX, C, LO, WIN, imu_period,
               substeps, periods, PN, PI, SN, SI, truth, reading):
    """``periods`` periods of every vehicle v of a batch (the arrays of :func:`loop_period` with a
    leading vehicle axis; noise rows PN/SN with read indices PI/SI; scratch ``truth`` and
    ``reading`` (6,)), vehicle after vehicle."""
    for v in range(X.shape[0]):
        pi, si = PI[v], SI[v]
        for _ in range(periods):
            pi, si = loop_period(X[v], P[v], S[v], Q[v], EI[v], EF[v], WS[v], WG[v], TS[v],
                                 TG[v], CS[v], CP[v], MX[v], C[v], LO[v], WIN[v], imu_period,
                                 substeps, PN[v], pi, SN[v], si, truth, reading)
        PI[v] = pi
        SI[v] = si


@kernel
def oscillation(window, n, w):
    """RMS (rad) of the true roll/pitch after removing a centred ``w``-sample moving mean, over
    the window's first ``n`` samples: ``metrics_of``'s measure (``np.convolve`` 'same', the
    edges where the mean is short left out when n > w)."""
    c = (w - 1) // 2
    a = w - 1 - c
    lo_i, hi_i = (w // 2, n - w // 2) if n > w else (0, n)
    if hi_i <= lo_i:
        return math.nan
    total = 0.0
    for axis in range(2):
        acc = 0.0
        s = 0.0
        for i in range(lo_i, hi_i):
            if i == lo_i or (i - lo_i) % 64 == 0:  # summed afresh now and then: no drift
                s = 0.0
                for j in range(max(0, i - a), min(n, i + c + 1)):
                    s += window[j, axis]
            else:
                if i - a - 1 >= 0:
                    s -= window[i - a - 1, axis]
                if i + c < n:
                    s += window[i + c, axis]
            f = window[i, axis] - s / w
            acc += f * f
        total += acc / (hi_i - lo_i)
    return math.sqrt(total / 2.0)


class CompiledLoop:
    """Backend ``compiled``: the pairs as one batch of :func:`fleet_loop` (module docstring)."""

    name = 'compiled'

    def __init__(self):
        self._profiles = {}

    def simulator(self, scenario):
        """The ``SimulatedBicopter`` of a scenario, as the ``python`` backend builds it."""
        from bicopter_sim.simulated_bicopter import SimulatedBicopter
        from bicopter_sim.vehicle import load_profile
        if scenario.profile not in self._profiles:
            self._profiles[scenario.profile] = load_profile(scenario.profile)
        return SimulatedBicopter(scenario.vehicle_params(self._profiles[scenario.profile]),
                                 scenario.mode, wind_knots=scenario.wind_knots,
                                 seed=scenario.seed, imu_config=scenario.imu_config(),
                                 wind_start=scenario.wind_start)

    def evaluate(self, pairs):
        """RunMetrics of every pair; pairs of different durations run as separate batches."""
        pairs = list(pairs)
        out = [None] * len(pairs)
        groups = {}
        for i, (_, scenario) in enumerate(pairs):
            groups.setdefault(scenario.duration, []).append(i)
        for index in groups.values():
            t0 = time.process_time()
            batch = Batch([self.simulator(pairs[i][1]) for i in index], [pairs[i] for i in index])
            batch.run()
            cpu = (time.process_time() - t0) / len(index)
            for i, m in zip(index, batch.metrics(cpu)):
                out[i] = m
        return out


class Batch:
    """The arrays of :func:`fleet_loop` for ``pairs`` (``(GainSet, Scenario)``) on ``sims``
    (their ``SimulatedBicopter`` objects, which it takes over)."""

    def __init__(self, sims, pairs, delay_steps=0):
        from bicopter_control.altitude import AltitudeGains
        from bicopter_control.mixer import MixerConfig, mixer_params
        from bicopter_control.pid import NT, NTG, NW, NWG, TextbookPid
        from bicopter_control.pid_channel import NCP, NCS, channel_params
        from bicopter_estimation.estimator import AttitudeEstimator
        from bicopter_sim.fleet import Fleet
        if delay_steps > MAX_DELAY:
            raise ValueError(f'delay_steps must be ≤ {MAX_DELAY}')
        self.pairs = pairs
        self.fleet = Fleet(sims)
        V = len(sims)
        self.imu_period, self.substeps = self.fleet.imu_period, self.fleet.substeps
        self.periods = [int(round(s.duration / self.imu_period)) for _, s in pairs]
        times = [np.arange(1, n + 1) * self.imu_period for n in self.periods]
        windows = [int(np.count_nonzero((t >= s.measure_from) & (t <= s.duration + 1e-9)))
                   for t, (_, s) in zip(times, pairs)]
        self.w = [max(1, int(round(OSCILLATION_WINDOW_S / max(float(np.median(np.diff(t))),
                                                                1e-9))))
                  for t in times]
        est = AttitudeEstimator()
        self.EI = np.tile(est.ei, (V, 1))
        self.EF = np.tile(est.ef, (V, 1))
        self.WS = np.zeros((V, 3, NW), dtype=np.int64)
        self.WG = np.zeros((V, 3, NWG), dtype=np.int64)
        self.TS = np.zeros((V, 3, NT))
        self.TG = np.zeros((V, 3, NTG))
        self.CS = np.zeros((V, 3, NCS), dtype=np.int64)
        self.CP = np.zeros((V, 3, NCP))
        mixer = MixerConfig()
        self.MX = np.tile(mixer_params(mixer), (V, 1))
        self.C = np.zeros((V, NC))
        self.LO = np.zeros((V, NL))
        self.WIN = np.zeros((V, max(windows + [1]), 2))
        start = (mixer.min_command, mixer.min_command, mixer.servo_middle_left,
                 mixer.servo_middle_right)  # what mix() gives disarmed at min_command
        for v, ((gains, scenario), sim) in enumerate(zip(pairs, sims)):
            c = self.C[v]
            for i, (axis, ctrl) in enumerate(gains.controllers().items()):
                textbook = isinstance(ctrl, TextbookPid)
                self.CP[v, i] = channel_params(not textbook, axis == 'yaw', self.imu_period)
                if textbook:
                    c[C_TEXTBOOK] = 1.0
                    self.TS[v, i] = ctrl.state
                    self.TG[v, i] = ctrl.params
                else:
                    self.WS[v, i] = ctrl.core.state
                    self.WG[v, i] = ctrl.core.params
                    c[C_OUT_LIMIT + i] = ctrl.out_limit
            c[C_THROTTLE] = scenario.throttle
            c[C_ARM_AFTER] = scenario.arm_after
            c[C_ESTIMATOR] = 1.0 if scenario.estimator == 'node' else 0.0
            c[C_MEASURE_FROM] = scenario.measure_from
            c[C_MEASURE_TO] = scenario.duration + 1e-9
            c[C_DELAY] = delay_steps
            if scenario.mode != 'testbed':
                g = AltitudeGains(hover=sim.hover_pwm())
                c[C_ALTITUDE_HOLD] = 1.0
                c[C_ALTITUDE] = scenario.altitude
                c[C_ALT_KP:C_ALT_MAX + 1] = (g.kp, g.ki, g.kd, g.hover, g.i_limit,
                                             g.min_throttle, g.max_throttle)
            self.LO[v, L_CMD:L_CMD + 4] = start
            for j in range(delay_steps):
                self.LO[v, L_QUEUE + 4 * j:L_QUEUE + 4 * j + 4] = start

    def run(self):
        """Run every vehicle to the end of its scenario (in chunks: vehicles with shorter
        scenarios stop with their last whole chunk; the lengths of one batch should agree)."""
        f = self.fleet
        total = max(self.periods)
        if min(self.periods) != total:
            raise ValueError('the scenarios of one batch need the same duration')
        done = 0
        while done < total:
            n = min(CHUNK, total - done)
            f.reserve(n)
            pn, sn = f._plant_noise, f._imu_noise
            fleet_loop(f.X, f.P, f.S, f.Q, self.EI, self.EF, self.WS, self.WG, self.TS,
                       self.TG, self.CS, self.CP, self.MX, self.C, self.LO, self.WIN,
                       self.imu_period, self.substeps, n, pn.buffer, pn.index, sn.buffer,
                       sn.index, np.zeros(6), np.zeros(6))
            done += n
        f.k += total

    def metrics(self, cpu_s=0.0):
        """:class:`RunMetrics` of every vehicle from the sums."""
        out = []
        for v, (gains, scenario) in enumerate(self.pairs):
            lo = self.LO[v]
            n = int(lo[L_N])

            def rmse(o):
                return {ax: math.degrees(math.sqrt(lo[o + i] / n)) if n else math.nan
                        for i, ax in enumerate(('roll', 'pitch'))}

            max_abs = math.degrees(lo[L_MAX_ABS]) if n else math.nan
            if n and not np.all(np.isfinite(self.WIN[v, :n])):
                max_abs = math.nan
            osc = math.degrees(oscillation(self.WIN[v], n, self.w[v]))
            sat = lo[L_SATURATED] / n if n else 0.0
            activity = lo[L_ACTIVITY] / (4 * (n - 1)) if n > 1 else 0.0
            diverged = bool(lo[L_NONFINITE]) or max_abs > DIVERGED_DEG
            out.append(RunMetrics(scenario, gains.label, rmse(L_EST2), rmse(L_TRUE2), max_abs,
                                  sat, osc, activity, diverged, n, cpu_s))
        return out
