"""Poll plans: which telemetry to request how often, what it costs on the wire, and the scheduler.

A UART at ``baud`` with 8N1 framing carries ``baud / 10`` bytes/s each way (11 520 B/s at 115200).
A v1 frame costs 6 bytes plus its payload. Each dialect also has a pace: the frames per second it
handles at all, SET_RAW_RC keep-alives included.

- MultiWii 2.4's ``serialCom()`` handles one MSP frame per control loop: 2.8 ms → 357 frames/s.
- Betaflight's serial task runs at 100 Hz and processes one command per run (``msp_serial.c``:
  "process one command at a time"): 100 frames/s at best; the simulator answered 29–72 requests
  per second one at a time and 47–95 pipelined, depending on the host's load (docs/anchors.md). Its
  SET_RAW_RC is acknowledged, so the keep-alive also costs a reply.

A plan is budgeted in bytes and in frames per second against the dialect's pace; each dialect has
its own named plans, sized to leave a margin.
"""

from .payloads import (ALTITUDE, ANALOG, API_VERSION, ATTITUDE, BETAFLIGHT, BOARD_INFO,
                       FC_VARIANT, FC_VERSION, IDENT, MAX_REPLY, MOTOR, MULTIWII, PID, RAW_IMU,
                       RC, RC_TUNING, SERVO, SET_RAW_RC, STATUS, STATUS_EX)

V1_OVERHEAD = 6

#: Reply payload sizes (bytes) per dialect. Betaflight's are those of 4.5.2 (the capture in
#: ``test/data/betaflight_4.5.2_sitl``): STATUS 24 (22 before API 1.46), ALTITUDE 6, RC 36
#: (18 channels of its MSP receiver), ANALOG 9, PID 15. Acknowledgements of the v1 SET_*
#: commands (200–255) are empty.
REPLY_PAYLOAD = {
    MULTIWII: {RAW_IMU: 18, ATTITUDE: 6, ALTITUDE: 6, ANALOG: 7, MOTOR: 16, SERVO: 16, RC: 16,
               STATUS: 11, PID: 30, IDENT: 7, RC_TUNING: 7},
    BETAFLIGHT: {RAW_IMU: 18, ATTITUDE: 6, ALTITUDE: 6, ANALOG: 9, MOTOR: 16, SERVO: 16, RC: 36,
                 STATUS: 24, STATUS_EX: 24, PID: 15, API_VERSION: 3, FC_VARIANT: 4,
                 FC_VERSION: 3, BOARD_INFO: 57},
}
SET_RAW_RC_PAYLOAD = 16

#: Frames per second each dialect handles (its pace), and the share of it a plan may use.
PACE = {MULTIWII: 1e6 / 2800.0, BETAFLIGHT: 100.0}
MAX_FRAME_LOAD = {MULTIWII: 1.0, BETAFLIGHT: 0.8}
#: SET_RAW_RC gets an empty reply (6 bytes) from Betaflight, none from MultiWii.
RC_ACK = {MULTIWII: False, BETAFLIGHT: True}
#: Seconds without SET_RAW_RC after which the board drops the host's RC: MultiWii's
#: ``rcSerialCount`` (50, counted down 8 per RC cycle of 22.4 ms) lapses after 7 cycles, 0.14–0.16 s
#: after the last frame depending on where in a cycle it came (the early end is taken); Betaflight
#: flags RX loss (RXLOSS) after 100 ms.
RC_LAPSE = {MULTIWII: 0.14, BETAFLIGHT: 0.1}
#: Seconds after which an unanswered poll is counted lost, by default: MultiWii answers within a
#: 2.8 ms loop; the Betaflight simulator's round trips reached 96 ms (p90 50 ms) on a loaded host.
REPLY_TIMEOUT = {MULTIWII: 0.1, BETAFLIGHT: 0.25}
#: Requests pipelined at once by default: MultiWii buffers 64 input bytes; Betaflight handles one
#: per 10 ms task, so every request queued ahead of an RC frame delays it by 10 ms.
MAX_IN_FLIGHT = {MULTIWII: 4, BETAFLIGHT: 2}

#: Telemetry the bridge can poll, by parameter name.
POLLABLE = {'raw_imu': RAW_IMU, 'attitude': ATTITUDE, 'motor': MOTOR, 'servo': SERVO,
            'analog': ANALOG, 'status': STATUS, 'rc': RC, 'altitude': ALTITUDE}

#: Named plans (Hz per item) per dialect, documented in docs/bridge.md. With SET_RAW_RC at 25 Hz
#: the MultiWii default needs 225 of 357 frames/s, the Betaflight default 60 of 100.
PLANS = {
    MULTIWII: {
        'default': {'raw_imu': 100, 'attitude': 50, 'motor': 20, 'servo': 20, 'analog': 5,
                    'status': 5},
        'imu_fast': {'raw_imu': 250, 'attitude': 25, 'motor': 10, 'servo': 10, 'analog': 2,
                     'status': 2},
        'telemetry': {'raw_imu': 50, 'attitude': 50, 'motor': 50, 'servo': 50, 'analog': 10,
                      'status': 10, 'rc': 10, 'altitude': 10},
    },
    BETAFLIGHT: {
        'default': {'raw_imu': 20, 'attitude': 5, 'motor': 3, 'servo': 2, 'analog': 1,
                    'status': 4},
        'imu_fast': {'raw_imu': 40, 'attitude': 2, 'motor': 2, 'servo': 2, 'analog': 1,
                     'status': 3},
        'telemetry': {'raw_imu': 10, 'attitude': 10, 'motor': 5, 'servo': 5, 'analog': 2,
                      'status': 2, 'rc': 2, 'altitude': 1},
    },
}
PLAN_NAMES = tuple(PLANS[MULTIWII])


def plan_items(plan, dialect, custom=None):
    """``{item: Hz}`` of plan ``plan`` for ``dialect``; ``custom`` for plan ``'custom'``."""
    if plan == 'custom':
        return dict(custom or {})
    return dict(PLANS[dialect][plan])


def bytes_per_second(baud):
    """Payload-carrying bytes per second of an 8N1 UART."""
    return baud / 10.0


def budget(rates, dialect=MULTIWII, baud=115200, rc_hz=0.0):
    """Wire cost of a plan.

    ``rates`` = ``{item: Hz}`` (items of :data:`POLLABLE`). Returns a dict with ``rows`` =
    ``[(item, Hz, request B/s, reply B/s)]``, ``up`` (host → board B/s, requests + SET_RAW_RC at
    ``rc_hz``), ``down`` (board → host B/s, Betaflight's RC acks included), ``frames`` (frames/s
    the board must handle), ``capacity`` (B/s each way), ``load`` = max(up, down)/capacity,
    ``pace`` (the dialect's frames/s) and ``frame_load`` = frames / pace.
    """
    rows = []
    up = down = frames = 0.0
    for item, hz in rates.items():
        if not hz:
            continue
        size = REPLY_PAYLOAD[dialect][POLLABLE[item]]
        req = V1_OVERHEAD * hz
        rep = (V1_OVERHEAD + size) * hz
        rows.append((item, hz, req, rep))
        up += req
        down += rep
        frames += hz
    if rc_hz:
        rc = (V1_OVERHEAD + SET_RAW_RC_PAYLOAD) * rc_hz
        ack = V1_OVERHEAD * rc_hz if RC_ACK[dialect] else 0.0
        rows.append(('set_raw_rc', rc_hz, rc, ack))
        up += rc
        down += ack
        frames += rc_hz
    cap = bytes_per_second(baud)
    pace = PACE[dialect]
    return {'rows': rows, 'up': up, 'down': down, 'frames': frames, 'capacity': cap,
            'load': max(up, down) / cap, 'pace': pace, 'frame_load': frames / pace}


def plan_refusal(rates, dialect=MULTIWII, baud=115200, rc_hz=0.0, max_load=0.9):
    """Why a plan does not fit the link, or None: more than ``max_load`` of the UART's bytes in
    either direction, or more frames per second than the dialect's share of its pace
    (:data:`MAX_FRAME_LOAD`)."""
    b = budget(rates, dialect, baud, rc_hz)
    if b['load'] > max_load:
        return (f'needs {max(b["down"], b["up"]):.0f} B/s, more than {100 * max_load:.0f}% of '
                f'the {b["capacity"]:.0f} B/s of {baud} baud')
    limit = MAX_FRAME_LOAD[dialect] * b['pace']
    if b['frames'] > limit + 1e-9:
        what = ('MultiWii answers one per 2.8 ms loop' if dialect == MULTIWII else
                'Betaflight answers one per 10 ms serial task; plans may use 80%')
        return f'needs {b["frames"]:.0f} frames/s; {what} ({limit:.0f}/s)'
    return None


def reply_limit(cmds, dialect):
    """Largest payload among replies to ``cmds`` (what the parser need accept while they are
    awaited; a SET_* command's acknowledgement is empty); the dialect's largest reply when any of
    them has no known size."""
    table = REPLY_PAYLOAD[dialect]
    sizes = [0 if SET_RAW_RC <= c < 256 else table.get(c) for c in cmds]
    if any(s is None for s in sizes):
        return MAX_REPLY[dialect]
    return max(sizes, default=0)


#: Polled items served before the others, in this order: RAW_IMU feeds the estimator; STATUS
#: carries the board's arming state and its arming-disable flags. The rest is the board's own
#: telemetry. (The RC keep-alive comes before all of them.)
FIRST = (RAW_IMU, STATUS)
_RANK = {cmd: i for i, cmd in enumerate(FIRST)}
#: Error replies in a row after which a polled command is one the board does not have (a build
#: without servos answers SERVO with ``$M!``): it leaves the plan. A few, not one, so that a reply
#: corrupted into an error frame does not drop an item the board has.
UNSUPPORTED_AFTER = 3


class Poller:
    """Decides which request to send when; ROS-free, time passed in (s).

    ``rates`` = ``{cmd: Hz}``. The order, when the link cannot carry everything (a board slower
    than its pace, a host thread that ran late):

    1. the RC keep-alive (SET_RAW_RC every 1/``rc_hz`` s while the host has RC to send,
       :meth:`take_rc`), sent when due whatever else waits for a reply;
    2. the items of :data:`FIRST` (RAW_IMU, then STATUS);
    3. the other items, most overdue first.

    At most ``max_in_flight`` requests wait for replies; one that gets no reply within
    ``reply_timeout`` is counted and its slot freed. Where the board acknowledges SET_RAW_RC
    (``rc_acked``: Betaflight) the keep-alive holds a slot until its acknowledgement too, and
    while RC is on one slot is kept for it: a board that handles one command at a time then
    never has more than ``max_in_flight`` − 1 polls queued ahead of the next RC frame. A
    keep-alive due while the previous one is still unacknowledged waits for that
    acknowledgement, up to one period: a board slower than ``rc_hz`` then gets RC at its own
    pace instead of a queue of ever older frames, and a lost acknowledgement delays the next
    frame by one period at most. A late item is sent as soon as a slot is free and never sent
    twice to catch up. While :attr:`hold` is set (a gain transaction owns the link) no poll is
    sent; the keep-alive still is. A command answered with :data:`UNSUPPORTED_AFTER` error replies
    in a row leaves the plan for this board (:attr:`unsupported`; :meth:`reset` forgets it): its
    slots and bytes go to the others.
    """

    def __init__(self, rates, max_in_flight=2, reply_timeout=0.1, rc_hz=0.0, rc_acked=False):
        self.max_in_flight = max_in_flight
        self.reply_timeout = reply_timeout
        self.rc_hz = rc_hz
        self.rc_acked = rc_acked
        self.hold = False
        self.in_flight = []  # [(cmd, sent, deadline)], SET_RAW_RC included where acknowledged
        self.sent = {}
        self.received = {}
        self.timeouts = {}
        self.unsupported = set()
        self._errors = {}  # error replies in a row, per command
        self._dropped_hz = {}  # plan rate of each unsupported command, back on reset
        self._rc_next = 0.0
        self.set_rates(rates)

    def set_rates(self, rates):
        """A new plan ``{cmd: Hz}`` (commands the board lacks stay out); counters of known
        commands are kept."""
        live = {cmd: hz for cmd, hz in rates.items() if hz > 0}
        self._dropped_hz = {cmd: live.pop(cmd) for cmd in self.unsupported if cmd in live}
        self._period = {cmd: 1.0 / hz for cmd, hz in live.items()}
        self._due = dict.fromkeys(self._period, 0.0)
        for cmd in self._period:
            for counter in (self.sent, self.received, self.timeouts):
                counter.setdefault(cmd, 0)

    @property
    def commands(self):
        """The commands of the plan."""
        return tuple(self._period)

    def reset(self):
        """Forget requests in flight and the commands the board lacked (after a reconnect: it
        may be another board)."""
        self.in_flight.clear()
        self.hold = False
        self._rc_next = 0.0
        self._errors.clear()
        for cmd, hz in self._dropped_hz.items():
            self._period[cmd] = 1.0 / hz
        self._dropped_hz = {}
        self.unsupported.clear()
        self._due = dict.fromkeys(self._period, 0.0)

    def expire(self, now):
        """Drop requests older than the reply timeout; return their commands."""
        gone = [c for c, _, d in self.in_flight if d < now]
        if gone:
            self.in_flight = [e for e in self.in_flight if e[2] >= now]
            for c in gone:
                if c in self.timeouts:
                    self.timeouts[c] += 1
        return gone

    # --- the RC keep-alive ----------------------------------------------------------------
    def rc_restart(self):
        """RC starts (again): its first frame is due at once."""
        self._rc_next = 0.0

    def rc_due(self, now):
        """Whether a keep-alive is due at ``now``."""
        return self.rc_hz > 0 and now >= self._rc_next

    def take_rc(self, now):
        """Whether the keep-alive goes out now; if so it is marked sent (and in flight where
        acknowledged). The cadence is kept; after a stall the next frame is 1/``rc_hz`` on."""
        if not self.rc_due(now):
            return False
        if self.rc_acked and any(c == SET_RAW_RC and now - sent < 2.0 / self.rc_hz
                                 for c, sent, _ in self.in_flight):
            return False  # the previous frame still waits at the board
        self._rc_next = max(self._rc_next + 1.0 / self.rc_hz, now)
        if self.rc_acked:
            self.in_flight.append((SET_RAW_RC, now, now + self.reply_timeout))
        return True

    # --- polls ------------------------------------------------------------------------------
    def take(self, now, slots_used=0, rc_on=False):
        """Polls to send now, in priority order, marked in flight. ``slots_used``: requests of
        others (transactions) awaiting replies; ``rc_on``: the host sends RC (a slot is kept
        for it where it is acknowledged)."""
        out = []
        keep = 1 if rc_on and self.rc_acked and self.max_in_flight > 1 else 0
        free = self.max_in_flight - keep - len(self.in_flight) - slots_used
        if free <= 0 or self.hold:
            return out
        due = sorted((_RANK.get(c, len(FIRST)), d, c) for c, d in self._due.items() if d <= now)
        for _, d, c in due[:free]:
            p = self._period[c]
            nxt = d + p
            self._due[c] = nxt if nxt > now - p else now + p
            self.in_flight.append((c, now, now + self.reply_timeout))
            self.sent[c] += 1
            out.append(c)
        return out

    def on_reply(self, cmd):
        """A reply (or error reply) to ``cmd`` arrived: the time its request was sent if it
        answered a poll or an acknowledged keep-alive, else None."""
        for i, (c, sent, _) in enumerate(self.in_flight):
            if c == cmd:
                del self.in_flight[i]
                if c in self.received:
                    self.received[c] += 1
                return sent
        return None

    def on_ok(self, cmd):
        """A poll of ``cmd`` was answered (not with an error): its error count starts again."""
        self._errors.pop(cmd, None)

    def on_error(self, cmd):
        """A poll of ``cmd`` got an error reply; True when that makes it unsupported (once)."""
        if cmd not in self._period:
            return False
        self._errors[cmd] = self._errors.get(cmd, 0) + 1
        if self._errors[cmd] < UNSUPPORTED_AFTER:
            return False
        self.unsupported.add(cmd)
        self._dropped_hz[cmd] = 1.0 / self._period.pop(cmd)
        self._due.pop(cmd, None)
        return True
