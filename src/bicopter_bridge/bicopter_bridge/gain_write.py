"""One gain write: SET_PID, its acknowledgement and the PID read-back. ROS-free, time passed in.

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
    (:class:`~bicopter_msp.payloads.Pid`), with ``timeout`` s for both answers. ``token`` is the
    caller's."""

    def __init__(self, table, now, timeout, token=None):
        self.table = table
        self.token = token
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
        """SET_PID got an error reply."""
        self._end(False, 'board refused SET_PID (error reply: it does not take gains over MSP)')

    def on_readback(self, pid, now):
        """The PID table read after the write."""
        if self.done:
            return
        self.readback = pid
        self.readback_latency = now - self.started
        timing = self._timing()
        if pid.gains == self.table.gains:
            self._end(True, f'board holds the new gains ({timing})')
        else:
            diff = [(i, a, b) for i, (a, b) in enumerate(zip(self.table.gains, pid.gains))
                    if a != b]
            i, sent, back = diff[0] if diff else (0, (), ())
            acked = 'acknowledged SET_PID but ' if self.acked else ''
            self._end(False, f'board {acked}holds other gains: row {i} read back {back}, sent '
                             f'{sent} ({timing})')

    def on_lost(self, now):
        """The link went down before the transaction ended."""
        if self.done:
            return
        if self.acked:
            self.reread = True
            self._end(True, f'board acknowledged SET_PID after {1e3 * self.ack_latency:.0f} ms; '
                            f'the link was lost before the read-back, the gains are read again '
                            f'on reconnect')
        else:
            self._end(False, 'link lost before the board answered SET_PID')

    def tick(self, now):
        """Apply the deadline."""
        if self.done or now <= self.deadline:
            return
        self.reread = True
        if self.acked:
            self._end(True, f'board acknowledged SET_PID after {1e3 * self.ack_latency:.0f} ms; '
                            f'no PID read-back within {self.timeout:.2f} s, the gains are read '
                            f'again')
        else:
            self._end(False, f'no answer to SET_PID or PID within {self.timeout:.2f} s (the gains '
                             f'are read again to see what the board holds)')

    def _timing(self):
        ack = (f'acknowledged after {1e3 * self.ack_latency:.0f} ms' if self.acked
               else 'no acknowledgement')
        return f'{ack}, read back after {1e3 * self.readback_latency:.0f} ms'

    def _end(self, ok, message):
        if not self.done:
            self.done = True
            self.ok = ok
            self.message = message
