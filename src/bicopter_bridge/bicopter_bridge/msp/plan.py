"""Poll plans: which telemetry to request how often, what it costs on the wire, and the scheduler.

A UART at ``baud`` with 8N1 framing carries ``baud / 10`` bytes/s each way (11 520 B/s at 115200).
A v1 frame costs 6 bytes plus its payload. MultiWii also handles at most one MSP frame per
control loop (2.8 ms → 357 frames/s), SET_RAW_RC keep-alives included.
"""

from .messages import (ALTITUDE, ANALOG, ATTITUDE, BETAFLIGHT, MOTOR, MULTIWII, PID, RAW_IMU, RC,
                       SERVO, STATUS)

V1_OVERHEAD = 6

#: Reply payload sizes (bytes) per dialect.
REPLY_PAYLOAD = {
    MULTIWII: {RAW_IMU: 18, ATTITUDE: 6, ALTITUDE: 6, ANALOG: 7, MOTOR: 16, SERVO: 16, RC: 16,
               STATUS: 11, PID: 30},
    BETAFLIGHT: {RAW_IMU: 18, ATTITUDE: 6, ALTITUDE: 10, ANALOG: 9, MOTOR: 16, SERVO: 16, RC: 36,
                 STATUS: 22, PID: 15},
}
SET_RAW_RC_PAYLOAD = 16

#: Telemetry the bridge can poll, by parameter name.
POLLABLE = {'raw_imu': RAW_IMU, 'attitude': ATTITUDE, 'motor': MOTOR, 'servo': SERVO,
            'analog': ANALOG, 'status': STATUS, 'rc': RC, 'altitude': ALTITUDE}

#: Named plans (Hz per item) documented in docs/bridge.md.
PLANS = {
    'default': {'raw_imu': 100, 'attitude': 50, 'motor': 20, 'servo': 20, 'analog': 5,
                'status': 5},
    'imu_fast': {'raw_imu': 250, 'attitude': 25, 'motor': 10, 'servo': 10, 'analog': 2,
                 'status': 2},
    'telemetry': {'raw_imu': 50, 'attitude': 50, 'motor': 50, 'servo': 50, 'analog': 10,
                  'status': 10, 'rc': 10, 'altitude': 10},
}


def bytes_per_second(baud):
    """Payload-carrying bytes per second of an 8N1 UART."""
    return baud / 10.0


def budget(rates, dialect=MULTIWII, baud=115200, rc_hz=0.0, loop_hz=357.0):
    """Wire cost of a plan.

    ``rates`` = ``{item: Hz}`` (items of :data:`POLLABLE`). Returns a dict with ``rows`` =
    ``[(item, Hz, request B/s, reply B/s)]``, ``up`` (host → board B/s, requests + SET_RAW_RC at
    ``rc_hz``), ``down`` (board → host B/s), ``frames`` (frames/s the board must handle),
    ``capacity`` (B/s each way), ``load`` = max(up, down)/capacity and ``frame_load`` = frames /
    ``loop_hz`` (MultiWii's one frame per loop).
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
        rows.append(('set_raw_rc', rc_hz, rc, 0.0))
        up += rc
        frames += rc_hz
    cap = bytes_per_second(baud)
    return {'rows': rows, 'up': up, 'down': down, 'frames': frames, 'capacity': cap,
            'load': max(up, down) / cap, 'frame_load': frames / loop_hz}


def plan_refusal(rates, baud=115200, rc_hz=0.0, max_load=0.9, loop_hz=357.0):
    """Why a plan does not fit the link, or None: more than ``max_load`` of the UART's bytes in
    either direction, or more frames per second than MultiWii's one per loop."""
    b = budget(rates, MULTIWII, baud, rc_hz, loop_hz)
    if b['load'] > max_load:
        return (f'needs {max(b["down"], b["up"]):.0f} B/s, more than {100 * max_load:.0f}% of '
                f'the {b["capacity"]:.0f} B/s of {baud} baud')
    if b['frame_load'] > 1.0:
        return (f'needs {b["frames"]:.0f} frames/s; MultiWii answers one per loop '
                f'({loop_hz:.0f}/s)')
    return None


class Poller:
    """Decides which telemetry request to send when; ROS-free, time passed in (s).

    ``rates`` = ``{cmd: Hz}``. At most ``max_in_flight`` requests wait for replies; one that gets
    no reply within ``reply_timeout`` is counted and its slot freed. A late item is sent as soon
    as a slot is free and never sent twice to catch up.
    """

    def __init__(self, rates, max_in_flight=2, reply_timeout=0.1):
        self.max_in_flight = max_in_flight
        self.reply_timeout = reply_timeout
        self.in_flight = []  # [(cmd, deadline)]
        self.sent = {}
        self.received = {}
        self.timeouts = {}
        self.set_rates(rates)

    def set_rates(self, rates):
        """A new plan ``{cmd: Hz}``; counters of known commands are kept."""
        self._period = {cmd: 1.0 / hz for cmd, hz in rates.items() if hz > 0}
        self._due = dict.fromkeys(self._period, 0.0)
        for cmd in self._period:
            for counter in (self.sent, self.received, self.timeouts):
                counter.setdefault(cmd, 0)

    def reset(self):
        """Forget requests in flight (after a reconnect)."""
        self.in_flight.clear()
        for cmd in self._due:
            self._due[cmd] = 0.0

    def expire(self, now):
        """Drop requests older than the reply timeout; return their commands."""
        gone = [c for c, d in self.in_flight if d < now]
        if gone:
            self.in_flight = [(c, d) for c, d in self.in_flight if d >= now]
            for c in gone:
                if c in self.timeouts:
                    self.timeouts[c] += 1
        return gone

    def take(self, now, slots_used=0):
        """Commands to request now (most overdue first), marked in flight."""
        out = []
        free = self.max_in_flight - len(self.in_flight) - slots_used
        if free <= 0:
            return out
        due = sorted((d, c) for c, d in self._due.items() if d <= now)
        for d, c in due[:free]:
            p = self._period[c]
            nxt = d + p
            self._due[c] = nxt if nxt > now - p else now + p
            self.in_flight.append((c, now + self.reply_timeout))
            self.sent[c] += 1
            out.append(c)
        return out

    def on_reply(self, cmd):
        """A reply (or error reply) to ``cmd`` arrived; True if it answered a poll."""
        for i, (c, _) in enumerate(self.in_flight):
            if c == cmd:
                del self.in_flight[i]
                if c in self.received:
                    self.received[c] += 1
                return True
        return False

