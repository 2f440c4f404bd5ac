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

Any consistent time unit (s or ns) works.
"""

MAX_STEPS = 256
RESEED = 16


class PeriodTracker:
    """:attr:`period` (0 before the first step) and :meth:`step`; see the module docstring."""

    __slots__ = ('period', 'mean', 'off')

    def __init__(self):
        self.period = 0.0
        self.mean = 0.0
        self.off = 0

    def step(self, d):
        """The number of nominal periods (1 … ``MAX_STEPS``) that the step ``d`` > 0 spans."""
        p = self.period
        if p <= 0.0:
            self.period = self.mean = float(d)
            return 1
        if 0.5 * p <= d <= 1.5 * p:
            self.off = 0
            m = self.mean + (d - self.mean) * 0.015625
            self.mean = m
            if abs(m - p) > 0.02 * p:
                self.period = m
            return 1
        self.off += 1
        if self.off >= RESEED:
            self.period = self.mean = float(d)
            self.off = 0
            return 1
        if d > 1.5 * p:
            return min(MAX_STEPS, int(d / p + 0.5))
        return 1
