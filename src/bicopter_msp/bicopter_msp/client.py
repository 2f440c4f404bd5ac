"""The host side of an MSP session: identify, poll telemetry, run transactions, keep RC alive.

ROS-free and I/O-free: the link thread calls :meth:`BoardClient.on_connect`,
:meth:`~BoardClient.on_frames` and :meth:`~BoardClient.tick` with the current time, and the
client writes through the ``send(bytes)`` it was given. Other threads may call
:meth:`~BoardClient.transact`, :meth:`~BoardClient.set_rc` and :meth:`~BoardClient.set_rates`:
those only queue work under a lock, applied by the link thread at its next tick, and return at
once (``transact`` a ``concurrent.futures.Future``).

Identification: IDENT (MultiWii) and API_VERSION + FC_VARIANT (Betaflight) are all asked; the one
the board answers (the other gets ``$M!``) fixes the dialect unless it was given. A board that
answers API_VERSION is Betaflight only when its FC_VARIANT is ``BTFL``: any other variant (iNav's
``INAV``, or none) is refused at once (state :data:`UNSUPPORTED`, :attr:`BoardClient.refusal`
says what was found and the dialects spoken), since its messages are not Betaflight's. A
Betaflight board is also asked BOARD_INFO (its identifier tells the simulator, whose
accelerometer has its own scale). Then the PID table is read, and once it is in, on MultiWii the
RC tuning (each asked again every :data:`PID_RETRY` s until it arrives: a lost reply must not
leave the session without a table; a board that answers RC_TUNING with ``$M!`` is not asked
again); polling starts with the PID read. A new connection forgets everything about the previous
board (PID table, identity, round trips, commands it lacked) before anything can use it.

A polled command the board answers with :data:`~.plan.UNSUPPORTED_AFTER` error replies in a row
leaves the plan (:meth:`.plan.Poller.on_error`); the listener's ``on_unsupported(cmd)`` hears it
once.

Each pass sends, in this order: the SET_RAW_RC keep-alive when due (on its own cadence, never
behind polls), queued transactions, then polls up to ``max_in_flight`` outstanding, RAW_IMU
before the rest (:class:`~.plan.Poller`: the priority order, and the slot an acknowledged
keep-alive holds). The gaps between RC frames as sent are measured
(:attr:`BoardClient.rc_gap_max`).
"""

from concurrent.futures import Future
from dataclasses import dataclass
import threading

from . import payloads as m
from .codec import TO_BOARD, encode_v1
from .plan import MAX_IN_FLIGHT, RC_ACK, REPLY_TIMEOUT, Poller, reply_limit
from .timing import ReplyTiming

#: Seconds between reads of the PID table while the board's table is not known.
PID_RETRY = 1.0

DISCONNECTED = 'disconnected'
IDENTIFYING = 'identifying'
READY = 'ready'
UNSUPPORTED = 'unsupported'
#: FC_VARIANT of the one API_VERSION dialect spoken.
BETAFLIGHT_VARIANT = 'BTFL'
SPOKEN = ('MultiWii 2.4 (answers IDENT) and Betaflight (FC_VARIANT BTFL); iNav and other '
          'variants are not read: their messages are not Betaflight\'s')


_HANDSHAKE = (m.IDENT, m.API_VERSION, m.FC_VARIANT, m.BOARD_INFO)


class MspRefused(Exception):
    """The board answered a request with an error frame (``$M!``: command unknown to it)."""


class MspTimeout(TimeoutError):
    """No reply within the transaction's timeout."""


@dataclass
class BoardInfo:
    """What identification found: ``dialect``, MultiWii ``ident`` or Betaflight ``api``,
    ``variant`` and ``board`` (:class:`~.payloads.BoardInfo`, None if not answered)."""

    dialect: str
    ident: object = None
    api: object = None
    variant: str = ''
    board: object = None

    def describe(self):
        if self.dialect == UNSUPPORTED:
            api = f' API {self.api.major}.{self.api.minor}' if self.api is not None else ''
            return f'{self.variant or "no FC_VARIANT"}{api} (unsupported)'
        if self.dialect == m.MULTIWII and self.ident is not None:
            v = self.ident.version
            return f'MultiWii {v // 100}.{v % 100} multitype {self.ident.multitype}'
        if self.api is not None:
            board = f' on {self.board.identifier}' if self.board is not None else ''
            return f'{self.variant or "Betaflight"} API {self.api.major}.{self.api.minor}{board}'
        return self.dialect


class _Txn:
    __slots__ = ('cmd', 'frame', 'expect', 'timeout', 'future', 'deadline')

    def __init__(self, cmd, frame, expect, timeout):
        self.cmd = cmd
        self.frame = frame
        self.expect = expect
        self.timeout = timeout
        self.future = Future()
        self.deadline = None


class BoardClient:
    """One board session.

    ``send(bytes)``: write to the link (called from the link thread). ``dialect``: ``'auto'``,
    ``'multiwii'`` or ``'betaflight'``. ``rates``: ``{cmd: Hz}`` telemetry plan. ``rc_hz``:
    SET_RAW_RC keep-alive rate while RC is set. ``max_in_flight``: polls outstanding at once
    (0 = the dialect's :data:`~.plan.MAX_IN_FLIGHT`); ``reply_timeout``: s after which a poll
    is counted lost (0 = the dialect's :data:`~.plan.REPLY_TIMEOUT`). ``listener``: object with
    optional ``on_message(msg, now, stamp)`` (``stamp`` = when the board took a polled sample, from
    :class:`~.timing.ReplyTiming`; ``now`` otherwise), ``on_state(state, info)`` and
    ``on_frame(frame, now)`` (every frame from the board, before it is decoded), all called
    on the link thread.
    """

    def __init__(self, send, dialect='auto', rates=None, rc_hz=25.0, reply_timeout=0.0,
                 max_in_flight=0, handshake_timeout=0.5, listener=None):
        self._send = send
        self.requested_dialect = dialect
        self.max_in_flight = max_in_flight
        self.reply_timeout = reply_timeout
        self.poller = Poller(rates or {}, max_in_flight or MAX_IN_FLIGHT[m.MULTIWII],
                             reply_timeout or REPLY_TIMEOUT[m.MULTIWII], rc_hz)
        self.handshake_timeout = handshake_timeout
        self.listener = listener
        self.timing = ReplyTiming()
        self.state = DISCONNECTED
        self.info = None
        self.pid = None
        self.rc_tuning = None  # MultiWii's RC_TUNING as last read
        self.refusal = ''  # why an identified board is not spoken to (state UNSUPPORTED)
        self._tuning_next = 0.0
        self._tuning_refused = False
        self._lock = threading.Lock()
        self._queue = []
        self._new_rates = None
        self._pending = []
        self._rc = None
        self._rc_restart = False
        self._rc_last = None
        self.rc_gap_max = 0.0  # largest gap between RC frames sent this session (s)
        self.rc_gap_window = 0.0  # largest since :meth:`take_rc_gap_window`
        self._hs_deadline = 0.0
        self._hs_answers = {}
        self._pid_next = 0.0
        self.last_frame_time = None
        self.n = {'replies': 0, 'error_replies': 0, 'decode_errors': 0, 'unsolicited': 0,
                  'acks': 0, 'handshakes': 0, 'txn_timeouts': 0, 'rc_sent': 0,
                  'requests_sent': 0, 'pid_reads': 0}
        self.last_decode_error = ''

    @property
    def dialect(self):
        """The board's dialect; before identification, and for a board refused, the one asked
        for (MultiWii's when ``auto``), whose limits and tables apply meanwhile."""
        if self.info is not None and self.info.dialect != UNSUPPORTED:
            return self.info.dialect
        return m.MULTIWII if self.requested_dialect == 'auto' else self.requested_dialect

    # --- calls from other threads -------------------------------------------------------
    def transact(self, msg_or_cmd, expect=True, timeout=0.3):
        """Queue a frame; return a Future for its reply Frame (None when ``expect`` is False).

        ``msg_or_cmd``: a typed message (sent as a command) or a command number (a read
        request). The future fails with :class:`MspRefused` on an error reply, with
        :class:`MspTimeout` without a reply, with ``ConnectionError`` if the link is down.
        """
        if isinstance(msg_or_cmd, int):
            cmd, payload = msg_or_cmd, b''
        else:
            cmd, payload = msg_or_cmd.CMD, msg_or_cmd.to_payload(self.dialect)
        txn = _Txn(cmd, encode_v1(cmd, payload, TO_BOARD), cmd if expect else None, timeout)
        with self._lock:
            if self.state == DISCONNECTED:
                txn.future.set_exception(ConnectionError('board not connected'))
            else:
                self._queue.append(txn)
        return txn.future

    def set_rc(self, channels):
        """Channels (wire order, µs) to keep sending as SET_RAW_RC; None stops the override."""
        new = None if channels is None else tuple(int(c) for c in channels)
        with self._lock:
            if new != self._rc:
                if self._rc is None:
                    self._rc_restart = True  # the first frame at once; changes wait their turn
                self._rc = new

    @property
    def rc(self):
        return self._rc

    @property
    def rc_hz(self):
        """The keep-alive rate (Hz); 0 sends none."""
        return self.poller.rc_hz

    @rc_hz.setter
    def rc_hz(self, hz):
        self.poller.rc_hz = hz

    def set_rates(self, rates):
        """A new poll plan ``{cmd: Hz}``, applied at the next tick."""
        with self._lock:
            self._new_rates = dict(rates)

    # --- link-thread side --------------------------------------------------------------
    def on_connect(self, now):
        """A new port: nothing of the previous board is kept."""
        self.poller.reset()
        self.timing.reset()
        self.info = None
        self.pid = None
        self.rc_tuning = None
        self.refusal = ''
        self._tuning_refused = False
        self._rc_last = None
        self.rc_gap_max = self.rc_gap_window = 0.0
        self._hs_answers = {}
        self._set_state(IDENTIFYING)
        self._hs_deadline = 0.0

    def on_disconnect(self, now):
        with self._lock:
            dead = self._queue + self._pending
            self._queue = []
            self._pending = []
        for txn in dead:
            if not txn.future.done():
                txn.future.set_exception(ConnectionError('link lost'))
        self.poller.reset()
        self.pid = None
        self.rc_tuning = None
        self._set_state(DISCONNECTED)

    def tick(self, now):
        """Send what is due: handshake, the RC keep-alive, queued transactions, polls."""
        self._expire(now)
        if self.state == IDENTIFYING and now >= self._hs_deadline:
            self._handshake(now)
        if self.state == READY and self.pid is None and now >= self._pid_next:
            self._read_pid(now)
        if self.state == READY and self.dialect == m.MULTIWII and self.pid is not None and \
                self.rc_tuning is None and not self._tuning_refused and now >= self._tuning_next:
            self._read_rc_tuning(now)
        with self._lock:
            queue, self._queue = self._queue, []
            rc = self._rc
            restart, self._rc_restart = self._rc_restart, False
            rates, self._new_rates = self._new_rates, None
        if rates is not None:
            self.poller.set_rates(rates)
        if restart:
            self.poller.rc_restart()
        if self.state == READY and rc is not None and self.poller.take_rc(now):
            self._send(encode_v1(m.SET_RAW_RC, m.SetRawRc(rc).to_payload(self.dialect)))
            self.n['rc_sent'] += 1
            if self._rc_last is not None:
                gap = now - self._rc_last
                self.rc_gap_max = max(self.rc_gap_max, gap)
                self.rc_gap_window = max(self.rc_gap_window, gap)
            self._rc_last = now
        for txn in queue:
            self._send(txn.frame)
            if txn.expect is None:
                txn.future.set_result(None)
            else:
                txn.deadline = now + txn.timeout
                self._pending.append(txn)
        if self.state == READY:
            for cmd in self.poller.take(now, len(self._pending), rc is not None):
                self._send(m.request(cmd))
                self.n['requests_sent'] += 1

    def rc_due(self, now):
        """Whether an RC frame is due at ``now`` (its content is decided while it is; the frame
        itself may wait for the previous one's acknowledgement, :meth:`.plan.Poller.take_rc`)."""
        return self.state == READY and self.poller.rc_due(now)

    def take_rc_gap_window(self):
        """The largest RC gap since the last call (s), and start a new window."""
        gap, self.rc_gap_window = self.rc_gap_window, 0.0
        return gap

    def payload_limit(self):
        """The largest reply payload expected now: that of the replies awaited and planned
        (a corrupted length byte above it is dropped at once instead of holding the frames
        behind it); the dialect's largest reply while identifying."""
        if self.state != READY:
            return m.MAX_REPLY[m.BETAFLIGHT]
        cmds = ({c for c, _, _ in self.poller.in_flight} | set(self.poller.commands) |
                {t.expect for t in self._pending} | {m.PID} |
                ({m.RC_TUNING} if self.dialect == m.MULTIWII else set()))
        return reply_limit(cmds, self.dialect)

    def on_frames(self, frames, now):
        for f in frames:
            if f.direction == TO_BOARD:
                continue
            self.last_frame_time = now
            cb = getattr(self.listener, 'on_frame', None)
            if cb is not None:
                cb(f, now)
            self._on_frame(f, now)

    # --- internals ---------------------------------------------------------------------
    def _set_state(self, state):
        if state != self.state:
            self.state = state
            cb = getattr(self.listener, 'on_state', None)
            if cb is not None:
                cb(state, self.info)

    def _handshake(self, now):
        self.n['handshakes'] += 1
        want = self.requested_dialect
        if want in ('auto', m.MULTIWII):
            self._send(m.request(m.IDENT))
        if want in ('auto', m.BETAFLIGHT):
            self._send(m.request(m.API_VERSION))
            self._send(m.request(m.FC_VARIANT))
        self._hs_deadline = now + self.handshake_timeout

    def _expire(self, now):
        self.poller.expire(now)
        late = [t for t in self._pending if t.deadline < now]
        if late:
            self._pending = [t for t in self._pending if t.deadline >= now]
            for t in late:
                self.n['txn_timeouts'] += 1
                t.future.set_exception(MspTimeout(f'no reply to {m.NAMES.get(t.expect, t.expect)}'
                                                  f' within {t.timeout:.2f} s'))

    def _on_frame(self, f, now):
        if self.state == IDENTIFYING:
            self._on_handshake_frame(f, now)
            return
        txn = next((t for t in self._pending if t.expect == f.cmd), None)
        if txn is None and f.cmd in _HANDSHAKE:
            return  # the dialect's other identification request, answered late or refused
        if txn is not None:
            self._pending.remove(txn)
        sent = self.poller.on_reply(f.cmd) if txn is None else None
        if sent is not None and f.cmd == m.SET_RAW_RC and not f.is_error:
            self.timing.on_reply(sent, now)
            self.n['acks'] += 1
            return
        if f.is_error:
            self.n['error_replies'] += 1
            if txn is not None:
                txn.future.set_exception(MspRefused(
                    f'board refused {m.NAMES.get(f.cmd, f.cmd)} (error reply)'))
            elif sent is not None and self.poller.on_error(f.cmd):
                cb = getattr(self.listener, 'on_unsupported', None)
                if cb is not None:
                    cb(f.cmd)
            return
        self.n['replies'] += 1
        if sent is not None:
            self.poller.on_ok(f.cmd)
        stamp = now if sent is None else self.timing.on_reply(sent, now)
        if txn is not None:
            txn.future.set_result(f)
        elif sent is None:
            if f.cmd >= 200 and not f.payload:
                self.n['acks'] += 1
                return
            self.n['unsolicited'] += 1
        self._publish(f, now, stamp)

    def _publish(self, f, now, stamp):
        try:
            msg = m.decode(f, self.dialect)
        except m.PayloadError as exc:
            self.n['decode_errors'] += 1
            self.last_decode_error = str(exc)
            return
        if msg is None:
            return
        if isinstance(msg, m.Pid):
            self.pid = msg
        elif isinstance(msg, m.RcTuning):
            self.rc_tuning = msg
        cb = getattr(self.listener, 'on_message', None)
        if cb is not None:
            cb(msg, now, stamp)

    def _on_handshake_frame(self, f, now):
        if f.cmd not in _HANDSHAKE:
            return
        self._hs_answers[f.cmd] = f
        ident = self._hs_answers.get(m.IDENT)
        api = self._hs_answers.get(m.API_VERSION)
        try:
            if ident is not None and not ident.is_error:
                self.info = BoardInfo(m.MULTIWII, ident=m.Ident.from_payload(ident.payload))
            elif api is not None and not api.is_error:
                variant = self._hs_answers.get(m.FC_VARIANT)
                if variant is None and self.requested_dialect != m.MULTIWII:
                    return  # wait for FC_VARIANT
                name = ('' if variant is None or variant.is_error
                        else m.FcVariant.from_payload(variant.payload).identifier)
                if name != BETAFLIGHT_VARIANT:
                    return self._refuse(m.ApiVersion.from_payload(api.payload), name)
                if f.cmd == m.FC_VARIANT or (f.cmd == m.API_VERSION and variant is not None):
                    self._send(m.request(m.BOARD_INFO))
                    return  # wait for BOARD_INFO (or its error reply)
                board = self._hs_answers.get(m.BOARD_INFO)
                if board is None:
                    return
                self.info = BoardInfo(m.BETAFLIGHT, api=m.ApiVersion.from_payload(api.payload),
                                      variant=name, board=None if board.is_error else
                                      m.BoardInfo.from_payload(board.payload))
            else:
                return
        except m.PayloadError as exc:
            self.n['decode_errors'] += 1
            self.last_decode_error = str(exc)
            return
        if self.requested_dialect not in ('auto', self.info.dialect):
            self.info = BoardInfo(self.requested_dialect, self.info.ident, self.info.api,
                                  self.info.variant, self.info.board)
        self.poller.max_in_flight = self.max_in_flight or MAX_IN_FLIGHT[self.dialect]
        self.poller.reply_timeout = self.reply_timeout or REPLY_TIMEOUT[self.dialect]
        self.poller.rc_acked = RC_ACK[self.dialect]
        self._set_state(READY)
        self._read_pid(now)

    def _refuse(self, api, variant):
        """An API_VERSION board that is not Betaflight: identified, never spoken to."""
        found = (f'FC_VARIANT {variant!r}' if variant else 'no FC_VARIANT (error reply)')
        self.info = BoardInfo(UNSUPPORTED, api=api, variant=variant)
        self.refusal = (f'board answers MSP API {api.major}.{api.minor} with {found}: not a '
                        f'dialect the bridge speaks, which are {SPOKEN}')
        self._set_state(UNSUPPORTED)

    def _read_pid(self, now):
        self.n['pid_reads'] += 1
        self._pid_next = now + PID_RETRY
        self.transact(m.PID, timeout=0.5)

    def _read_rc_tuning(self, now):
        self._tuning_next = now + PID_RETRY
        self.transact(m.RC_TUNING, timeout=0.5).add_done_callback(self._rc_tuning_answer)

    def _rc_tuning_answer(self, fut):
        if isinstance(fut.exception(), MspRefused):
            self._tuning_refused = True  # a build without RC_TUNING: never asked again
