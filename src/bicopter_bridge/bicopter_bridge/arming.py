"""Arming: the arm state the bridge asks of the board, and when it gives up. ROS-free, time in.

The rule: **arming never comes back by itself.** The bridge wants the board armed only between an
arm request that the board confirmed (STATUS reports the ARM box) and the first of: a disarm
request, a lost link, the board reporting disarmed on its own (a reboot, its failsafe, its own
switch), setpoints going stale, or — with AUX arming — a gap in the RC keep-alive longer than the
board's override lapse (a board that fell back to its receiver or failsafe may have disarmed, and
an AUX held high would arm it again when the frames resume). After any of these it wants
*disarmed* and keeps sending the disarmed state; only a new request arms again, once the board is
up. A disarm the board does not confirm is an error (``DISARM_FAILED``, ERROR on /diagnostics and
in the service reply) and is never reverted: the bridge keeps sending the disarmed state, and
refuses arm requests, until the board reports disarmed.

An arm request first waits for a STATUS taken after it: if the board reports arming-disable
flags (Betaflight names them, :mod:`bicopter_msp.flags`; they are passed in as names) the request
is refused with their names before anything is sent — raising Betaflight's arm switch while a
flag is set would latch ARMSWITCH until the switch is cycled. MultiWii reports none and gives no
reason.

What the RC carries (:meth:`Arming.rc_intent`): with AUX arming the channel is high exactly while
the state is ``ARMING`` (after that check) or ``ARMED``. With stick arming the arm gesture
(throttle low, yaw right) is given while ``ARMING`` (after the check), the disarm gesture
(throttle low, yaw left) while ``DISARMING``, ``DISARM_FAILED`` or whenever the board reports
armed against the bridge's wish; otherwise the sticks follow the setpoints.

The arm gesture is given again within the request's timeout: the board acts once per steady
stick position (MultiWii when ``rcDelayCommand`` reaches 20 RC cycles, 0.45 s; Betaflight after
``ARM_DELAY_MS``, 0.5 s), so a gesture that ended while MultiWii calibrated its gyro after
power-up would never arm it however long it is held, as a pilot who keeps the stick in the
corner learns. The bridge holds it :data:`GESTURE_HOLD` s (doubled at each new try, for a board
slower than its nominal loop), lets the sticks follow the setpoints for :data:`GESTURE_REST` s
(a new stick position for the board), and gives it again.
"""

from dataclasses import dataclass

DISARMED = 'disarmed'
ARMING = 'arming'
ARMED = 'armed'
DISARMING = 'disarming'
DISARM_FAILED = 'disarm_failed'

STICKS = 'sticks'
AUX = 'aux'

ARM_GESTURE = 'arm'
DISARM_GESTURE = 'disarm'

#: An RC frame with the arm request reaches the board within this (s) of being sent.
RC_REACHES_BOARD = 0.1

#: Stick arming: the first hold of the arm gesture (s; doubled at each new try), and the rest
#: between two tries (s: several RC frames, more than one RC cycle of either firmware).
GESTURE_HOLD = 0.8
GESTURE_REST = 0.2

MULTIWII_REASON = ('MultiWii gives no reason: it refuses while it calibrates its gyro after '
                   'power-up or is tilted more than 25°')


@dataclass(frozen=True)
class Outcome:
    """A finished request: its ``token``, ``ok`` and a ``message`` for the caller."""

    token: object
    ok: bool
    message: str


@dataclass(frozen=True)
class Intent:
    """What the next RC frame asks: ``aux_high`` (the arm AUX channel) and ``gesture``
    (None, ``'arm'`` or ``'disarm'`` sticks)."""

    aux_high: bool = False
    gesture: str = None


class Arming:
    """The arming state machine of one bridge.

    ``method``: ``'sticks'`` or ``'aux'``. ``timeout``: s the board has to confirm an arm or a
    disarm. ``rc_lapse``: s without an RC frame after which the board drops the override
    (MultiWii ≈ 0.14, Betaflight 0.1). ``setpoint_timeout``: s
    without a setpoint (counted from the later of the last setpoint and the arming) after which
    the bridge disarms.
    """

    def __init__(self, method=STICKS, timeout=2.0, rc_lapse=0.14, setpoint_timeout=1.0):
        self.method = method
        self.timeout = timeout
        self.rc_lapse = rc_lapse
        self.setpoint_timeout = setpoint_timeout
        self.state = DISARMED
        self.ready = False
        self.board_armed = None  # unknown until a STATUS of this session
        self.board_flags = None  # Betaflight's arming-disable flag names, None on MultiWii
        self._waiting = []  # tokens of requests the current attempt answers
        self._deadline = None
        self._started = None
        self._checked = None
        self._gesture_end = None  # when the current hold of the arm gesture ends
        self._gestures = 0  # arm gestures given for the current request
        self._armed_since = None
        self._last_setpoint = None
        self._last_rc = None
        self._silent_reason = MULTIWII_REASON
        self.reason = ''  # why the last automatic disarm or failure happened
        self.events = []  # (number, time, text) of the last automatic transitions
        self._event_seq = 0
        self.n = {'arms': 0, 'disarms': 0, 'refusals': 0, 'auto_disarms': 0,
                  'disarm_failures': 0, 'rc_lapses': 0, 'arm_gestures': 0}
        self._done = []

    # --- what the RC carries, what the shell shows ----------------------------------------
    @property
    def want_armed(self):
        return self.state in (ARMING, ARMED)

    @property
    def asking(self):
        """True while the RC asks the board to arm (the AUX high or the arm gesture)."""
        return self.state == ARMED or (self.state == ARMING and self._checked is not None)

    @property
    def error(self):
        """True while a disarm is unconfirmed and the board may still be armed."""
        return self.state == DISARM_FAILED

    def rc_intent(self, now):
        """The arm part of the RC frame about to be sent at ``now`` (and note that it is sent).

        A gap since the previous frame longer than ``rc_lapse`` while AUX-armed first turns the
        want to disarmed, so this very frame already carries the disarmed state.
        """
        if self._last_rc is not None and now - self._last_rc > self.rc_lapse:
            self.n['rc_lapses'] += 1
            if self.method == AUX and self.want_armed:
                self._auto_disarm(now, f'RC keep-alive gap of {1e3 * (now - self._last_rc):.0f} '
                                       f'ms, longer than the board keeps the override '
                                       f'({1e3 * self.rc_lapse:.0f} ms)')
        self._last_rc = now
        if self.method == AUX:
            return Intent(aux_high=self.asking)
        if self.state == ARMING:
            return Intent(gesture=self._arm_gesture(now) if self.asking else None)
        if self.state in (DISARMING, DISARM_FAILED) or (self.state == DISARMED and
                                                         self.board_armed):
            return Intent(gesture=DISARM_GESTURE)
        return Intent()

    def _arm_gesture(self, now):
        """The arm gesture, or None during the rest between two tries of it."""
        if self._gesture_end is None or now >= self._gesture_end + GESTURE_REST:
            self._gesture_end = now + GESTURE_HOLD * 2 ** self._gestures
            self._gestures += 1
            self.n['arm_gestures'] += 1
        elif now >= self._gesture_end:
            return None
        return ARM_GESTURE

    def take_outcomes(self):
        """Requests answered since the last call (list of :class:`Outcome`)."""
        done, self._done = self._done, []
        return done

    # --- requests ---------------------------------------------------------------------------
    def request(self, arm, now, token=None, refusal=None):
        """An arm (``arm`` True) or disarm request; its :class:`Outcome` arrives through
        :meth:`take_outcomes` (at once when it is refused or already satisfied).

        ``refusal``: a reason the caller already has to refuse an arm (no RC override, throttle
        setpoint high). Disarm requests are never refused.
        """
        if arm:
            reason = refusal or self._arm_refusal(now)
            if reason:
                self.n['refusals'] += 1
                self._finish_one(token, False, reason)
                return
            if self.state == ARMED:
                self._finish_one(token, True, f'board armed (already, {self.method})')
                return
            self.state = ARMING
            self._waiting = [token]
            self._started = now
            self._checked = None  # the time a STATUS taken after the request allowed it
            self._gesture_end = None
            self._gestures = 0
            self._deadline = now + self.timeout
            return
        if not self.ready:
            self._finish_one(token, False, 'board not connected: the bridge wants it disarmed '
                                           'and sends the disarmed state once it is back')
            if self.state in (ARMING, ARMED):
                self._drop_arm(now, 'disarm requested while the board was not connected')
            return
        if self.state == DISARMED and self.board_armed is False:
            self._finish_one(token, True, 'board disarmed')
            return
        if self.state == ARMING:
            self._finish(False, 'cancelled by a disarm request')
        if self.state == DISARMING:
            self._waiting.append(token)
            return
        self._start_disarm(now, [token])

    def _arm_refusal(self, now):
        if not self.ready:
            return 'board not connected'
        if self.state == DISARM_FAILED:
            return (f'the last disarm is unconfirmed ({self.reason}); the bridge keeps sending '
                    f'the disarmed state until the board reports disarmed')
        if self.state == DISARMING:
            return 'a disarm is in progress'
        if self.state == ARMING:
            return 'an arm request is already in progress'
        if self.state == DISARMED and self.board_armed:
            return 'the board reports armed while the bridge is disarming it'
        return None

    # --- events from the link ---------------------------------------------------------------
    def on_connect(self, now):
        """The port opened: a board of unknown state until its first STATUS."""
        self.ready = False
        self.board_armed = None
        self.board_flags = None
        self._last_rc = None

    def on_ready(self, now, silent_reason=MULTIWII_REASON):
        """The board is identified; ``silent_reason`` explains a refusal that comes without
        arming-disable flags."""
        self.ready = True
        self._silent_reason = silent_reason

    def on_disconnect(self, now):
        """The link is lost (the board may have rebooted or be gone)."""
        self.ready = False
        self.board_armed = None
        self._last_rc = None
        if self.state in (ARMING, ARMED):
            self._drop_arm(now, 'link lost while ' + self.state)
        elif self.state == DISARMING:
            self._fail_disarm(now, 'link lost before the board confirmed the disarm')

    def on_setpoint(self, now):
        """A setpoint arrived."""
        self._last_setpoint = now

    def on_status(self, armed, flags, now, sampled=None):
        """A STATUS: the board reports ``armed`` and (Betaflight) arming-disable ``flags``
        (names; None on MultiWii). ``sampled``: when the board took it (default ``now``)."""
        sampled = now if sampled is None else sampled
        self.board_armed = armed
        self.board_flags = flags
        if self.state == ARMING:
            if armed:
                self.state = ARMED
                self._armed_since = now
                self.n['arms'] += 1
                self._finish(True, f'board armed ({self.method})')
            elif self._checked is None and sampled >= self._started:
                if flags:
                    self.n['refusals'] += 1
                    self.state = DISARMED
                    self._finish(False, f'board refuses to arm: {", ".join(flags)} '
                                        f'(arming-disable flags)')
                else:
                    self._checked = now
            elif self._checked is not None and flags and \
                    sampled >= self._checked + RC_REACHES_BOARD:
                self.n['refusals'] += 1
                self.state = DISARMED
                self._finish(False, f'board refused to arm: {", ".join(flags)} (arming-disable '
                                    f'flags)')
        elif self.state == ARMED and not armed:
            self._event(now, 'board disarmed by itself (reboot, failsafe or its own receiver); '
                             'arming needs a new request')
            self.state = DISARMED
        elif self.state == DISARMING and not armed:
            self.state = DISARMED
            self.n['disarms'] += 1
            self._finish(True, 'board disarmed')
        elif self.state == DISARM_FAILED and not armed:
            self._event(now, 'board reports disarmed after the failed disarm')
            self.state = DISARMED
        elif self.state == DISARMED and armed:
            self._auto_disarm(now, 'board reports armed but the bridge wants it disarmed')

    def tick(self, now):
        """Deadlines and stale setpoints."""
        if self.state == ARMING and now > self._deadline:
            self.state = DISARMED
            self.n['refusals'] += 1
            why = (f'arming-disable flags {", ".join(self.board_flags)}' if self.board_flags
                   else self._silent_reason)
            how = self.method
            if self.method == STICKS:
                k = self._gestures
                how += f', the gesture given {k} time{"s" if k != 1 else ""}'
            self._finish(False, f'board did not report armed within {self.timeout:.1f} s '
                                f'({how}); {why}')
        elif self.state == DISARMING and now > self._deadline:
            self._fail_disarm(now, f'board still reports armed {self.timeout:.1f} s after the '
                                   f'disarm')
        elif self.state == ARMED:
            since = max(self._armed_since, self._last_setpoint or self._armed_since)
            if now - since > self.setpoint_timeout:
                self._auto_disarm(now, f'setpoints stale for {now - since:.1f} s')

    # --- internals --------------------------------------------------------------------------
    def _drop_arm(self, now, why):
        """Stop wanting armed without a disarm to confirm (the link is gone)."""
        if self.state == ARMING:
            self._finish(False, why)
        self.state = DISARMED
        self.n['auto_disarms'] += 1
        self._event(now, why + '; the bridge wants the board disarmed')

    def _auto_disarm(self, now, why):
        self.n['auto_disarms'] += 1
        self._event(now, why + '; disarming')
        if self.state == ARMING:
            self._finish(False, why)
        self._start_disarm(now, [])

    def _start_disarm(self, now, tokens):
        self.state = DISARMING
        self._waiting = list(tokens)
        self._deadline = now + self.timeout

    def _fail_disarm(self, now, why):
        self.state = DISARM_FAILED
        self.n['disarm_failures'] += 1
        self._event(now, why)
        self._finish(False, f'{why}; the bridge keeps sending the disarmed state (ERROR until the '
                            f'board reports disarmed)')

    def _event(self, now, text):
        self.reason = text
        self._event_seq += 1
        self.events.append((self._event_seq, now, text))
        del self.events[:-20]

    def _finish(self, ok, message):
        for token in self._waiting:
            self._done.append(Outcome(token, ok, message))
        self._waiting = []

    def _finish_one(self, token, ok, message):
        self._done.append(Outcome(token, ok, message))
