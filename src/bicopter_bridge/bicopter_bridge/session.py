"""The bridge's side of the board, on the link thread: one owner for every piece of board state.

ROS-free. :class:`~bicopter_bridge.link.SerialLink` drives a :class:`BridgeSession` with
``on_connect``, ``on_disconnect``, ``on_frames`` and ``tick`` (time passed in, s, monotonic);
everything about the board — the MSP client, the arming state machine (:mod:`.arming`), gain
writes (:mod:`.gain_write`), setpoints, RC channels, IMU units, counters — is read and written
on that thread only. Other threads (the ROS shell's callbacks) never touch it: they
:meth:`~BridgeSession.submit` commands to a queue the link thread applies at its next pass, and
those that need an answer pass a ``concurrent.futures.Future`` the link thread completes. What the
shell shows is :attr:`~BridgeSession.snapshot`, a new dict the link thread publishes a few times
a second, and :attr:`~BridgeSession.board_gains`, replaced whenever a PID table is read.

Telemetry goes out through ``out``, the shell's sink, on the link thread: ``imu(acc, gyro,
stamp)``, ``attitude(roll, pitch, yaw, stamp)``, ``actuators(motors, servos, stamp)`` (the
MOTOR and SERVO pulses as read, µs, None before the first), ``battery(volts, amps, stamp)`` and
``log(level, text)`` (stamps are monotonic seconds; units SI, axes FLU).
"""

from dataclasses import dataclass, field, replace
import math
import queue

from bicopter_msp import gains as gains_mod
from bicopter_msp import payloads as m
from bicopter_msp import rates as rates_mod
from bicopter_msp import units
from bicopter_msp.client import DISCONNECTED, READY, UNSUPPORTED, BoardClient, MspRefused
from bicopter_msp.flags import RXLOSS, names as flag_names
from bicopter_msp.plan import (MAX_IN_FLIGHT, POLLABLE, RC_LAPSE, REPLY_TIMEOUT, UNSUPPORTED_AFTER,
                               budget, plan_items, plan_refusal)
from bicopter_msp.rc import MAXCHECK, MINCHECK, RcMapper

from .arming import ARMED, AUX, DISARMED, MULTIWII_REASON, STICKS, Arming
from .gain_write import GainWrite
from .safety import bench_refusal

#: Seconds between snapshots, and between rate estimates.
SNAPSHOT_PERIOD = 0.2
RATE_PERIOD = 1.0
#: STATUS requested this often while an arm or disarm waits for the board's confirmation.
CONFIRM_STATUS_PERIOD = 0.1
#: ``auto_arm``: retry period and how long after the first connection it keeps trying.
AUTO_ARM_RETRY = 0.5
AUTO_ARM_WINDOW = 30.0
#: Longest wait for a gain write or an EEPROM write, whatever the round trips say (s).
MAX_WAIT = 5.0
#: How long a gain change made while the board is being identified, or its PID table read,
#: waits for that table (s).
TABLE_WAIT = 1.5

INFO = 'info'
WARNING = 'warning'


@dataclass
class Config:
    """The parameters the session uses (names as the node's parameters; ``custom`` = the
    ``poll.*`` rates, ``gains`` = the ``<axis>.k*`` values, ``rates`` = the ``rates.*``
    values)."""

    dialect: str = 'auto'
    plan: str = 'default'
    custom: dict = field(default_factory=dict)
    baud: int = 115200
    reply_timeout: float = 0.0
    max_in_flight: int = 0
    parser_timeout: float = 0.05
    max_payload: int = 0
    acc_per_g: float = 0.0
    gyro_per_dps: float = 0.0
    rc_override: bool = True
    rc_rate: float = 25.0
    deg_per_us: float = 0.2
    channel_order: str = ''
    setpoint_timeout: float = 1.0
    failsafe_throttle: float = 1000.0
    arm_method: str = 'auto'
    arm_aux_channel: int = 1
    auto_arm: bool = False
    arm_timeout: float = 2.0
    bench_test: bool = False
    multiwii_dynbalance: bool = False
    push_gains_on_connect: bool = False
    gain_timeout: float = 0.5
    gains: dict = field(default_factory=dict)
    rates: dict = field(default_factory=dict)


class _Rates:
    """Message counts → rates (Hz) over the last period; owned by the link thread."""

    def __init__(self, now):
        self.counts = {}
        self.rates = {}
        self._t = now
        self._last = {}

    def add(self, name):
        self.counts[name] = self.counts.get(name, 0) + 1

    def update(self, now):
        dt = now - self._t
        if dt > 0:
            self.rates = {k: (v - self._last.get(k, 0)) / dt for k, v in self.counts.items()}
        self._last = dict(self.counts)
        self._t = now


class BridgeSession:
    """The link-thread half of ``serial_bridge``; ``config`` a :class:`Config`, ``out`` the
    shell's sink, ``parser`` the link's :class:`~bicopter_msp.parser.StreamParser` (its bounds
    follow the replies awaited)."""

    def __init__(self, config, out, parser, send=None, clock_start=0.0):
        self.cfg = replace(config)
        self.out = out
        self.parser = parser
        self._queue = queue.SimpleQueue()
        self.client = BoardClient(send, dialect=self.cfg.dialect, rc_hz=self.cfg.rc_rate,
                                  reply_timeout=self.cfg.reply_timeout,
                                  max_in_flight=self.cfg.max_in_flight, listener=self)
        self.arming = Arming(timeout=self.cfg.arm_timeout,
                             setpoint_timeout=self.cfg.setpoint_timeout)
        self.scale = None
        self.rest = units.AccRestCheck()
        self.rates = _Rates(clock_start)
        self.status = None
        self.flags = None
        self.motor = None
        self.servo = None
        self.sp_att = None
        self.sp_thr = None
        self.sp_time = None
        self.board_gains = None  # (version, {name: GUI value}) of the last PID table read
        self.board_rates = None  # (version, {name: GUI value}) of the last RC tuning read
        self._gains_version = 0
        self._pushed = False
        self._gain = None  # the open GainWrite
        self._gain_queue = []
        self._eeprom = None  # the open EEPROM write: (future, started)
        self._pending_method = None
        self._auto_arm_until = None
        self._auto_arm_next = 0.0
        self._auto_arm_done = False
        self._connections = 0
        self._next_confirm = 0.0
        self._next_snapshot = 0.0
        self._next_rates = clock_start + RATE_PERIOD
        self._now = clock_start
        self._rc_gap_last = 0.0  # largest RC gap of the last rate period (s)
        self._logged_events = 0
        self.bench_last = ''
        self.n = {'setpoints': 0, 'bench_commands': 0, 'bench_refused': 0, 'gain_sets': 0,
                  'gain_refusals': 0, 'status_replies': 0, 'status_rxloss': 0,
                  'eeprom_writes': 0}
        self.last_gain = ''  # outcome of the last gain write, with its latencies
        self.snapshot = self._build_snapshot(clock_start)

    @property
    def send(self):
        return self.client._send

    @send.setter
    def send(self, fn):
        self.client._send = fn

    # --- any thread ---------------------------------------------------------------------
    def submit(self, kind, *args):
        """Queue a command for the link thread: ``('attitude', (roll, pitch), t)``,
        ``('throttle', us, t)``, ``('arm', bool, future, check_throttle)``, ``('gains', values,
        future)``, ``('rates', values, future)``, ``('save', future)``, ``('motors', pulses)``,
        ``('motors_refused', reason)``, ``('config', changes)``.
        Futures get ``(ok, message)``."""
        self._queue.put((kind, args))

    # --- link thread: the SerialLink session interface --------------------------------------
    def on_connect(self, now):
        self._now = now
        self.client.on_connect(now)
        self.arming.on_connect(now)
        self.status = None
        self.flags = None
        self.motor = self.servo = None
        self.scale = None
        self._pushed = False
        self.rest.reset()
        self.snapshot = self._build_snapshot(now)

    def on_disconnect(self, now):
        self._now = now
        self.client.on_disconnect(now)
        self.arming.on_disconnect(now)
        self.status = None
        self.flags = None
        self._end_exclusive()
        self._publish_outcomes()
        self.snapshot = self._build_snapshot(now)  # no ticks while the port is closed

    def on_frames(self, frames, now):
        self._now = now
        self.client.on_frames(frames, now)

    def tick(self, now):
        self._now = now
        self._apply_queue(now)
        self.arming.tick(now)
        if self._pending_method is not None and self.arming.state == DISARMED and \
                not self.arming.board_armed:
            self.arming.method, self._pending_method = self._pending_method, None
        self._auto_arm(now)
        self._gain_tick(now)
        if self.arming.state not in (DISARMED, ARMED) and now >= self._next_confirm and \
                self.client.state == READY:
            self.client.transact(m.STATUS, timeout=0.3)
            self._next_confirm = now + CONFIRM_STATUS_PERIOD
        self._update_rc(now)
        self.client.tick(now)
        limit = self.client.payload_limit()
        self.parser.max_payload = min(limit, self.cfg.max_payload) if self.cfg.max_payload \
            else limit
        self._publish_outcomes()
        if now >= self._next_rates:
            self.rates.update(now)
            self._rc_gap_last = self.client.take_rc_gap_window()
            self._next_rates = now + RATE_PERIOD
        if now >= self._next_snapshot:
            self.snapshot = self._build_snapshot(now)
            self._next_snapshot = now + SNAPSHOT_PERIOD

    # --- client listener (link thread) -------------------------------------------------------
    def on_state(self, state, info):
        if state == UNSUPPORTED:
            self.out.log(WARNING, self.client.refusal)
            return
        if state != READY:
            return
        self._connections += 1
        d = info.dialect
        self.client.rc_hz = self.cfg.rc_rate
        self.client.set_rates(self._plan_rates(d))
        self.arming.rc_lapse = RC_LAPSE[d]
        self.arming.method = self._method(d)
        self._pending_method = None
        self.arming.on_ready(self._now, silent_reason=(
            MULTIWII_REASON if d == m.MULTIWII else 'the board reported no arming-disable flag'))
        self.scale = units.imu_scale(d, info.api.version if info.api else None,
                                     self.cfg.acc_per_g, self.cfg.gyro_per_dps,
                                     info.board.identifier if info.board else None)
        self.rest.reset()
        self.out.log(INFO, f'board: {info.describe()}; IMU {self.scale.reason}; '
                           f'{self._budget_line(d)}')
        reason = self._plan_reason(d)
        if reason:
            self.out.log(WARNING, f'poll plan {self.cfg.plan}: {reason}')
        if self.cfg.auto_arm and self._connections == 1:
            self._auto_arm_until = self._now + AUTO_ARM_WINDOW

    def on_message(self, msg, now, stamp):
        if isinstance(msg, m.RawImu):
            self.rates.add('raw_imu')
            if self.scale is not None:
                acc, gyro = units.imu_to_flu(msg, self.scale)
                self.rest.add(acc, gyro, bool(self.arming.board_armed))
                self.out.imu(acc, gyro, stamp)
        elif isinstance(msg, m.Attitude):
            self.rates.add('attitude')
            self.out.attitude(*units.attitude_to_flu(msg), stamp)
        elif isinstance(msg, m.Motor):
            self.rates.add('motor')
            self.motor = msg.values
            self._publish_actuators(stamp)
        elif isinstance(msg, m.Servo):
            self.rates.add('servo')
            self.servo = msg.values
            if 'motor' not in self._plan_items():
                self._publish_actuators(stamp)
        elif isinstance(msg, m.Analog):
            self.rates.add('analog')
            self.out.battery(units.battery_volts(msg, self.client.dialect),
                             units.battery_amps(msg), stamp)
        elif isinstance(msg, m.Status):
            self._on_status(msg, now, stamp)
        elif isinstance(msg, m.Pid):
            self.rates.add('pid')
            self._on_pid(msg)
        elif isinstance(msg, m.RcTuning):
            self._gains_version += 1
            self.board_rates = (self._gains_version, rates_mod.values_of(msg))
        else:
            self.rates.add(type(msg).__name__.lower())

    def on_unsupported(self, cmd):
        """The board answered a polled command only with error replies: it has left the plan."""
        name = next((k for k, c in POLLABLE.items() if c == cmd), m.NAMES.get(cmd, str(cmd)))
        self.out.log(WARNING, f'board does not answer {m.NAMES.get(cmd, cmd)} '
                              f'({UNSUPPORTED_AFTER} error replies in a row): {name} is left out '
                              f'of the poll plan, its share of the link goes to the rest')

    # --- commands ---------------------------------------------------------------------------
    def _apply_queue(self, now):
        while True:
            try:
                kind, args = self._queue.get_nowait()
            except queue.Empty:
                return
            getattr(self, '_cmd_' + kind)(now, *args)

    def _cmd_attitude(self, now, att, t):
        self.sp_att, self.sp_time = att, t
        self.n['setpoints'] += 1
        self.arming.on_setpoint(t)

    def _cmd_throttle(self, now, thr, t):
        self.sp_thr, self.sp_time = thr, t
        self.n['setpoints'] += 1
        self.arming.on_setpoint(t)

    def _cmd_arm(self, now, arm, future, check_throttle=True):
        refusal = None
        if arm and self.client.state == UNSUPPORTED:
            refusal = self.client.refusal
        elif arm and not self.cfg.rc_override:
            refusal = 'rc_override is off: the board is armed from its own receiver'
        elif arm and check_throttle and self.sp_thr is not None and self.sp_thr > MINCHECK:
            refusal = f'throttle setpoint {self.sp_thr:.0f} µs is not low (≤ {MINCHECK})'
        self.arming.request(arm, now, future, refusal)

    def _cmd_gains(self, now, values, future):
        self._gain_queue.append(('pid', values, future, now + TABLE_WAIT))

    def _cmd_rates(self, now, values, future):
        self._gain_queue.append(('rates', values, future, now + TABLE_WAIT))

    def _cmd_save(self, now, future):
        if self.client.state != READY:
            _answer(future, False, 'board not connected')
        elif self.arming.board_armed or self.arming.want_armed:
            _answer(future, False, 'board is armed (an EEPROM write stalls its loop)')
        elif self._eeprom is not None or self._gain is not None:
            _answer(future, False, 'another write is in progress')
        else:
            wait = min(MAX_WAIT, self.client.timing.wait(0.3))
            self.client.poller.hold = True
            self._eeprom = (future, now, wait)
            reply = self.client.transact(m.EepromWrite(), timeout=wait)
            reply.add_done_callback(self._eeprom_done)

    def _cmd_motors(self, now, pulses):
        reason = bench_refusal(self.cfg.bench_test, self.client.state == READY, self.status,
                               self.client.dialect, self.cfg.multiwii_dynbalance)
        if reason:
            self.n['bench_refused'] += 1
            self.bench_last = reason
            return
        self.client.transact(m.SetMotor(tuple(pulses)), expect=False)
        self.n['bench_commands'] += 1
        self.bench_last = f'motors {pulses[0]} / {pulses[1]} µs'

    def _cmd_motors_refused(self, now, reason):
        self.n['bench_refused'] += 1
        self.bench_last = reason

    def _cmd_config(self, now, changes):
        cfg = self.cfg
        for k, v in changes.items():
            if k.startswith('poll.'):
                cfg.custom = {**cfg.custom, k[5:]: v}
            elif k in gains_mod.names():
                cfg.gains = {**cfg.gains, k: v}
            elif k in rates_mod.names():
                cfg.rates = {**cfg.rates, k: v}
            elif hasattr(cfg, k):
                setattr(cfg, k, v)
        c = self.client
        if 'plan' in changes or any(k.startswith('poll.') for k in changes):
            if c.state == READY:
                c.set_rates(self._plan_rates(c.dialect))
                self.out.log(INFO, f'poll plan {cfg.plan}: {self._budget_line(c.dialect)}')
        if 'rc_rate' in changes:
            c.rc_hz = cfg.rc_rate
        if 'reply_timeout' in changes:
            c.reply_timeout = cfg.reply_timeout
            if c.state == READY:
                c.poller.reply_timeout = cfg.reply_timeout or REPLY_TIMEOUT[c.dialect]
        if 'max_in_flight' in changes:
            c.max_in_flight = cfg.max_in_flight
            if c.state == READY:
                c.poller.max_in_flight = cfg.max_in_flight or MAX_IN_FLIGHT[c.dialect]
        if 'parser_timeout' in changes:
            self.parser.timeout = cfg.parser_timeout
        if 'arm_timeout' in changes:
            self.arming.timeout = cfg.arm_timeout
        if 'setpoint_timeout' in changes:
            self.arming.setpoint_timeout = cfg.setpoint_timeout
        if 'arm_method' in changes and c.state == READY:
            self._pending_method = self._method(c.dialect)
        if {'acc_per_g', 'gyro_per_dps'} & set(changes) and c.state == READY:
            info = c.info
            self.scale = units.imu_scale(info.dialect, info.api.version if info.api else None,
                                         cfg.acc_per_g, cfg.gyro_per_dps,
                                         info.board.identifier if info.board else None)
            self.rest.reset()

    # --- arming and RC ----------------------------------------------------------------------
    def _method(self, dialect):
        if self.cfg.arm_method == 'auto':
            return AUX if dialect == m.BETAFLIGHT else STICKS
        return self.cfg.arm_method

    def _auto_arm(self, now):
        if self._auto_arm_until is None or self._auto_arm_done:
            return
        if now > self._auto_arm_until:
            self._auto_arm_done = True
            self.out.log(WARNING, f'auto_arm: the board did not arm within {AUTO_ARM_WINDOW:.0f}'
                                  f' s')
            return
        if self.arming.state == DISARMED and now >= self._auto_arm_next and \
                self.client.state == READY:
            self._auto_arm_next = now + AUTO_ARM_RETRY
            self.arming.request(True, now, 'auto_arm', None if self.cfg.rc_override else
                                'rc_override is off')

    def _publish_outcomes(self):
        for o in self.arming.take_outcomes():
            if o.token == 'auto_arm':
                if o.ok:
                    self._auto_arm_done = True
                    self.out.log(INFO, f'auto_arm: {o.message}')
                elif o.message == 'rc_override is off':
                    self._auto_arm_done = True
                    self.out.log(WARNING, 'auto_arm: rc_override is off, not arming')
            else:
                _answer(o.token, o.ok, o.message)
        for seq, _, text in self.arming.events:
            if seq > self._logged_events:
                self.out.log(WARNING, f'arming: {text}')
                self._logged_events = seq

    def _update_rc(self, now):
        c = self.client
        if not self.cfg.rc_override or c.state != READY:
            if c.rc is not None:
                c.set_rc(None)
            return
        if c.rc is not None and not c.rc_due(now):
            return  # the content of a frame is decided when it goes out
        mapper = RcMapper(c.dialect, self.cfg.deg_per_us, self.cfg.channel_order)
        intent = self.arming.rc_intent(now)
        if intent.gesture == 'arm':
            c.set_rc(mapper.arm_sticks())
            return
        if intent.gesture == 'disarm':
            c.set_rc(mapper.disarm_sticks())
            return
        aux = [1000, 1000, 1000, 1000]
        if intent.aux_high:
            aux[self.cfg.arm_aux_channel - 1] = MAXCHECK  # a switch up: at the stick's top
        stale = self.sp_time is None or now - self.sp_time > self.cfg.setpoint_timeout
        if stale:
            c.set_rc(mapper.setpoint(0.0, 0.0, self.cfg.failsafe_throttle, aux))
        else:
            roll, pitch = self.sp_att if self.sp_att is not None else (0.0, 0.0)
            c.set_rc(mapper.setpoint(roll, pitch, self.sp_thr if self.sp_thr is not None
                                     else 1000.0, aux))

    def _on_status(self, msg, now, stamp):
        self.rates.add('status')
        self.n['status_replies'] += 1
        self.status = msg
        flags = None
        if self.client.dialect == m.BETAFLIGHT:
            bf = msg.betaflight()
            if bf is not None:
                info = self.client.info
                flags = flag_names(bf.arming_disable_flags, bf.arming_flag_count,
                                   info.api.version if info and info.api else None)
                if bf.arming_disable_flags >> RXLOSS & 1:
                    self.n['status_rxloss'] += 1
        self.flags = flags
        self.arming.on_status(msg.armed(), flags, now, stamp)

    # --- gains --------------------------------------------------------------------------------
    def _on_pid(self, pid):
        if self.cfg.push_gains_on_connect:
            if not self._pushed and self.cfg.gains:
                self._pushed = True  # once per connection, after this board's table
                self._gain_queue.append(('pid', dict(self.cfg.gains), 'push', self._now))
            return
        self._gains_version += 1
        self.board_gains = (self._gains_version, gains_mod.values_of(pid, self.client.dialect))

    def _gain_tick(self, now):
        """The open settings write, or the next queued one: a PID table (SET_PID + PID) or
        MultiWii's RC tuning (SET_RC_TUNING + RC_TUNING)."""
        g = self._gain
        if g is not None:
            g.tick(now)
            if g.done:
                self._end_gain(g)
            return
        if not self._gain_queue or self._eeprom is not None:
            return
        c = self.client
        kind = self._gain_queue[0][0]
        table = c.pid if kind == 'pid' else c.rc_tuning
        if c.state not in (DISCONNECTED, UNSUPPORTED) and table is None and \
                now < self._gain_queue[0][3] and (kind == 'pid' or c.dialect == m.MULTIWII):
            return  # the port is open: the board's identification and table are on their way
        kind, values, token, _ = self._gain_queue.pop(0)
        if c.state == UNSUPPORTED:
            return self._gain_answer(token, False, c.refusal)
        if c.state != READY:
            return self._gain_answer(token, False, 'board not connected: gains are read from '
                                                   'the board on connect')
        if kind == 'rates':
            return self._start_rates(now, values, token)
        if c.pid is None:
            return self._gain_answer(token, False, f'board PID table not read within '
                                                   f'{TABLE_WAIT:.1f} s of the change')
        table, reason = gains_mod.table_with(c.pid, {**self.cfg.gains, **values}, c.dialect)
        if reason:
            return self._gain_answer(token, False, reason)
        if table.gains == c.pid.gains:
            return self._gain_answer(token, True, 'board already holds these gains')
        self._start_write(now, table, m.SetPid(table.gains), m.PID, token)

    def _start_rates(self, now, values, token):
        c = self.client
        if c.dialect != m.MULTIWII:
            return self._gain_answer(token, False, 'the rates.* parameters are MultiWii 2.4\'s '
                                                   'RC_TUNING: Betaflight\'s has another '
                                                   'layout, set its rates in its configurator')
        if c.rc_tuning is None:
            return self._gain_answer(token, False, f'board RC tuning not read within '
                                                   f'{TABLE_WAIT:.1f} s of the change')
        tuning, reason = rates_mod.tuning_with(c.rc_tuning, {**self.cfg.rates, **values})
        if reason:
            return self._gain_answer(token, False, reason)
        if tuning.values() == c.rc_tuning.values():
            return self._gain_answer(token, True, 'board already holds these rates')
        self._start_write(now, tuning, m.SetRcTuning(*tuning.values()), m.RC_TUNING, token)

    def _start_write(self, now, table, command, read, token):
        """SET_* ``command`` then the ``read`` request, the telemetry polls held meanwhile."""
        c = self.client
        wait = min(MAX_WAIT, c.timing.wait(self.cfg.gain_timeout))
        g = self._gain = GainWrite(table, now, wait, token,
                                   (m.NAMES[command.CMD], m.NAMES[read]))
        c.poller.hold = True
        ack = c.transact(command, expect=True, timeout=wait)
        back = c.transact(read, timeout=wait)
        ack.add_done_callback(lambda f: self._gain_ack(g, f))
        back.add_done_callback(lambda f: self._gain_back(g, f))

    def _gain_ack(self, g, fut):
        exc = fut.exception()
        if exc is None:
            g.on_ack(self._now)
        elif isinstance(exc, MspRefused):
            g.on_refused(self._now)
        elif isinstance(exc, ConnectionError):
            g.on_lost(self._now)

    def _gain_back(self, g, fut):
        exc = fut.exception()
        if exc is None:
            kind = m.Pid if isinstance(g.table, m.Pid) else m.RcTuning
            try:
                g.on_readback(kind.from_payload(fut.result().payload, self.client.dialect),
                              self._now)
            except m.PayloadError:
                pass  # the deadline decides
        elif isinstance(exc, ConnectionError):
            g.on_lost(self._now)

    def _end_gain(self, g):
        self._gain = None
        self.client.poller.hold = self._eeprom is not None
        pid = isinstance(g.table, m.Pid)
        if g.ok:
            self.n['gain_sets'] += 1
            if pid:
                self.cfg.gains = {**self.cfg.gains,
                                  **gains_mod.values_of(g.table, self.client.dialect)}
            else:
                self.cfg.rates = {**self.cfg.rates, **rates_mod.values_of(g.table)}
        else:
            self.n['gain_refusals'] += 1
        if g.reread and self.client.state == READY:
            self.client.transact(m.PID if pid else m.RC_TUNING, timeout=0.5)
        self.last_gain = f'{"ok" if g.ok else "refused"}: {g.message}'
        self._gain_answer(g.token, g.ok, g.message)

    def _gain_answer(self, token, ok, message):
        if token == 'push':
            self.out.log(INFO if ok else WARNING,
                         ('gains written to the board (RAM until save_eeprom): ' if ok else
                          'gains not written on connect: ') + message)
        else:
            _answer(token, ok, message)

    def _eeprom_done(self, fut):
        future, started, wait = self._eeprom
        self._eeprom = None
        self.client.poller.hold = self._gain is not None
        exc = fut.exception()
        ms = 1e3 * (self._now - started)
        if exc is None:
            self.n['eeprom_writes'] += 1
            _answer(future, True, f'EEPROM_WRITE acknowledged after {ms:.0f} ms')
        elif isinstance(exc, TimeoutError):
            if self.client.dialect == m.MULTIWII:
                _answer(future, True, f'EEPROM_WRITE sent; no acknowledgement within {wait:.2f} '
                                      f's (some MultiWii builds send none)')
            else:
                _answer(future, False, f'no acknowledgement of EEPROM_WRITE within {wait:.2f} s '
                                       f'(Betaflight acknowledges it): the settings may not be '
                                       f'stored')
        else:
            _answer(future, False, f'EEPROM_WRITE failed: {exc}')

    def _end_exclusive(self):
        """The link is gone: open writes end through their futures' ConnectionError; queued
        gain writes are answered."""
        g = self._gain
        if g is not None and g.done:
            self._end_gain(g)
        while self._gain_queue:
            _, _, token, _ = self._gain_queue.pop(0)
            self._gain_answer(token, False, 'link lost')

    # --- actuators ----------------------------------------------------------------------------
    def _publish_actuators(self, stamp):
        self.out.actuators(self.motor, self.servo, stamp)

    # --- plan and snapshot --------------------------------------------------------------------
    def _plan_items(self, dialect=None):
        """The plan's items and rates, less the commands this board does not answer."""
        d = dialect or self.client.dialect
        gone = self.client.poller.unsupported
        return {k: hz for k, hz in plan_items(self.cfg.plan, d, self.cfg.custom).items()
                if POLLABLE[k] not in gone}

    def _unsupported_items(self):
        gone = self.client.poller.unsupported
        return sorted(k for k, cmd in POLLABLE.items() if cmd in gone)

    def _plan_rates(self, dialect):
        return {POLLABLE[k]: hz for k, hz in self._plan_items(dialect).items() if hz > 0}

    def _plan_reason(self, dialect):
        return plan_refusal(self._plan_items(dialect), dialect, self.cfg.baud,
                            self.cfg.rc_rate if self.cfg.rc_override else 0.0)

    def _budget_line(self, dialect):
        b = budget(self._plan_items(dialect), dialect, self.cfg.baud,
                   self.cfg.rc_rate if self.cfg.rc_override else 0.0)
        return (f'plan {self.cfg.plan} ({dialect}): {b["down"]:.0f} B/s from the board, '
                f'{b["up"]:.0f} B/s to it, {100 * b["load"]:.0f}% of {b["capacity"]:.0f} B/s, '
                f'{b["frames"]:.0f} frames/s of its {b["pace"]:.0f}')

    def _build_snapshot(self, now):
        c = self.client
        a = self.arming
        d = c.dialect
        scale_ok, scale_text = (self.rest.verdict(self.scale) if self.scale is not None
                                else (None, 'no board'))
        age = now - self.sp_time if self.sp_time is not None else math.inf
        status = self.status
        return {
            'time': now, 'state': c.state, 'dialect': d, 'ready': c.state == READY,
            'board': c.info.describe() if c.info else '',
            'client': dict(c.n), 'parser': self.parser.counts(),
            'poll_timeouts': sum(c.poller.timeouts.values()),
            'last_frame_time': c.last_frame_time, 'last_decode_error': c.last_decode_error,
            'rates': dict(self.rates.rates), 'planned': self._plan_items(d),
            'plan': self.cfg.plan, 'budget': self._budget_line(d),
            'plan_reason': self._plan_reason(d) or '',
            'rc_gap_max_s': c.rc_gap_max, 'rc_gap_last_s': self._rc_gap_last,
            'rc': c.rc, 'rtt_min_s': c.timing.min_rtt, 'rtt_p90_s': c.timing.rtt_quantile(0.9),
            'arming': a.state, 'arm_method': a.method, 'arming_error': a.error,
            'arming_reason': a.reason, 'arming_counts': dict(a.n),
            'board_armed': a.board_armed, 'flags': list(self.flags or ()),
            'setpoint_age_s': age, 'bench_last': self.bench_last, 'counts': dict(self.n),
            'cycle_time_us': status.cycle_time if status else None,
            'i2c_errors': status.i2c_errors if status else None,
            'imu_scale': (f'acc {self.scale.acc_per_g:g} per g ({self.scale.source}), gyro '
                          f'{self.scale.gyro_per_dps:g} per °/s, axes {self.scale.axes}'
                          if self.scale else ''),
            'imu_scale_reason': self.scale.reason if self.scale else '',
            'imu_scale_ok': scale_ok, 'imu_scale_check': scale_text,
            'last_gain': self.last_gain, 'gain_open': self._gain is not None,
            'unsupported': self._unsupported_items(), 'refusal': c.refusal,
        }


def _answer(future, ok, message):
    """Complete a caller's future with ``(ok, message)`` (once; a caller that gave up is
    fine)."""
    if future is not None and hasattr(future, 'set_result') and not future.done():
        future.set_result((ok, message))
