"""One settings write: SET_PID (or SET_RC_TUNING), its acknowledgement and the read-back. ROS-free,
time passed in.

The board's answers decide the outcome; the session feeds them in and, while a write is open,
holds its telemetry polls so the two frames do not queue behind them (on Betaflight every queued
poll costs a 10 ms serial task).

- read back equal to what was sent → success;
- read back different → failure, naming what the board holds (it keeps its own limits);
- an error reply to SET_PID → failure (the board does not know SET_PID);
- SET_PID acknowledged but no read-back within the wait → **success**: the board took the write
  (a write the board acknowledged is never reported as refused); the table is read again and the
  parameters follow what the board then holds;
- neither within the wait, or the link lost before any answer → failure.

The wait (``timeout``) is chosen by the caller from the measured reply latency
(:meth:`~bicopter_msp.timing.ReplyTiming.wait`).
"""


class GainWrite:
    """The state of one SET_PID + PID transaction, started at ``now`` for ``table``
    (:class:`~bicopter_msp.payloads.Pid`), with ``timeout`` s for both answers. ``token`` is
    the caller's. ``names``: the write and the read-back as messages name them (SET_RC_TUNING
    and RC_TUNING for an :class:`~bicopter_msp.payloads.RcTuning`)."""

    def __init__(self, table, now, timeout, token=None, names=('SET_PID', 'PID')):
        self.table = table
        self.token = token
        self.set_name, self.get_name = names
        self.started = now
        self.deadline = now + timeout
        self.timeout = timeout
        self.acked = False
        self.ack_latency = None
        self.readback_latency = None
        self.readback = None
        self.done = False
        self.ok = False
        self.message = ''
        self.reread = False  # the table must be read again (outcome without a read-back)

    def on_ack(self, now):
        """SET_PID's empty reply arrived."""
        if not self.done:
            self.acked = True
            self.ack_latency = now - self.started

    def on_refused(self, now):
        """The write got an error reply."""
        self._end(False, f'board refused {self.set_name} (error reply: it does not take it over '
                         f'MSP)')

    def on_readback(self, pid, now):
        """The table read after the write (a :class:`~.messages.Pid` or an
        :class:`~.messages.RcTuning`)."""
        if self.done:
            return
        self.readback = pid
        self.readback_latency = now - self.started
        timing = self._timing()
        acked = f'acknowledged {self.set_name} but ' if self.acked else ''
        if pid.to_payload() == self.table.to_payload():
            self._end(True, f'board holds the new {self._what} ({timing})')
        elif hasattr(pid, 'gains'):
            diff = [(i, a, b) for i, (a, b) in enumerate(zip(self.table.gains, pid.gains))
                    if a != b]
            i, sent, back = diff[0] if diff else (0, (), ())
            self._end(False, f'board {acked}holds other gains: row {i} read back {back}, sent '
                             f'{sent} ({timing})')
        else:
            self._end(False, f'board {acked}holds other settings: read back '
                             f'{tuple(pid.to_payload())}, sent {tuple(self.table.to_payload())} '
                             f'({timing})')

    @property
    def _what(self):
        return 'gains' if hasattr(self.table, 'gains') else 'settings'

    def on_lost(self, now):
        """The link went down before the transaction ended."""
        if self.done:
            return
        if self.acked:
            self.reread = True
            self._end(True, f'board acknowledged {self.set_name} after '
                            f'{1e3 * self.ack_latency:.0f} ms; the link was lost before the '
                            f'read-back, the {self._what} are read again on reconnect')
        else:
            self._end(False, f'link lost before the board answered {self.set_name}')

    def tick(self, now):
        """Apply the deadline."""
        if self.done or now <= self.deadline:
            return
        self.reread = True
        if self.acked:
            self._end(True, f'board acknowledged {self.set_name} after '
                            f'{1e3 * self.ack_latency:.0f} ms; no {self.get_name} read-back within '
                            f'{self.timeout:.2f} s, the {self._what} are read again')
        else:
            self._end(False, f'no answer to {self.set_name} or {self.get_name} within '
                             f'{self.timeout:.2f} s (the {self._what} are read again to see what '
                             f'the board holds)')

    def _timing(self):
        ack = (f'acknowledged after {1e3 * self.ack_latency:.0f} ms' if self.acked
               else 'no acknowledgement')
        return f'{ack}, read back after {1e3 * self.readback_latency:.0f} ms'

    def _end(self, ok, message):
        if not self.done:
            self.done = True
            self.ok = ok
            self.message = message
