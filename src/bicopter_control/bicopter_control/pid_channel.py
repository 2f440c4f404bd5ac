"""One attitude axis from sample to output, ROS-free: the rules around a PID form.

The ``pid`` node, the in-process loop (``bicopter_tools.closed_loop``) and the compiled loop
(``bicopter_tools.tuning.compiled``) step an axis through :func:`channel_step`, a kernel
(:mod:`bicopter_common.jit`), so the three apply the same rules in the same order:

1. **stamp order** (:func:`stamp_order`): a sample stamped at its predecessor's stamp is a
   repeat, one stamped before it is old; both leave the state alone. With ``follow_rewind``
   (lockstep: the plant is the only clock) an older stamp is a new sample, counted as rewound;
2. **input check**: a non-finite measurement, rate, setpoint or throttle is bad and changes
   nothing;
3. **input clamps**: a roll or pitch setpoint to ±:data:`MAX_ANGLE`, a yaw setpoint wrapped to
   ±π (a heading), the throttle to :data:`THROTTLE_RANGE`, the body rate to ±:data:`MAX_RATE`;
4. **dt from stamps**: the stamp difference (s) when it is in (0, :data:`MAX_DT_PERIODS` ·
   period], else the nominal period (the first sample, a rewind, a gap);
5. **integrator reset**: the form's state is zeroed while the throttle is below
   ``i_reset_throttle`` (MultiWii's MINCHECK: the disarmed state);
6. the form's update (:func:`~bicopter_control.pid.textbook_update` or
   :func:`~bicopter_control.pid.multiwii_si_update`).

A channel's settings are a float array ``cp`` (:data:`NCP`: ``CP_*``) and its stamp state an
int64 array ``cs`` (:data:`NCS`: ``CS_*``; stamps are ns since an epoch and need all 64 bits).
:class:`PidChannel` is the Python face over a :class:`~bicopter_control.pid.TextbookPid` or
:class:`~bicopter_control.pid.MultiWiiSI`.
"""

import math

import numpy as np

from bicopter_common.board_units import MINCHECK, MINCOMMAND
from bicopter_common.jit import kernel

from .pid import NT, NTG, NW, NWG, MultiWiiSI, PidResult, multiwii_si_update, textbook_update

MAX_ANGLE = math.radians(50.0)  # rad: the largest roll/pitch setpoint (MultiWii angle mode)
THROTTLE_RANGE = (float(MINCOMMAND), 2000.0)  # µs: an RC throttle pulse
MAX_RATE = math.radians(2000.0)  # rad/s: the MPU6050's largest full scale
MAX_DT_PERIODS = 20.0  # a stamp gap longer than this many periods is a pause: dt = period
I_RESET_THROTTLE = float(MINCHECK)  # µs: integrators held at zero below this throttle

# channel settings (float64)
CP_MULTIWII, CP_YAW, CP_PERIOD, CP_I_RESET_THROTTLE, CP_FOLLOW_REWIND = range(5)
NCP = 5
# channel stamp state (int64): the last stepped sample's stamp (ns), whether there is one
CS_LAST_STAMP, CS_HAS_LAST = range(2)
NCS = 2
# stamp_order's answers
ORDER_NEW, ORDER_REPEATED, ORDER_OLD, ORDER_REWOUND = range(4)
# channel_step's status: stepped, or not (a repeat, an old sample, a bad input)
STEP_OK, STEP_REPEATED, STEP_OLD, STEP_BAD = range(4)


def channel_params(multiwii, yaw, period, i_reset_throttle=I_RESET_THROTTLE,
                   follow_rewind=False):
    """The settings array (NCP,): the form (MultiWii or textbook), whether the axis is yaw, the
    nominal period (s), the reset throttle (µs), whether an older stamp is followed."""
    return np.array([float(multiwii), float(yaw), period, i_reset_throttle,
                     float(follow_rewind)])


@kernel
def wrap_heading(angle):
    """A heading (rad) in [−π, π]: ``math.remainder(angle, 2π)`` but for a tie at exactly ±π,
    which keeps the sign of ``angle`` (the two are the same heading). Both steps are exact."""
    two_pi = 2.0 * math.pi
    r = abs(angle) % two_pi  # fmod of positive operands (numba lacks math.fmod and remainder)
    if r > math.pi:
        r -= two_pi  # Sterbenz: π < r < 2π, exact
    return r if angle >= 0.0 else -r


@kernel
def clamp_setpoint(yaw, value):
    """An angle setpoint (rad) in its range: (value, 1 if clamped else 0); yaw is wrapped."""
    if yaw:
        return wrap_heading(value), 0
    if value > MAX_ANGLE:
        return MAX_ANGLE, 1
    if value < -MAX_ANGLE:
        return -MAX_ANGLE, 1
    return value, 0


@kernel
def clamp_input(value, lo, hi):
    """``value`` limited to [lo, hi]: (value, 1 if clamped else 0)."""
    if value > hi:
        return hi, 1
    if value < lo:
        return lo, 1
    return value, 0


@kernel
def stamp_order(cs, cp, stamp):
    """Where a sample stamped ``stamp`` (ns) stands against the last stepped one (ORDER_*)."""
    if cs[CS_HAS_LAST] == 0 or stamp > cs[CS_LAST_STAMP]:
        return ORDER_NEW
    if stamp == cs[CS_LAST_STAMP]:
        return ORDER_REPEATED
    return ORDER_REWOUND if cp[CP_FOLLOW_REWIND] != 0.0 else ORDER_OLD


@kernel
def channel_step(cs, cp, ws, wg, ts, tg, out_limit, measured, setpoint, rate, stamp,
                 has_throttle, throttle):
    """One sample of one axis (module docstring) on the channel's ``cs``/``cp`` and the form's
    state and gains: MultiWii ``ws``/``wg`` (NW,)/(NWG,) or textbook ``ts``/``tg`` (NT,)/(NTG,)
    (the other form's arrays are not touched). ``out_limit`` (µs) clamps the MultiWii output
    (the textbook form's is in ``tg``); ``measured``/``setpoint`` rad, ``rate`` rad/s,
    ``stamp`` ns, ``throttle`` µs (ignored unless ``has_throttle``; MultiWii's TPA then sees
    the lowest pulse and the integrators run).

    Returns (status STEP_*, rewound 0/1, inputs clamped, output µs, P, I, D µs, error rad,
    saturated); the numbers are 0 unless status is STEP_OK."""
    order = stamp_order(cs, cp, stamp)
    if order == ORDER_REPEATED:
        return STEP_REPEATED, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    if order == ORDER_OLD:
        return STEP_OLD, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    if not (math.isfinite(measured) and math.isfinite(rate) and math.isfinite(setpoint)
            and math.isfinite(throttle)):
        return STEP_BAD, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    setpoint, c0 = clamp_setpoint(cp[CP_YAW] != 0.0, setpoint)
    rate, c1 = clamp_input(rate, -MAX_RATE, MAX_RATE)
    clamps = c0 + c1
    if has_throttle:
        throttle, c2 = clamp_input(throttle, THROTTLE_RANGE[0], THROTTLE_RANGE[1])
        clamps += c2
    else:
        throttle = THROTTLE_RANGE[0]
    period = cp[CP_PERIOD]
    dt = period
    if cs[CS_HAS_LAST] != 0:
        d = (stamp - cs[CS_LAST_STAMP]) * 1e-9
        if 0.0 < d <= MAX_DT_PERIODS * period:
            dt = d
    multiwii = cp[CP_MULTIWII] != 0.0
    if has_throttle and throttle < cp[CP_I_RESET_THROTTLE]:
        if multiwii:
            for j in range(ws.shape[0]):
                ws[j] = 0
        else:
            for j in range(ts.shape[0]):
                ts[j] = 0.0
    if multiwii:
        out, p, i, d_term, error, saturated = multiwii_si_update(
            ws, wg, out_limit, measured, setpoint, rate, throttle)
    else:
        out, p, i, d_term, error, saturated = textbook_update(ts, tg, measured, setpoint, dt,
                                                              True, rate)
    cs[CS_LAST_STAMP] = stamp
    cs[CS_HAS_LAST] = 1
    return (STEP_OK, 1 if order == ORDER_REWOUND else 0, clamps, out, p, i, d_term, error,
            saturated)


class PidChannel:
    """One axis's :func:`channel_step` over ``controller`` (a :class:`~bicopter_control.pid.
    TextbookPid` or :class:`~bicopter_control.pid.MultiWiiSI`, whose gains may change between
    steps). ``period`` s, ``i_reset_throttle`` µs; ``follow_rewind`` for lockstep."""

    def __init__(self, controller, yaw, period, i_reset_throttle=I_RESET_THROTTLE,
                 follow_rewind=False):
        self.controller = controller
        self.multiwii = isinstance(controller, MultiWiiSI)
        self.params = channel_params(self.multiwii, yaw, period, i_reset_throttle,
                                     follow_rewind)
        self.state = np.zeros(NCS, dtype=np.int64)
        # the other form's arrays: never touched, typed as the kernel expects
        self._idle_w = (np.zeros(NW, dtype=np.int64), np.zeros(NWG, dtype=np.int64))
        self._idle_t = (np.zeros(NT), np.zeros(NTG))

    def configure(self, period, i_reset_throttle):
        """New nominal period (s) and reset throttle (µs), from the next step on."""
        self.params[CP_PERIOD] = period
        self.params[CP_I_RESET_THROTTLE] = i_reset_throttle

    @property
    def last_stamp(self):
        """The last stepped sample's stamp (ns), or None."""
        return int(self.state[CS_LAST_STAMP]) if self.state[CS_HAS_LAST] else None

    def order(self, stamp):
        """:func:`stamp_order` of a sample stamped ``stamp`` (ns): ORDER_*."""
        return stamp_order(self.state, self.params, int(stamp))

    def step(self, measured, setpoint, rate, stamp, throttle=None):
        """One sample (:func:`channel_step`): (status STEP_*, rewound bool, inputs clamped,
        :class:`~bicopter_control.pid.PidResult` or None unless STEP_OK). ``throttle`` None: no
        throttle known yet."""
        c = self.controller
        if self.multiwii:
            (ws, wg), (ts, tg), limit = (c.core.state, c.core.params), self._idle_t, c.out_limit
        else:
            (ws, wg), (ts, tg), limit = self._idle_w, (c.state, c.params), 0.0
        status, rewound, clamps, *result = channel_step(
            self.state, self.params, ws, wg, ts, tg, float(limit), float(measured),
            float(setpoint), float(rate), int(stamp), throttle is not None,
            0.0 if throttle is None else float(throttle))
        return status, bool(rewound), clamps, (PidResult(*result) if status == STEP_OK else None)
