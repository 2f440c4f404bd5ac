"""Link timing: when a polled sample was taken, and how long replies take. ROS-free, time in.

A reply is read when the host's port hands it over, which is not when the board sampled it: a USB
serial adapter holds bytes until its latency timer expires (FTDI: 16 ms by default) or its buffer
fills, then releases several replies in one burst, so arrival times bunch up and the gaps between
them stop being the gaps between samples. The board answers a request within its handling delay
(MultiWii ≤ one 2.8 ms loop, Betaflight ≤ one 10 ms serial task, plus the requests queued ahead),
so the request's send time is a better clock. The model: the sample was taken half the shortest
recent round trip after its request left (the request's share of a symmetric link),
``stamp = sent + min_rtt / 2``, never later than the arrival. Sample intervals then follow the
poll schedule instead of the adapter's bursts.

The same round trips give the wait of a transaction: a multiple of the recent 90th percentile.
"""

from collections import deque


class ReplyTiming:
    """Round trips of answered polls.

    ``window``: seconds over which the shortest round trip is taken; ``history``: samples kept
    for the percentile.
    """

    def __init__(self, window=2.0, history=64):
        self.window = window
        self._recent = deque()  # (arrival, rtt), arrival increasing
        self._history = deque(maxlen=history)
        self.last_rtt = None

    def reset(self):
        """Forget the link (after a reconnect: another board, maybe another adapter)."""
        self._recent.clear()
        self._history.clear()
        self.last_rtt = None

    def on_reply(self, sent, arrival):
        """A poll sent at ``sent`` was answered at ``arrival`` (s); returns its sample time."""
        rtt = max(0.0, arrival - sent)
        self.last_rtt = rtt
        self._history.append(rtt)
        recent = self._recent
        while recent and recent[0][0] < arrival - self.window:
            recent.popleft()
        while recent and recent[-1][1] >= rtt:
            recent.pop()  # a monotone queue: the front is the window's minimum
        recent.append((arrival, rtt))
        return min(arrival, sent + 0.5 * recent[0][1])

    @property
    def min_rtt(self):
        """Shortest round trip in the window (s), None before the first reply."""
        return self._recent[0][1] if self._recent else None

    def rtt_quantile(self, q=0.9):
        """The ``q`` quantile of the recent round trips (s), None before the first reply."""
        if not self._history:
            return None
        s = sorted(self._history)
        return s[min(len(s) - 1, int(q * len(s)))]

    def wait(self, floor, factor=3.0):
        """How long to wait for a reply: at least ``floor``, else ``factor`` × the recent 90th
        percentile round trip (s)."""
        q = self.rtt_quantile(0.9)
        return floor if q is None else max(floor, factor * q)
