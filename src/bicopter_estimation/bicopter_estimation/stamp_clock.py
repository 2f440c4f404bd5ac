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

from .period import PeriodTracker

FIRST, NEXT, REPEAT, BACKWARDS, AHEAD, RESYNC = range(6)
RESYNC_SAMPLES = 3


class StampClock:
    """State of the timeline; :meth:`step` classifies one stamp and updates it.

    After ``NEXT``/``RESYNC``/``FIRST``: :attr:`dt` is the integration step (s) and :attr:`lost`
    the samples missing before this one. After ``RESYNC``: :attr:`jump_ns` is how far the timeline
    moved (ns, negative backwards).
    """

    __slots__ = ('max_gap_ns', 'started', 'last_ns', 'period', 'dt', 'lost', 'jump_ns',
                 '_cand_ns', '_cand_n')

    def __init__(self, max_gap):
        self.max_gap_ns = round(max_gap * 1e9)
        self.started = False
        self.last_ns = 0
        self.period = PeriodTracker()  # in ns
        self.dt = 0.0
        self.lost = 0
        self.jump_ns = 0
        self._cand_ns = 0
        self._cand_n = 0

    @property
    def period_ns(self):
        """Nominal period (ns, float), 0 before the second stamp."""
        return self.period.period

    def set_max_gap(self, max_gap):
        """Largest step (s) that continues the timeline."""
        self.max_gap_ns = round(max_gap * 1e9)

    def step(self, stamp_ns):
        """Classify ``stamp_ns``; see the module docstring for the codes."""
        if not self.started:
            self.started = True
            self.last_ns = stamp_ns
            self.dt = 0.0
            self.lost = 0
            return FIRST
        d = stamp_ns - self.last_ns
        if d == 0:
            return REPEAT
        if 0 < d <= self.max_gap_ns:
            self._cand_n = 0
            self.last_ns = stamp_ns
            self.lost = self.period.step(d) - 1
            self.dt = d * 1e-9
            return NEXT
        n = self._cand_n
        if n and 0 <= stamp_ns - self._cand_ns <= self.max_gap_ns:
            n += 1
        else:
            n = 1
        self._cand_ns = stamp_ns
        if n >= RESYNC_SAMPLES:
            self._cand_n = 0
            self.jump_ns = d
            self.last_ns = stamp_ns
            p = self.period.period
            self.dt = p * 1e-9
            # forward: the samples of the jump that never came (the candidates were dropped)
            self.lost = max(0, int(d / p + 0.5) - RESYNC_SAMPLES) if d > 0 and p > 0.0 else 0
            return RESYNC
        self._cand_n = n
        return BACKWARDS if d < 0 else AHEAD
