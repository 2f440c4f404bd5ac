"""The board side of MSP, as MultiWii 2.4 answers it (``Protocol.cpp``), ROS-free and I/O-free.

:class:`MspResponder` takes the bytes a host sent, parses them the way MultiWii does for the
purposes that matter to a host (``$M<`` only, payload at most 64 bytes, a bad checksum or an
oversize frame dropped silently, no v2), and answers at most one frame per firmware loop — the
firmware's ``serialCom`` handles one MSP frame per port per loop. Replies carry the firmware's
state in its units. Commands it does not know get ``$M!`` with the command number, as MultiWii's
``headSerialError`` does; ANCHORS.md's acknowledgements (empty replies) are sent for SET_PID,
SET_MOTOR (dynamic-balance build only) and EEPROM_WRITE; SET_RAW_RC gets no reply.

The firmware object (:class:`~bicopter_bridge.board_firmware.MultiWiiFirmware`) supplies the
state and accepts the SET commands.
"""

from collections import deque

from .msp import messages as m
from .msp.codec import ERROR, FROM_BOARD, TO_BOARD, encode_v1
from .msp.parser import StreamParser

MW = m.MULTIWII


class MspResponder:
    """MultiWii 2.4 MSP replies for ``firmware``; one frame handled per :meth:`service` call."""

    def __init__(self, firmware):
        self.fw = firmware
        self.parser = StreamParser(max_payload=m.MAX_PAYLOAD[MW], timeout=None, accept_v2=False)
        self._inbox = deque()
        self.n = {'handled': 0, 'unknown': 0, 'refused_set_motor': 0}

    def receive(self, data, now):
        """Bytes from the host."""
        for f in self.parser.feed(data, now):
            if f.direction == TO_BOARD:
                self._inbox.append(f)

    @property
    def backlog(self):
        return len(self._inbox)

    def service(self):
        """Handle the next pending frame (if any); return the reply bytes (maybe empty)."""
        if not self._inbox:
            return b''
        f = self._inbox.popleft()
        self.n['handled'] += 1
        return self.answer(f)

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
        elif cmd == m.SET_RAW_RC:
            if len(f.payload) >= 16:
                fw.set_raw_rc(m.SetRawRc.from_payload(f.payload[:16]).channels)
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
    """The same simulated board answering in Betaflight's dialect (API 1.46 = 4.5), to exercise
    a host's Betaflight path without a Betaflight build: IDENT is unknown; API_VERSION,
    FC_VARIANT ``BTFL``; RAW_IMU gyro in °/s and accelerometer in 2048 per g; ANALOG with the
    0.01 V field; a 5-row PID table (roll, pitch, yaw, level, mag); SET_RAW_RC in AETR order,
    acknowledged; SET_MOTOR taken (motor test) only while disarmed. Payloads up to 192 bytes.
    The firmware underneath stays MultiWii's loop; this is a dialect, not Betaflight.
    """

    _ROWS = tuple(m.PID_AXES[MW].index(a) for a in m.PID_AXES[m.BETAFLIGHT])

    def __init__(self, firmware):
        super().__init__(firmware)
        self.parser = StreamParser(max_payload=m.MAX_PAYLOAD[m.BETAFLIGHT], timeout=None,
                                   accept_v2=True)

    def answer(self, f):
        fw = self.fw
        cmd = f.cmd
        bf = m.BETAFLIGHT
        msg = None
        if cmd == m.API_VERSION:
            msg = m.ApiVersion(0, 1, 46)
        elif cmd == m.FC_VARIANT:
            msg = m.FcVariant('BTFL')
        elif cmd == m.STATUS:
            # + system load, gyro cycle, no extra flight modes, arming-disable flags, config
            extra = bytes((0, 0)) + (fw.cycle_time_us).to_bytes(2, 'little') + bytes(
                (0, 25)) + (0).to_bytes(4, 'little') + bytes((0,))
            msg = m.Status(fw.cycle_time_us, fw.i2c_errors, fw.sensors, 1 if fw.armed else 0,
                           0, extra)
        elif cmd == m.RAW_IMU:
            gyro = tuple(int(round(g / 4.1)) for g in fw.gyro_data)
            acc = tuple(a * 4 for a in fw.acc_smooth)
            msg = m.RawImu(acc, gyro, (0, 0, 0))
        elif cmd == m.ANALOG:
            msg = m.Analog(fw.vbat, 0, 0, fw.amperage, fw.vbat * 10)
        elif cmd == m.PID:
            msg = m.Pid(tuple(tuple(fw.pid[i]) for i in self._ROWS))
        elif cmd == m.SET_PID:
            if len(f.payload) >= 15:
                rows = [list(r) for r in fw.pid]
                for i, row in zip(self._ROWS, m.Pid.from_payload(f.payload, bf).gains):
                    rows[i] = list(row)
                fw.set_pid(rows)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_RAW_RC:
            if len(f.payload) >= 16:
                a, e, t, r, *aux = m.SetRawRc.from_payload(f.payload[:16]).channels
                fw.set_raw_rc((a, e, r, t, *aux))
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.SET_MOTOR:
            if len(f.payload) >= 16 and not fw.armed:
                fw.motor_test(m.SetMotor.from_payload(f.payload[:16]).values)
            return encode_v1(cmd, b'', FROM_BOARD)
        elif cmd == m.IDENT:
            self.n['unknown'] += 1
            return encode_v1(cmd, b'', ERROR)
        if msg is not None:
            return encode_v1(cmd, msg.to_payload(bf), FROM_BOARD)
        return super().answer(f)


def responder(firmware, dialect=MW):
    """The MSP responder of ``dialect`` for ``firmware``."""
    return BetaflightResponder(firmware) if dialect == m.BETAFLIGHT else MspResponder(firmware)
