"""Numbers of a run: RMSE per axis, step response, PID term breakdown, actuator saturation.

All inputs are :class:`~.series.Run` series (s, FLU rad, µs); results are in degrees and seconds.
Angle differences are wrapped to (−180°, 180°] so yaw near ±180° does not count as a full turn.
"""

import math

import numpy as np

from bicopter_control.mixer import MixerConfig

from .series import AXES


def wrap(angle):
    """Angles (rad) wrapped to (−π, π]."""
    return -((-np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi)


def hold(series, t):
    """Sample-and-hold values of ``series`` (Angles) at times ``t``; before its first sample,
    its first value. Shape (len(t), 3)."""
    idx = np.searchsorted(series.t, t, side='right') - 1
    return series.rpy[np.clip(idx, 0, len(series) - 1)]


def interpolate(series, t):
    """``series`` (Angles) linearly interpolated at ``t`` (angles unwrapped first)."""
    un = np.unwrap(series.rpy, axis=0)
    return np.column_stack([np.interp(t, series.t, un[:, i]) for i in range(3)])


def window(run, start=0.0, end=None):
    """Mask of estimate samples with ``start ≤ t ≤ end`` (s from the first sample)."""
    t = run.estimate.t
    return (t >= start) & (t <= (np.inf if end is None else end))


def rmse_deg(err):
    """RMSE (deg) per column of angle errors ``err`` (rad, shape (n, 3))."""
    err = wrap(err)
    if len(err) == 0:
        return [math.nan] * 3
    return [float(math.degrees(math.sqrt(np.mean(err[:, i] ** 2)))) for i in range(3)]


def rmse_table(run, start=0.0, end=None):
    """``{comparison: {axis: RMSE deg}}`` over the window.

    - ``estimate_vs_setpoint``: the estimate against the setpoint (zero if none was recorded):
      what the paper measured, on the board's own estimate;
    - ``truth_vs_setpoint``: the true attitude (``sim/state``) against the setpoint;
    - ``estimate_vs_truth``: the estimation error.
    """
    m = window(run, start, end)
    t = run.estimate.t[m]
    est = run.estimate.rpy[m]
    sp = hold(run.setpoint, t) if run.setpoint is not None else np.zeros_like(est)
    out = {'estimate_vs_setpoint': dict(zip(AXES, rmse_deg(est - sp)))}
    if run.truth is not None and len(run.truth) > 1:
        truth = interpolate(run.truth, t)
        out['truth_vs_setpoint'] = dict(zip(AXES, rmse_deg(truth - sp)))
        out['estimate_vs_truth'] = dict(zip(AXES, rmse_deg(est - truth)))
    return out


def step_metrics(t, y, y0, y1, t_step, band_fraction=0.05, band_min=math.radians(0.5)):
    """Rise time (10→90 %), overshoot (% of the step) and settling time of one step response.

    ``t`` (s) and ``y`` (rad) from the step on; ``y0`` → ``y1`` the setpoint change at
    ``t_step``. Settled = inside ±max(band_fraction·|step|, band_min) of ``y1`` from then on.
    Times are None when the response never gets there.
    """
    step = y1 - y0
    if step == 0 or len(t) == 0:
        return {'rise_s': None, 'overshoot_pct': None, 'settling_s': None}
    progress = (y - y0) / step
    def first(cond):
        idx = np.flatnonzero(cond)
        return float(t[idx[0]]) if len(idx) else None
    t10, t90 = first(progress >= 0.1), first(progress >= 0.9)
    rise = (t90 - t10) if t10 is not None and t90 is not None else None
    overshoot = max(0.0, float(np.max(progress)) - 1.0) * 100.0
    band = max(band_fraction * abs(step), band_min)
    outside = np.flatnonzero(np.abs(y - y1) > band)
    if len(outside) == 0:
        settling = 0.0
    elif outside[-1] == len(t) - 1:
        settling = None
    else:
        settling = float(t[outside[-1] + 1] - t_step)
    return {'rise_s': rise, 'overshoot_pct': overshoot, 'settling_s': settling}


def steps(run, min_step_deg=1.0, use_truth=True):
    """Step metrics of every setpoint change larger than ``min_step_deg`` on each axis.

    The response is the true attitude when recorded (else the estimate), from the step to the
    next setpoint change on that axis (or the end). Returns a list of dicts.
    """
    if run.setpoint is None or len(run.setpoint) < 1:
        return []
    response = run.truth if use_truth and run.truth is not None else run.estimate
    out = []
    sp_t, sp = run.setpoint.t, run.setpoint.rpy
    for i, axis in enumerate(AXES):
        values = np.concatenate([[0.0], sp[:, i]])  # the loop starts from a zero setpoint
        times = np.concatenate([[-np.inf], sp_t])
        changes = np.flatnonzero(np.abs(np.diff(values)) > math.radians(min_step_deg))
        for k, c in enumerate(changes):
            t_step, y0, y1 = times[c + 1], values[c], values[c + 1]
            t_end = times[changes[k + 1] + 1] if k + 1 < len(changes) else np.inf
            m = (response.t >= t_step) & (response.t < t_end)
            y = np.unwrap(response.rpy[:, i])[m]
            metrics = step_metrics(response.t[m], y, y0, y1, t_step)
            out.append({'axis': axis, 't_s': float(t_step), 'from_deg': math.degrees(y0),
                        'to_deg': math.degrees(y1), **metrics})
    return out


def pid_terms(run, start=0.0, end=None):
    """``{axis: {'P': rms, 'I': rms, 'D': rms, 'P_share': …}}`` of ``control/<axis>/terms`` (µs).

    The shares are each term's mean absolute value over the sum of the three.
    """
    out = {}
    for axis, (t, v) in run.terms.items():
        m = (t >= start) & (t <= (np.inf if end is None else end))
        v = v[m]
        if len(v) == 0:
            continue
        rms = np.sqrt(np.mean(v ** 2, axis=0))
        mean_abs = np.mean(np.abs(v), axis=0)
        total = float(np.sum(mean_abs)) or 1.0
        row = {name: float(rms[j]) for j, name in enumerate('PID')}
        row.update({f'{name}_share': float(mean_abs[j] / total) for j, name in enumerate('PID')})
        out[axis] = row
    return out


def saturation(run, config=None, start=0.0, end=None, tolerance=0.5):
    """Time each actuator spent at a limit of the mixer (``MixerConfig``), while armed.

    Motors count at ``min_throttle`` or ``max_throttle`` (a motor at ``min_command`` is
    disarmed and not counted), servos at ``servo_min`` or ``servo_max``, within ``tolerance``
    µs. Returns ``{name: {'seconds': s, 'fraction': 0…1}}`` over the armed samples' time.
    """
    cfg = config or MixerConfig()
    out = {}
    for name, (t, effort) in run.actuators.items():
        m = (t >= start) & (t <= (np.inf if end is None else end))
        t, effort = t[m], effort[m]
        if len(t) < 2:
            continue
        dt = np.diff(t, append=t[-1] + np.median(np.diff(t)))
        if name.startswith('motor'):
            armed = effort > cfg.min_command + tolerance
            at_limit = armed & ((effort <= cfg.min_throttle + tolerance) |
                                (effort >= cfg.max_throttle - tolerance))
        else:
            armed = np.ones_like(effort, dtype=bool)
            at_limit = (effort <= cfg.servo_min + tolerance) | (effort >= cfg.servo_max - tolerance)
        armed_time = float(np.sum(dt[armed]))
        seconds = float(np.sum(dt[at_limit]))
        out[name] = {'seconds': seconds, 'fraction': seconds / armed_time if armed_time else 0.0}
    return out


def analyze(run, start=0.0, end=None):
    """Every metric of the run in one dict (degrees, seconds, µs)."""
    m = window(run, start, end)
    t = run.estimate.t[m]
    return {
        'bag': run.path,
        'window_s': [float(t[0]) if len(t) else 0.0, float(t[-1]) if len(t) else 0.0],
        'samples': int(np.sum(m)),
        'rmse_deg': rmse_table(run, start, end),
        'steps': steps(run),
        'pid_terms': pid_terms(run, start, end),
        'saturation': saturation(run, start=start, end=end),
    }
