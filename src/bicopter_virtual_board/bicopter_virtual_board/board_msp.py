"""The board side of MSP, ROS-free and I/O-free: MultiWii 2.4 as ``Protocol.cpp`` answers it, and
a Betaflight 4.5 personality over the same firmware loop.

:class:`MspResponder` takes the bytes a host sent, parses them the way MultiWii does for the
purposes that matter to a host (``$M<`` only, payload at most 64 bytes, a bad checksum or an
oversize frame dropped silently, no v2), and answers at most one frame per firmware loop — the
firmware's ``serialCom`` handles one MSP frame per port per loop. Replies carry the firmware's
state in its units. Commands it does not know get ``$M!`` with the command number, as MultiWii's
``headSerialError`` does; docs/anchors.md's acknowledgements (empty replies) are sent for SET_PID,
SET_RC_TUNING, SET_BOX, SET_MOTOR (dynamic-balance build only) and EEPROM_WRITE; SET_RAW_RC gets
no reply. RC_TUNING, BOX, BOXNAMES and BOXIDS answer with the flight loop's settings and boxes.

:class:`BetaflightResponder` answers as Betaflight 4.5.2 does (``msp.c``, ``msp_serial.c``,
checked against the simulator capture in ``test/data/betaflight_4.5.2_sitl``), see its docstring.

Both note what a test of the host wants to see in :attr:`MspResponder.events`: the host's RC
starting to ask for arming (or stopping), the board arming or disarming, the end of its gyro
calibration and the first :data:`RC_MILESTONE` RC frames. The firmware object
(:class:`~.board_firmware.MultiWiiFirmware`) supplies the state and accepts the
SET commands.
"""

from collections import deque

from .board_firmware import BOX_IDS, BOX_NAMES, LOOP_TIME_US
from bicopter_msp import flags as bf_flags
from bicopter_msp import payloads as m
from bicopter_msp import units
from bicopter_msp.codec import ERROR, FROM_BOARD, TO_BOARD, encode_v1
from bicopter_msp.parser import StreamParser
from bicopter_msp.rc import MAXCHECK, MINCHECK

MW = m.MULTIWII
BF = m.BETAFLIGHT

#: RC frames from the host after which :attr:`MspResponder.events` says so (once per run).
RC_MILESTONE = 10
#: An AUX channel above this is "on" (MultiWii's BOXARM range; Betaflight's usual 1700–2100).
AUX_ON = 1700


class MspResponder:
    """MultiWii 2.4 MSP replies for ``firmware``; one frame handled per :meth:`service` call."""

    def __init__(self, firmware):
        self.fw = firmware
        self.parser = StreamParser(max_payload=m.MAX_PAYLOAD[MW], timeout=None, accept_v2=False)
        self._inbox = deque()
        self.n = {'handled': 0, 'unknown': 0, 'refused_set_motor': 0, 'rc_frames': 0}
        self.events = []
        self._host_arm = False
        self._armed = firmware.armed
        self._calibrating = firmware.calibrating

    def receive(self, data, now):
        """Bytes from the host."""
        for f in self.parser.feed(data, now):
            if f.direction == TO_BOARD:
                self._inbox.append(f)

    def reset_input(self):
        """Forget a half-received frame and the frames not handled yet (a new connection)."""
        self.parser.reset()
        self._inbox.clear()

    @property
    def backlog(self):
        return len(self._inbox)

    def service(self):
        """Once per firmware loop: handle the next pending frame (if any, and if the
        personality's serial task runs now); return the reply bytes (maybe empty)."""
        self._watch()
        if not self._task_due() or not self._inbox:
            return b''
        f = self._inbox.popleft()
        self.n['handled'] += 1
        return self.answer(f)

    def take_events(self):
        """Event lines since the last call."""
        out, self.events = self.events, []
        return out

    # --- personality hooks --------------------------------------------------------------
    def _task_due(self):
        return True  # MultiWii: one frame per loop

    def _watch(self):
        if self.fw.armed != self._armed:
            self._armed = self.fw.armed
            self.events.append('armed' if self._armed else 'disarmed')
        if self._calibrating and not self.fw.calibrating:
            self._calibrating = False
            self.events.append('gyro calibrated')

    def _on_rc(self, logical):
        """A host RC frame in logical order roll, pitch, yaw, throttle, aux1–4."""
        self.n['rc_frames'] += 1
        if self.n['rc_frames'] == RC_MILESTONE:
            self.events.append(f'{RC_MILESTONE} RC frames from the host')
        asks = self._asks_arm(logical)
        if asks != self._host_arm:
            self._host_arm = asks
            self.events.append('host RC asks to arm' if asks else 'host RC stops asking to arm')

    def _asks_arm(self, ch):
        aux = self.fw.arm_aux
        if aux:
            return ch[3 + aux] > AUX_ON
        return ch[3] <= MINCHECK and ch[2] >= MAXCHECK

    # --- MultiWii's answers -------------------------------------------------------------
    def answer(self, f):
        fw = self.fw
        cmd = f.cmd
        msg = None
        if cmd == m.IDENT:
            msg = m.Ident(240, m.MULTITYPE_BI, 0, fw.capability)
        elif cmd == m.STATUS:
            msg = m.Status(fw.cycle_time_us, fw.i2c_errors, fw.sensors, fw.mode_flags(),
                           fw.setting)
        elif cmd == m.RAW_IMU:
            msg = m.RawImu(tuple(fw.acc_smooth), tuple(fw.gyro_data), (0, 0, 0))
        elif cmd == m.SERVO:
            msg = m.Servo(tuple(fw.servo))
        elif cmd == m.MOTOR:
            msg = m.Motor(tuple(fw.motor))
        elif cmd == m.RC:
            msg = m.Rc(tuple(fw.rc_data))
        elif cmd == m.ATTITUDE:
            msg = m.Attitude(*fw.attitude())
        elif cmd == m.ALTITUDE:
            msg = m.Altitude(0, 0)
        elif cmd == m.ANALOG:
            msg = m.Analog(fw.vbat, 0, 0, fw.amperage)
        elif cmd == m.PID:
            msg = m.Pid(tuple(tuple(r) for r in fw.pid))
        elif cmd == m.RC_TUNING:
            msg = m.RcTuning(*fw.rc_tuning)
        elif cmd == m.BOX:
            msg = m.Box(tuple(fw.boxes()))
        elif cmd == m.BOXNAMES:
            msg = m.BoxNames(BOX_NAMES)
        elif cmd == m.BOXIDS:
            msg = m.BoxIds(BOX_IDS)
        elif cmd == m.SET_RC_TUNING:
            if len(f.payload) >= 7:
                fw.set_rc_tuning(m.SetRcTuning.from_payload(f.payload).values())
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_BOX:
            if len(f.payload) >= 2 * len(BOX_NAMES):
                fw.set_boxes(m.SetBox.from_payload(f.payload[:2 * len(BOX_NAMES)]).activate)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_RAW_RC:
            if len(f.payload) >= 16:
                channels = m.SetRawRc.from_payload(f.payload[:16]).channels
                self._on_rc(channels)
                fw.set_raw_rc(channels)
            return b''
        elif cmd == m.SET_PID:
            if len(f.payload) >= 30:
                fw.set_pid(m.Pid.from_payload(f.payload, MW).gains)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_MOTOR and fw.dynbalance:
            if len(f.payload) >= 16:
                fw.set_motor(m.SetMotor.from_payload(f.payload[:16]).values)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.EEPROM_WRITE:
            fw.eeprom_write()
            return encode_v1(cmd, b'', FROM_BOARD)
        if msg is None:
            self.n['unknown'] += 1
            if cmd == m.SET_MOTOR:
                self.n['refused_set_motor'] += 1
            return encode_v1(cmd, b'', ERROR)
        return encode_v1(cmd, msg.to_payload(MW), FROM_BOARD)


class BetaflightResponder(MspResponder):
    """The simulated board answering as Betaflight 4.5.2 does, over MultiWii's firmware loop.

    What follows Betaflight (``msp.c``, ``msp_serial.c``, ``runtime_config.c``; docs/anchors.md; the
    4.5.2 simulator capture):

    - pace: the serial task runs every 10 ms of firmware time and handles at most one command
      per run; payloads up to 192 bytes, v1 and v2.
    - identity: IDENT unknown (``$M!``); API_VERSION 1.46, FC_VARIANT ``BTFL``, FC_VERSION
      4.5.2, BOARD_INFO (identifier ``VBRD``, target ``BICOPTER_VIRTUAL``).
    - RAW_IMU in Betaflight's body axes (x forward, y left, z up), the accelerometer in the
      sensor's counts per g (``acc_1g``: 2048 as an MPU6000; 256 is the simulator's virtual
      sensor, 4096 a BMI160), the gyro in raw counts, 16.384 per °/s.
    - STATUS and STATUS_EX of 24 bytes with ARM on bit 0 and the arming-disable flags of 4.5:
      RXLOSS (no RC frame for 100 ms; held 0.5 s after the frames resume,
      ``failsafe_recovery_delay``), CALIB (gyro calibration), ANGLE (tilted more than 25°),
      THROTTLE (throttle ≥ 1050, ``min_check``) and ARMSWITCH (the arm AUX on while any other
      flag is set, latched until it goes low — so an AUX held high through a reboot never
      arms). The board arms only while no flag is set.
    - SET_RAW_RC in AETR order, acknowledged; ANALOG with the 0.01 V field; a 5-row PID table
      (roll, pitch, yaw, level, mag); SET_MOTOR (motor test) only while disarmed; RC replies
      with 18 channels; ALTITUDE 6 bytes; EEPROM_WRITE acknowledged.

    - ``servos`` False: a build without ``USE_SERVOS`` (a stock simulator build, or a quad's),
      which answers SERVO with ``$M!``.

    Not modelled: its parser's loss of a frame right after a stray ``$`` (this parser
    resynchronises), its failsafe stages (the MultiWii loop's own override lapse applies),
    BOOTGRACE and the other flags; its RC_TUNING and mode-box messages, whose layouts differ from
    MultiWii's (answered ``$M!``: the bridge asks neither of a Betaflight board).
    """

    _ROWS = tuple(m.PID_AXES[MW].index(a) for a in m.PID_AXES[BF])
    SERIAL_TASK_US = 10000
    RX_LOSS_US = 100000
    RX_RECOVERY_US = 500000
    MIN_CHECK = 1050

    #: MultiWii-only messages this personality does not answer (:class:`BetaflightResponder`).
    UNANSWERED = (m.IDENT, m.RC_TUNING, m.SET_RC_TUNING, m.BOX, m.SET_BOX, m.BOXNAMES, m.BOXIDS)

    def __init__(self, firmware, acc_1g=2048, servos=True):
        super().__init__(firmware)
        self.servos = bool(servos)
        self.parser = StreamParser(max_payload=m.MAX_PAYLOAD[BF], timeout=None, accept_v2=True)
        self.scale = units.ImuScale(float(acc_1g), units.BETAFLIGHT_GYRO_PER_DPS, units.FLU_AXES)
        self._mw_scale = units.imu_scale(MW)
        self._next_task_us = 0
        self._last_rc_us = None
        self._rx_since_us = None  # RC frames flowing since (for the recovery delay)
        self._rc = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)
        self._switch_latched = False
        self._rx_lost = True
        self.n.update(rx_losses=0, rc_gap_max_ms=0.0)
        firmware.arm_guard = lambda: self.arming_disable_flags() == 0

    def _now_us(self):
        return self.fw.loops * LOOP_TIME_US

    def _task_due(self):
        t = self._now_us()
        if t < self._next_task_us:
            return False
        nxt = self._next_task_us + self.SERIAL_TASK_US
        self._next_task_us = nxt if nxt > t else t + self.SERIAL_TASK_US
        return True

    def _rx_lost_now(self, t):
        if self._last_rc_us is None or t - self._last_rc_us > self.RX_LOSS_US:
            self._rx_since_us = None
            return True
        return t - self._rx_since_us < self.RX_RECOVERY_US

    def arming_disable_flags(self):
        """The 4.5 arming-disable mask as the board would report it now."""
        fw = self.fw
        t = self._now_us()
        mask = 0
        if self._rx_lost_now(t):
            mask |= 1 << bf_flags.RXLOSS
        if fw.calibrating:
            mask |= 1 << bf_flags.CALIB
        if not fw.imu.small_angles_25:
            mask |= 1 << bf_flags.ANGLE
        if not fw.armed and self._rc[3] >= self.MIN_CHECK:
            mask |= 1 << bf_flags.THROTTLE
        if self._switch_latched:
            mask |= 1 << bf_flags.ARMSWITCH
        return mask

    def _switch_on(self):
        aux = self.fw.arm_aux
        return bool(aux) and self._rc[3 + aux] > AUX_ON

    def _watch(self):
        super()._watch()
        t = self._now_us()
        lost = self._rx_lost_now(t)
        if lost and not self._rx_lost:
            self.n['rx_losses'] += 1
        self._rx_lost = lost
        if not self._switch_on():
            self._switch_latched = False
        elif not self.fw.armed and (self.arming_disable_flags() & ~(1 << bf_flags.ARMSWITCH)):
            self._switch_latched = True

    def _on_rc(self, logical):
        t = self._now_us()
        if self._last_rc_us is not None:
            gap = (t - self._last_rc_us) / 1000.0
            self.n['rc_gap_max_ms'] = max(self.n['rc_gap_max_ms'], gap)
        if self._rx_since_us is None or self._last_rc_us is None or \
                t - self._last_rc_us > self.RX_LOSS_US:
            self._rx_since_us = t
        self._last_rc_us = t
        self._rc = tuple(logical)
        super()._on_rc(logical)

    def _status(self, extended):
        fw = self.fw
        bf = m.BetaflightStatus(0, bf_flags.COUNT_4_5, self.arming_disable_flags(), 0, 0)
        return m.Status.betaflight_reply(fw.cycle_time_us, 1 | 32, 1 if fw.armed else 0, bf,
                                         extended=extended)

    def answer(self, f):
        fw = self.fw
        cmd = f.cmd
        msg = None
        if cmd == m.API_VERSION:
            msg = m.ApiVersion(0, 1, 46)
        elif cmd == m.FC_VARIANT:
            msg = m.FcVariant('BTFL')
        elif cmd == m.FC_VERSION:
            msg = m.FcVersion(4, 5, 2)
        elif cmd == m.BOARD_INFO:
            msg = m.BoardInfo('VBRD', target='BICOPTER_VIRTUAL',
                              gyro_rate=round(1e6 / LOOP_TIME_US))
        elif cmd in (m.STATUS, m.STATUS_EX):
            msg = self._status(cmd == m.STATUS_EX)
        elif cmd == m.RAW_IMU:
            acc, gyro = units.imu_to_flu(m.RawImu(tuple(fw.acc_smooth), tuple(fw.gyro_data)),
                                         self._mw_scale)
            msg = m.RawImu(*units.flu_to_imu(acc, gyro, self.scale), (0, 0, 0))
        elif cmd == m.RC:
            msg = m.Rc(tuple(fw.rc_data) + (1500,) * 10)
        elif cmd == m.ANALOG:
            msg = m.Analog(fw.vbat, 0, 0, fw.amperage, fw.vbat * 10)
        elif cmd == m.PID:
            msg = m.Pid(tuple(tuple(fw.pid[i]) for i in self._ROWS))
        elif cmd == m.SET_PID:
            if len(f.payload) >= 15:
                rows = [list(r) for r in fw.pid]
                for i, row in zip(self._ROWS, m.Pid.from_payload(f.payload, BF).gains):
                    rows[i] = list(row)
                fw.set_pid(rows)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_RAW_RC:
            if len(f.payload) >= 16:
                a, e, t, r, *aux = m.SetRawRc.from_payload(f.payload[:16]).channels
                self._on_rc((a, e, r, t, *aux))
                fw.set_raw_rc((a, e, r, t, *aux))
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_MOTOR:
            if len(f.payload) >= 16 and not fw.armed:
                fw.motor_test(m.SetMotor.from_payload(f.payload[:16]).values)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd in self.UNANSWERED or (cmd == m.SERVO and not self.servos):
            self.n['unknown'] += 1
            return encode_v1(cmd, b'', ERROR)
        if msg is not None:
            return encode_v1(cmd, msg.to_payload(BF), FROM_BOARD)
        return super().answer(f)


def responder(firmware, dialect=MW, acc_1g=2048, servos=True):
    """The MSP responder of ``dialect`` for ``firmware`` (``acc_1g``: Betaflight's
    accelerometer counts per g; ``servos`` False: a Betaflight build without servos)."""
    if dialect == BF:
        return BetaflightResponder(firmware, acc_1g, servos)
    return MspResponder(firmware)
