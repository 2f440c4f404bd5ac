"""Loop health, ROS-free: does the control loop run to plan? (the mixer node feeds it)

Fed one :meth:`LoopHealth.note` per command the mixer computes (from a complete PID set), with
the time it went out and the stamp of its IMU sample; time is passed in (s, the caller's clock:
the wall clock in real time; in lockstep the stamps themselves, where the loop cannot fall
behind a clock and only missed samples and saturation can go wrong). Four figures, each over
bins of :attr:`HealthPlan.bin` s:

- **rate**: commands per second against the plan, one per IMU period (``1 / period``);
- **latency p99**: 99th percentile of ``sent − stamp``, IMU sample to command (s);
- **missed**: samples without a command, from the stamps (a step of n periods between two
  commands is n − 1 missed), as a share of the samples due;
- **saturated**: share of the commands the mixer clipped (a motor or servo at its limit).

A figure beyond its plan limit in every bin for :attr:`HealthPlan.hold` s makes the loop
``WARN``; beyond its error limit for as long, ``ERROR``. The level follows the loop back to
``OK``; the run's totals (every figure over the whole run, and the seconds spent at WARN and at
ERROR) are kept for the end-of-run report. :func:`health_plan` puts the error limits of rate and
missed samples at the failsafe's margin; docs/control.md says where every limit comes from.
"""

from dataclasses import dataclass, replace
import math

OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = ('OK', 'WARN', 'ERROR')
FIGURES = ('rate', 'latency', 'missed', 'saturated')
LATENCY_BUCKET = 1e-4  # s: resolution of the run's latency histogram
LATENCY_BUCKETS = 10_000  # the last bucket holds every latency of 1 s and more


@dataclass(frozen=True)
class HealthPlan:
    """What the loop should do, and how far from it is a fault.

    ``period`` s: the IMU period, one command each. Plan limits: ``min_rate`` (share of
    ``1 / period``), ``max_latency`` (s, p99), ``max_missed`` and ``max_saturated`` (shares).
    Error limits: ``error_rate``, ``error_latency``, ``error_missed``, ``error_saturated``.
    ``hold`` s a figure stays beyond a limit before the level changes; ``bin`` s per judgement;
    ``judge_latency`` False where the caller's clock is the stamps (lockstep).
    """

    period: float = 0.0028
    min_rate: float = 0.9
    max_latency: float = 0.015
    max_missed: float = 0.05
    max_saturated: float = 0.05
    error_rate: float = 0.25
    error_latency: float = 0.025
    error_missed: float = 0.75
    error_saturated: float = 0.5
    hold: float = 1.0
    bin: float = 0.25
    judge_latency: bool = True


def health_plan(period, failsafe_timeout, judge_latency=True):
    """The plan of a loop with IMU period ``period`` (s) whose failsafe trips after
    ``failsafe_timeout`` s without a command: missing more than ``failsafe_timeout / hold`` of
    the samples of a ``hold`` is, should they all be missed in one block, the gap at which the
    failsafe trips, so that share is the error limit of missed samples (and its complement of
    the rate). A timeout of ``hold`` or more leaves both to the failsafe alone."""
    share = min(1.0, failsafe_timeout / HealthPlan.hold)
    return replace(HealthPlan(), period=period, error_missed=share, error_rate=1.0 - share,
                   judge_latency=judge_latency)


class _Bin:
    """What one bin collected."""

    __slots__ = ('start', 'commands', 'missed', 'saturated', 'latencies')

    def __init__(self, start):
        self.start = start
        self.commands = 0
        self.missed = 0
        self.saturated = 0
        self.latencies = []


def _p99(values):
    """The 99th percentile (nearest rank) of ``values``, None if empty."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[max(0, math.ceil(0.99 * len(ordered)) - 1)]


class LoopHealth:
    """The loop's health against a :class:`HealthPlan` (see the module docstring).

    :meth:`note` each command, :meth:`update` now and then (it closes the bins that have ended,
    also when no command comes); :attr:`level` and :meth:`message` say where the loop stands,
    :meth:`figures` the last ``hold`` s and :meth:`run_figures` the whole run (up to the latest
    time given).
    """

    def __init__(self, plan=None):
        self.plan = plan or HealthPlan()
        self.level = OK
        self.worst = OK
        self.since = {}  # (figure, limit kind) → start (s) of its streak of bins beyond the limit
        self.sustained = {}  # figure → level it has called for ``hold`` s and more
        self.recent = []  # the closed bins of the last ``hold`` s, oldest first
        self.started = None  # s: the first command
        self.now = None  # s: the latest time given
        self.last_stamp = None
        self.seconds = {WARN: 0.0, ERROR: 0.0}  # time spent at each level
        self.totals = {'commands': 0, 'missed': 0, 'saturated': 0, 'rewound': 0}
        self._histogram = [0] * LATENCY_BUCKETS
        self._bin = None

    # -- input ------------------------------------------------------------------------------
    def note(self, now, stamp, saturated=False):
        """A command went out at ``now`` (s), computed from the sample stamped ``stamp`` (s);
        ``saturated``: the mix clipped it. Returns True if the level changed."""
        changed = self.update(now)
        if self._bin is None:
            self.started = self.now = now
            self._bin = _Bin(now)
        b = self._bin
        b.commands += 1
        b.saturated += bool(saturated)
        latency = now - stamp
        b.latencies.append(latency)
        self._histogram[min(LATENCY_BUCKETS - 1, max(0, int(latency / LATENCY_BUCKET)))] += 1
        if self.last_stamp is not None:
            steps = round((stamp - self.last_stamp) / self.plan.period)
            if steps > 1:
                b.missed += steps - 1
            elif steps < 0:
                self.totals['rewound'] += 1  # another stream's stamps: not judged as missed
        if self.last_stamp is None or stamp > self.last_stamp:
            self.last_stamp = stamp
        return changed

    def update(self, now):
        """Close every bin that ended by ``now`` (s); returns True if the level changed."""
        if self._bin is None:
            return False
        self.now = now if self.now is None else max(self.now, now)
        before = self.level
        width = self.plan.bin
        while now >= self._bin.start + width:
            done = self._bin
            self._bin = _Bin(done.start + width)
            self._close(done)
        return self.level != before

    # -- judgement --------------------------------------------------------------------------
    def _bin_figures(self, b, width):
        """{figure: value} of what bin ``b`` collected over ``width`` s (latency None when not
        judged or without commands)."""
        p = self.plan
        due = b.commands + b.missed
        return {'rate': b.commands / width * p.period,  # share of the plan
                'latency': _p99(b.latencies) if p.judge_latency else None,
                'missed': b.missed / due if due else 0.0,
                'saturated': b.saturated / b.commands if b.commands else 0.0}

    def _beyond(self, figure, value):
        """The level a figure's value alone calls for."""
        p = self.plan
        if value is None:
            return OK
        if figure == 'rate':
            return ERROR if value < p.error_rate else WARN if value < p.min_rate else OK
        limits = {'latency': (p.max_latency, p.error_latency),
                  'missed': (p.max_missed, p.error_missed),
                  'saturated': (p.max_saturated, p.error_saturated)}[figure]
        return ERROR if value > limits[1] else WARN if value > limits[0] else OK

    def _close(self, b):
        p = self.plan
        end = b.start + p.bin
        t = self.totals
        t['commands'] += b.commands
        t['missed'] += b.missed
        t['saturated'] += b.saturated
        self.recent = (self.recent + [b])[-max(1, round(p.hold / p.bin)):]
        self.sustained = {}
        for figure, value in self._bin_figures(b, p.bin).items():
            beyond = self._beyond(figure, value)
            for kind in (WARN, ERROR):
                key = (figure, kind)
                if beyond < kind:
                    self.since.pop(key, None)
                    continue
                self.since.setdefault(key, b.start)
                if end - self.since[key] >= p.hold - 1e-9:
                    self.sustained[figure] = kind
        level = max(self.sustained.values(), default=OK)
        self.level = level
        self.worst = max(self.worst, level)
        if level:
            self.seconds[WARN] += p.bin
            if level == ERROR:
                self.seconds[ERROR] += p.bin

    # -- report -----------------------------------------------------------------------------
    def figures(self):
        """{figure: value} over the last ``hold`` s of closed bins (rate and shares as shares of
        plan, latency in s or None); {} before the first bin has closed."""
        if not self.recent:
            return {}
        merged = _Bin(self.recent[0].start)
        for b in self.recent:
            merged.commands += b.commands
            merged.missed += b.missed
            merged.saturated += b.saturated
            merged.latencies += b.latencies
        return self._bin_figures(merged, len(self.recent) * self.plan.bin)

    def run_seconds(self):
        """s from the first command to the latest time given."""
        return self.now - self.started if self.started is not None else 0.0

    def run_figures(self):
        """{figure: value} over the whole run, as :meth:`figures`."""
        t = self.totals
        b = self._bin
        commands = t['commands'] + (b.commands if b else 0)
        missed = t['missed'] + (b.missed if b else 0)
        saturated = t['saturated'] + (b.saturated if b else 0)
        elapsed = self.run_seconds()
        p = self.plan
        due = commands + missed
        return {'rate': commands / elapsed * p.period if elapsed > 0 else None,
                'latency': self._histogram_p99() if p.judge_latency else None,
                'missed': missed / due if due else 0.0,
                'saturated': saturated / commands if commands else 0.0}

    def _histogram_p99(self):
        total = sum(self._histogram)
        if not total:
            return None
        rank = math.ceil(0.99 * total)
        seen = 0
        for i, n in enumerate(self._histogram):
            seen += n
            if seen >= rank:
                return (i + 1) * LATENCY_BUCKET  # the bucket's upper edge: never flatters
        return None

    def describe(self, figures):
        """``figures`` as one line: ``rate 71 % of 357 Hz, latency p99 14.2 ms, …``."""
        p = self.plan
        parts = []
        if figures.get('rate') is not None:
            parts.append(f'rate {figures["rate"] * 100:.0f} % of {1 / p.period:.0f} Hz')
        if figures.get('latency') is not None:
            parts.append(f'latency p99 {figures["latency"] * 1e3:.1f} ms')
        parts.append(f'missed {figures.get("missed", 0.0) * 100:.1f} %')
        parts.append(f'saturated {figures.get("saturated", 0.0) * 100:.1f} %')
        return ', '.join(parts)

    def message(self):
        """One line: in plan, or which figures are out and by how much against which limit."""
        if self.started is None:
            return 'no command yet'
        if not self.recent:
            return 'measuring'
        if self.level == OK:
            return f'in plan: {self.describe(self.figures())}'
        p = self.plan
        limits = {'rate': f'plan ≥ {p.min_rate * 100:.0f} %, error < {p.error_rate * 100:.0f} %',
                  'latency': f'plan ≤ {p.max_latency * 1e3:g} ms, error > '
                             f'{p.error_latency * 1e3:g} ms',
                  'missed': f'plan ≤ {p.max_missed * 100:g} %, error > '
                            f'{p.error_missed * 100:g} %',
                  'saturated': f'plan ≤ {p.max_saturated * 100:g} %, error > '
                               f'{p.error_saturated * 100:g} %'}
        out = '; '.join(f'{f} {LEVEL_NAMES[self.sustained[f]]} ({limits[f]})'
                        for f in FIGURES if f in self.sustained)
        return (f'out of plan for {p.hold:g} s or more: {out}; last {p.hold:g} s: '
                f'{self.describe(self.figures())}')
