"""The nominal sample period of a stream of time steps, robust to lost samples and jitter.

Used by the estimator's stamp clock (to count lost samples) and by the quaternion filter (whose
second-order low-pass must run at a fixed period: its state is only valid for the coefficients it
was computed with, so switching them for one long step — a lost sample — throws a transient
into the attitude, docs/estimation.md). Rules, for a step ``d`` against the current period
``p``:

- the first step sets the period;
- 0.5 ``p`` ≤ ``d`` ≤ 1.5 ``p``: one period; a running mean of these steps (weight 1/64) becomes
  the period when it differs from it by more than 2 % (a changed rate, never jitter);
- ``d`` > 1.5 ``p``: a step over ``round(d / p)`` periods (samples were lost; at most
  ``MAX_STEPS``); ``d`` < 0.5 ``p``: one period (jitter, an outlier);
- 16 such off-period steps in a row mean the rate is not what it seemed (the first step spanned
  lost samples, the rate changed): the period restarts at the last one.

Any consistent time unit (s or ns). The kernel :func:`period_step` works on a state array of
``NT`` floats (period, running mean, off-period steps in a row); :class:`PeriodTracker` is its
Python face.
"""

import numpy as np

from bicopter_common.jit import kernel, state_field

MAX_STEPS = 256
RESEED = 16
T_PERIOD, T_MEAN, T_OFF = 0, 1, 2
NT = 3


@kernel
def period_step(t, d):
    """The number of nominal periods (1 … ``MAX_STEPS``) that the step ``d`` > 0 (a float)
    spans; updates the state ``t`` (NT,)."""
    p = t[T_PERIOD]
    if p <= 0.0:
        t[T_PERIOD] = t[T_MEAN] = d
        return 1
    if 0.5 * p <= d <= 1.5 * p:
        t[T_OFF] = 0.0
        m = t[T_MEAN] + (d - t[T_MEAN]) * 0.015625
        t[T_MEAN] = m
        if abs(m - p) > 0.02 * p:
            t[T_PERIOD] = m
        return 1
    t[T_OFF] += 1.0
    if t[T_OFF] >= RESEED:
        t[T_PERIOD] = t[T_MEAN] = d
        t[T_OFF] = 0.0
        return 1
    if d > 1.5 * p:
        return min(MAX_STEPS, int(d / p + 0.5))
    return 1


class PeriodTracker:
    """:attr:`period` (0 before the first step) and :meth:`step`; see the module docstring.
    ``state``: the kernel's array (a view into a larger state when given)."""

    __slots__ = ('state',)

    def __init__(self, state=None):
        self.state = np.zeros(NT) if state is None else state

    period = state_field(T_PERIOD)
    mean = state_field(T_MEAN)
    off = state_field(T_OFF, int)

    def step(self, d):
        """The number of nominal periods (1 … ``MAX_STEPS``) that the step ``d`` > 0 spans."""
        return period_step(self.state, float(d))
