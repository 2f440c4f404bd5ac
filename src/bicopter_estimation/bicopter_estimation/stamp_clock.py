"""The estimator core's timeline: which stamp continues it, which is an outlier, when to resync.

Stamps are integer nanoseconds. Each stamp is one of:

- ``FIRST``: the first sample (integration step 0);
- ``NEXT``: later than the last accepted stamp by at most ``max_gap``: integrated over the step;
  a step of about k nominal periods (k ≥ 2) means k − 1 samples were lost on the way (counted;
  exact for regularly stamped streams — the simulator, the board's loop, recorded data —, an
  estimate for stamps taken on a host at reception);
- ``REPEAT``: equal to the last accepted stamp (a lockstep resend, docs/lockstep.md);
- ``BACKWARDS`` or ``AHEAD`` (more than ``max_gap`` later): off the timeline, dropped. One such
  stamp (a clock glitch, a sample stamped 10 s in the future) costs that one sample: the next
  sample on the timeline is accepted as usual;
- ``RESYNC``: the ``RESYNC_SAMPLES``-th consecutive off-timeline stamp that is consistent with
  the ones before it (each later by 0 … ``max_gap``; equal stamps count, so a lockstep resend of
  the same step resyncs too): the timeline moves there, the step is integrated over the nominal
  period; after a forward jump the samples of the jump that did not arrive count as lost. A
  real pause of the stream, a restarted publisher or a replayed bag thus cost
  ``RESYNC_SAMPLES`` − 1 samples, and a single outlier can never blind the estimator.

The nominal period is a :class:`~.period.PeriodTracker`'s (robust to lost samples and jitter).
"""

import numpy as np

from bicopter_common.jit import kernel, state_field

from .sample_period import NT, PeriodTracker, period_step

FIRST, NEXT, REPEAT, BACKWARDS, AHEAD, RESYNC = range(6)
RESYNC_SAMPLES = 3
# integer state (int64): started, last stamp, max_gap (ns), lost, jump (ns), candidate stamp and
# count; float state: the period tracker's (ns), then dt (s)
C_STARTED, C_LAST, C_MAX_GAP, C_LOST, C_JUMP, C_CAND, C_CAND_N = range(7)
NCI = 7
C_DT = NT
NCF = NT + 1


@kernel
def clock_step(ci, cf, stamp_ns):
    """Classify ``stamp_ns`` (int) against the clock state ``ci`` (NCI int64) and ``cf`` (NCF
    float64) and update it; see the module docstring for the codes."""
    if ci[C_STARTED] == 0:
        ci[C_STARTED] = 1
        ci[C_LAST] = stamp_ns
        cf[C_DT] = 0.0
        ci[C_LOST] = 0
        return FIRST
    d = stamp_ns - ci[C_LAST]
    if d == 0:
        return REPEAT
    if 0 < d <= ci[C_MAX_GAP]:
        ci[C_CAND_N] = 0
        ci[C_LAST] = stamp_ns
        ci[C_LOST] = period_step(cf[:NT], float(d)) - 1
        cf[C_DT] = d * 1e-9
        return NEXT
    n = ci[C_CAND_N]
    if n and 0 <= stamp_ns - ci[C_CAND] <= ci[C_MAX_GAP]:
        n += 1
    else:
        n = 1
    ci[C_CAND] = stamp_ns
    if n >= RESYNC_SAMPLES:
        ci[C_CAND_N] = 0
        ci[C_JUMP] = d
        ci[C_LAST] = stamp_ns
        p = cf[0]
        cf[C_DT] = p * 1e-9
        # forward: the samples of the jump that never came (the candidates were dropped)
        ci[C_LOST] = max(0, int(d / p + 0.5) - RESYNC_SAMPLES) if d > 0 and p > 0.0 else 0
        return RESYNC
    ci[C_CAND_N] = n
    return BACKWARDS if d < 0 else AHEAD


class StampClock:
    """State of the timeline; :meth:`step` classifies one stamp and updates it.

    After ``NEXT``/``RESYNC``/``FIRST``: :attr:`dt` is the integration step (s) and :attr:`lost`
    the samples missing before this one. After ``RESYNC``: :attr:`jump_ns` is how far the timeline
    moved (ns, negative backwards). ``ci``, ``cf``: the kernel's arrays (views into a larger
    state when given).
    """

    __slots__ = ('ci', 'cf', 'period')

    def __init__(self, max_gap, ci=None, cf=None):
        self.ci = np.zeros(NCI, dtype=np.int64) if ci is None else ci
        self.cf = np.zeros(NCF) if cf is None else cf
        self.period = PeriodTracker(self.cf[:NT])  # in ns
        self.set_max_gap(max_gap)

    started = state_field(C_STARTED, bool, 'ci')
    last_ns = state_field(C_LAST, int, 'ci')
    max_gap_ns = state_field(C_MAX_GAP, int, 'ci')
    lost = state_field(C_LOST, int, 'ci')
    jump_ns = state_field(C_JUMP, int, 'ci')
    dt = state_field(C_DT, float, 'cf')

    @property
    def period_ns(self):
        """Nominal period (ns, float), 0 before the second stamp."""
        return self.period.period

    def set_max_gap(self, max_gap):
        """Largest step (s) that continues the timeline."""
        self.ci[C_MAX_GAP] = round(max_gap * 1e9)

    def step(self, stamp_ns):
        """Classify ``stamp_ns``; see the module docstring for the codes."""
        return clock_step(self.ci, self.cf, int(stamp_ns))
