"""Typed MSP messages of MultiWii 2.4 and Betaflight: payload ↔ fields, in the board's units.

Every class has ``CMD``, ``to_payload(dialect)`` and ``from_payload(payload, dialect)``. Fields
keep the firmware's integer units (named in each docstring); :mod:`.units` converts to SI.
A payload too short for its message raises :class:`PayloadError` (the caller counts it).
Requests to read are empty frames with the message's ``CMD`` (:func:`request`).
"""

from dataclasses import dataclass, field
import struct

from .codec import FROM_BOARD, TO_BOARD, encode_v1

from bicopter_common.board_units import BETAFLIGHT, MULTIWII  # noqa: F401 (dialect names)
DIALECTS = (MULTIWII, BETAFLIGHT)

API_VERSION = 1
FC_VARIANT = 2
FC_VERSION = 3
BOARD_INFO = 4
IDENT = 100
STATUS = 101
RAW_IMU = 102
SERVO = 103
MOTOR = 104
RC = 105
ATTITUDE = 108
ALTITUDE = 109
ANALOG = 110
RC_TUNING = 111
PID = 112
BOX = 113
BOXNAMES = 116
BOXIDS = 119
STATUS_EX = 150
SET_RAW_RC = 200
SET_PID = 202
SET_BOX = 203
SET_RC_TUNING = 204
SET_MOTOR = 214
EEPROM_WRITE = 250

NAMES = {API_VERSION: 'API_VERSION', FC_VARIANT: 'FC_VARIANT', FC_VERSION: 'FC_VERSION',
         BOARD_INFO: 'BOARD_INFO', STATUS_EX: 'STATUS_EX', IDENT: 'IDENT', STATUS: 'STATUS',
         RAW_IMU: 'RAW_IMU', SERVO: 'SERVO', MOTOR: 'MOTOR', RC: 'RC', ATTITUDE: 'ATTITUDE',
         ALTITUDE: 'ALTITUDE', ANALOG: 'ANALOG', RC_TUNING: 'RC_TUNING', PID: 'PID', BOX: 'BOX',
         BOXNAMES: 'BOXNAMES', BOXIDS: 'BOXIDS', SET_RAW_RC: 'SET_RAW_RC', SET_PID: 'SET_PID',
         SET_BOX: 'SET_BOX', SET_RC_TUNING: 'SET_RC_TUNING', SET_MOTOR: 'SET_MOTOR',
         EEPROM_WRITE: 'EEPROM_WRITE'}

#: PID table rows, in payload order.
PID_AXES = {
    MULTIWII: ('roll', 'pitch', 'yaw', 'alt', 'pos', 'posr', 'navr', 'level', 'mag', 'vel'),
    BETAFLIGHT: ('roll', 'pitch', 'yaw', 'level', 'mag'),
}

#: Largest payload the firmware accepts (bytes): MultiWii's ``INBUF_SIZE``, Betaflight's
#: ``MSP_PORT_INBUF_SIZE``.
MAX_PAYLOAD = {MULTIWII: 64, BETAFLIGHT: 192}
#: Largest reply payload the firmware sends without a jumbo frame (bytes): MultiWii's 128-byte TX
#: ring less the 6 framing bytes; Betaflight's ``MSP_PORT_OUTBUF_SIZE`` (256).
MAX_REPLY = {MULTIWII: 122, BETAFLIGHT: 256}

#: MultiWii 2.4 multitype codes (IDENT).
MULTITYPE_BI = 4


class PayloadError(ValueError):
    """A payload is too short or malformed for its message."""


def _need(payload, n, what):
    if len(payload) < n:
        raise PayloadError(f'{what}: payload of {len(payload)} bytes, need {n}')


def request(cmd):
    """The v1 frame that asks the board for message ``cmd``."""
    return encode_v1(cmd, b'', TO_BOARD)


def reply(msg, dialect=MULTIWII):
    """The v1 reply frame carrying ``msg`` (what a board sends)."""
    return encode_v1(msg.CMD, msg.to_payload(dialect), FROM_BOARD)


def command(msg, dialect=MULTIWII):
    """The v1 frame that sends ``msg`` to the board (SET_* commands)."""
    return encode_v1(msg.CMD, msg.to_payload(dialect), TO_BOARD)


@dataclass(frozen=True)
class Ident:
    """MultiWii IDENT: firmware ``version`` (240 = 2.4), ``multitype`` (BI = 4),
    ``msp_version``, ``capability`` bits. Betaflight does not implement it."""

    CMD = IDENT
    version: int = 240
    multitype: int = MULTITYPE_BI
    msp_version: int = 0
    capability: int = 0

    def to_payload(self, dialect=MULTIWII):
        return struct.pack('<BBBI', self.version, self.multitype, self.msp_version,
                           self.capability)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 7, 'IDENT')
        return cls(*struct.unpack_from('<BBBI', payload))


@dataclass(frozen=True)
class ApiVersion:
    """Betaflight API_VERSION: MSP ``protocol`` and API ``major``.``minor``
    (1.46 = Betaflight 4.5). MultiWii answers with an error frame."""

    CMD = API_VERSION
    protocol: int = 0
    major: int = 1
    minor: int = 46

    def to_payload(self, dialect=BETAFLIGHT):
        return bytes((self.protocol, self.major, self.minor))

    @classmethod
    def from_payload(cls, payload, dialect=BETAFLIGHT):
        _need(payload, 3, 'API_VERSION')
        return cls(payload[0], payload[1], payload[2])

    @property
    def version(self):
        """``(major, minor)`` for comparisons."""
        return (self.major, self.minor)


@dataclass(frozen=True)
class FcVariant:
    """Betaflight FC_VARIANT: four ASCII letters (``BTFL``, ``INAV``)."""

    CMD = FC_VARIANT
    identifier: str = 'BTFL'

    def to_payload(self, dialect=BETAFLIGHT):
        return self.identifier.encode('ascii', 'replace')[:4].ljust(4, b' ')

    @classmethod
    def from_payload(cls, payload, dialect=BETAFLIGHT):
        _need(payload, 4, 'FC_VARIANT')
        return cls(bytes(payload[:4]).decode('ascii', 'replace'))


@dataclass(frozen=True)
class FcVersion:
    """Betaflight FC_VERSION: firmware ``major``.``minor``.``patch`` (4.5.2)."""

    CMD = FC_VERSION
    major: int = 4
    minor: int = 5
    patch: int = 2

    def to_payload(self, dialect=BETAFLIGHT):
        return bytes((self.major, self.minor, self.patch))

    @classmethod
    def from_payload(cls, payload, dialect=BETAFLIGHT):
        _need(payload, 3, 'FC_VERSION')
        return cls(payload[0], payload[1], payload[2])


@dataclass(frozen=True)
class BoardInfo:
    """Betaflight BOARD_INFO (``msp.c``): ``identifier`` (4 ASCII letters; ``SITL`` for the
    simulator), ``hardware_revision``, ``fc_type`` (0 FC, 2 with MAX7456 OSD),
    ``capabilities`` bits, ``target`` name, ``board_name``, ``manufacturer``, 32-byte
    ``signature``, ``mcu_type``, ``config_state``, ``gyro_rate`` (Hz), ``problems`` bits (bit 0
    accelerometer not calibrated, bit 1 motor protocol disabled). Only the identifier and target
    are needed by the bridge; the rest is kept when present."""

    CMD = BOARD_INFO
    identifier: str = 'BTFL'
    hardware_revision: int = 0
    fc_type: int = 0
    capabilities: int = 0
    target: str = ''
    board_name: str = ''
    manufacturer: str = ''
    mcu_type: int = 0
    config_state: int = 0
    gyro_rate: int = 0
    problems: int = 0

    def to_payload(self, dialect=BETAFLIGHT):
        def text(s):
            b = s.encode('ascii', 'replace')
            return bytes((len(b),)) + b
        return (self.identifier.encode('ascii', 'replace')[:4].ljust(4, b' ') +
                struct.pack('<HBB', self.hardware_revision, self.fc_type, self.capabilities) +
                text(self.target) + text(self.board_name) + text(self.manufacturer) +
                bytes(32) + struct.pack('<BBHIBB', self.mcu_type, self.config_state,
                                        self.gyro_rate, self.problems, 0, 0))

    @classmethod
    def from_payload(cls, payload, dialect=BETAFLIGHT):
        _need(payload, 9, 'BOARD_INFO')
        ident = bytes(payload[:4]).decode('ascii', 'replace')
        rev, fc_type, caps = struct.unpack_from('<HBB', payload, 4)
        strings = []
        i = 8
        for _ in range(3):
            if i >= len(payload) or i + 1 + payload[i] > len(payload):
                raise PayloadError(f'BOARD_INFO: string at byte {i} runs past the payload of '
                                   f'{len(payload)} bytes')
            n = payload[i]
            strings.append(bytes(payload[i + 1:i + 1 + n]).decode('ascii', 'replace'))
            i += 1 + n
        rest = {}
        if len(payload) >= i + 32 + 8:
            mcu, cfg, rate, problems = struct.unpack_from('<BBHI', payload, i + 32)
            rest = dict(mcu_type=mcu, config_state=cfg, gyro_rate=rate, problems=problems)
        return cls(ident, rev, fc_type, caps, *strings, **rest)


@dataclass(frozen=True)
class BetaflightStatus:
    """What Betaflight appends to STATUS / STATUS_EX (``msp.c``, ``MSP_STATUS``), decoded.

    ``load`` (system load, 0.1 %), ``arming_flag_count`` (``ARMING_DISABLE_FLAGS_COUNT``: 26 on
    4.4 and 4.5), ``arming_disable_flags`` (bit i = ``armingDisableFlagNames[i]``, see
    :mod:`.flags`), ``config_state`` (bit 0: reboot required), ``cpu_temp`` (°C, API 1.46 on;
    None before).
    """

    load: int = 0
    arming_flag_count: int = 0
    arming_disable_flags: int = 0
    config_state: int = 0
    cpu_temp: int = None


@dataclass(frozen=True)
class Status:
    """STATUS: ``cycle_time`` (µs), ``i2c_errors``, ``sensors`` bits (acc 1, baro 2, mag 4,
    gps 8, sonar 16; Betaflight adds gyro 32), ``mode_flags`` (bit i = box i active; box 0 is ARM
    on both), ``setting`` (MultiWii: current setting; Betaflight: PID profile). Betaflight appends
    more fields, kept as ``extra`` bytes and decoded by :meth:`betaflight`.

    Betaflight 4.5's layout after the 11 common bytes (``msp.c``; 24 bytes in all, as captured
    from 4.5.2): u16 system load, u16 gyro cycle time (STATUS) or u8 PID-profile count + u8
    rate profile (STATUS_EX), u8 n + n bytes of further flight-mode flags, u8 arming-disable
    flag count, u32 arming-disable flags, u8 configuration state, u16 CPU temperature (API 1.46).
    """

    CMD = STATUS
    cycle_time: int = 0
    i2c_errors: int = 0
    sensors: int = 0
    mode_flags: int = 0
    setting: int = 0
    extra: bytes = b''

    def to_payload(self, dialect=MULTIWII):
        return struct.pack('<HHHIB', self.cycle_time, self.i2c_errors, self.sensors,
                           self.mode_flags, self.setting) + bytes(self.extra)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 11, 'STATUS')
        return cls(*struct.unpack_from('<HHHIB', payload), extra=bytes(payload[11:]))

    def armed(self, arm_box=0):
        """Whether the ARM box (``arm_box``, 0 on MultiWii and Betaflight) is active."""
        return bool(self.mode_flags >> arm_box & 1)

    def betaflight(self):
        """The Betaflight fields of ``extra`` (:class:`BetaflightStatus`), or None when ``extra``
        is too short to hold them (MultiWii, or a truncated reply)."""
        x = self.extra
        if len(x) < 5:
            return None
        n = x[4] & 0x0F
        i = 5 + n
        if len(x) < i + 6:
            return None
        count = x[i]
        flags = struct.unpack_from('<I', x, i + 1)[0]
        temp = struct.unpack_from('<H', x, i + 6)[0] if len(x) >= i + 8 else None
        return BetaflightStatus(struct.unpack_from('<H', x, 0)[0], count, flags, x[i + 5], temp)

    @classmethod
    def betaflight_reply(cls, cycle_time, sensors, mode_flags, bf, profile=0, i2c_errors=0,
                         extended=False):
        """A Betaflight 4.5 STATUS (or STATUS_EX when ``extended``) carrying ``bf``
        (:class:`BetaflightStatus`); what the virtual board's Betaflight personality sends."""
        middle = bytes((4, 0)) if extended else struct.pack('<H', 0)
        extra = (struct.pack('<H', bf.load) + middle + bytes((0, bf.arming_flag_count)) +
                 struct.pack('<IBH', bf.arming_disable_flags, bf.config_state,
                             bf.cpu_temp or 0))
        return cls(cycle_time, i2c_errors, sensors, mode_flags, profile, extra)


@dataclass(frozen=True)
class RawImu:
    """RAW_IMU: ``acc``, ``gyro``, ``mag`` — three i16 each, in the firmware's axes and units
    (MultiWii/MPU6050: its remapped axes, acc 512 per g, gyro ≈ 4.1 per °/s; Betaflight: body
    axes x forward, y left, z up, gyro in raw counts ≈ 16.4 per °/s, acc in the sensor's counts
    per g since 4.5 — :mod:`.units`)."""

    CMD = RAW_IMU
    acc: tuple = (0, 0, 0)
    gyro: tuple = (0, 0, 0)
    mag: tuple = (0, 0, 0)

    def to_payload(self, dialect=MULTIWII):
        return struct.pack('<9h', *self.acc, *self.gyro, *self.mag)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 18, 'RAW_IMU')
        v = struct.unpack_from('<9h', payload)
        return cls(v[0:3], v[3:6], v[6:9])


def _u16_list(payload, what, count=None):
    n = len(payload) // 2 if count is None else count
    _need(payload, 2 * n, what)
    return struct.unpack_from(f'<{n}H', payload)


@dataclass(frozen=True)
class Servo:
    """SERVO: servo pulses (µs), eight on MultiWii and Betaflight."""

    CMD = SERVO
    values: tuple = (1500,) * 8

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.values)}H', *self.values)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'SERVO'))


@dataclass(frozen=True)
class Motor:
    """MOTOR: motor pulses (µs), eight. MultiWii BI: [0] left, [1] right."""

    CMD = MOTOR
    values: tuple = (1000,) * 8

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.values)}H', *self.values)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'MOTOR'))


@dataclass(frozen=True)
class Rc:
    """RC: channel pulses (µs). MultiWii order roll, pitch, yaw, throttle, aux1…;
    Betaflight replies in its internal order (roll, pitch, yaw, throttle, aux…) too."""

    CMD = RC
    channels: tuple = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.channels)}H', *self.channels)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'RC'))


@dataclass(frozen=True)
class Attitude:
    """ATTITUDE: ``roll`` and ``pitch`` in 0.1°, ``heading`` in ° (firmware signs:
    roll right-side-down positive, pitch nose-up positive, heading clockwise from north)."""

    CMD = ATTITUDE
    roll: int = 0
    pitch: int = 0
    heading: int = 0

    def to_payload(self, dialect=MULTIWII):
        return struct.pack('<3h', self.roll, self.pitch, self.heading)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 6, 'ATTITUDE')
        return cls(*struct.unpack_from('<3h', payload))


@dataclass(frozen=True)
class Altitude:
    """ALTITUDE: ``altitude`` (cm, i32), ``vario`` (cm/s, i16)."""

    CMD = ALTITUDE
    altitude: int = 0
    vario: int = 0

    def to_payload(self, dialect=MULTIWII):
        return struct.pack('<ih', self.altitude, self.vario)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 6, 'ALTITUDE')
        return cls(*struct.unpack_from('<ih', payload))


@dataclass(frozen=True)
class Analog:
    """ANALOG. MultiWii: ``vbat`` (0.1 V, u8), ``power_meter`` (sum, u16), ``rssi`` (0..1023),
    ``amperage`` (u16, 0.01 A). Betaflight: ``vbat`` (0.1 V), ``power_meter`` = mAh drawn,
    ``rssi``, ``amperage`` (i16, 0.01 A), ``voltage`` (0.01 V, u16; None on MultiWii)."""

    CMD = ANALOG
    vbat: int = 0
    power_meter: int = 0
    rssi: int = 0
    amperage: int = 0
    voltage: int = None

    def to_payload(self, dialect=MULTIWII):
        if dialect == BETAFLIGHT:
            return struct.pack('<BHHhH', self.vbat, self.power_meter, self.rssi, self.amperage,
                               self.voltage or self.vbat * 10)
        return struct.pack('<BHHH', self.vbat, self.power_meter, self.rssi, self.amperage)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        if dialect == BETAFLIGHT:
            _need(payload, 7, 'ANALOG')
            vbat, mah, rssi, amps = struct.unpack_from('<BHHh', payload)
            voltage = struct.unpack_from('<H', payload, 7)[0] if len(payload) >= 9 else None
            return cls(vbat, mah, rssi, amps, voltage)
        _need(payload, 7, 'ANALOG')
        return cls(*struct.unpack_from('<BHHH', payload))


@dataclass(frozen=True)
class Pid:
    """PID table: ``gains`` = ((P8, I8, D8), …) u8 integers, one row per :data:`PID_AXES` entry
    of the dialect (MultiWii 10 rows, Betaflight 5)."""

    CMD = PID
    gains: tuple = field(default_factory=tuple)

    def to_payload(self, dialect=MULTIWII):
        return bytes(v for row in self.gains for v in row)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        rows = len(PID_AXES[dialect])
        _need(payload, 3 * rows, 'PID')
        return cls(tuple(tuple(payload[3 * r:3 * r + 3]) for r in range(rows)))

    def axis(self, name, dialect=MULTIWII):
        """``(P8, I8, D8)`` of axis ``name`` (``roll``, ``level``, …)."""
        return self.gains[PID_AXES[dialect].index(name)]

    def with_axis(self, name, pid, dialect=MULTIWII):
        """A copy with axis ``name`` set to ``pid`` = (P8, I8, D8)."""
        rows = list(self.gains)
        rows[PID_AXES[dialect].index(name)] = tuple(int(v) for v in pid)
        return type(self)(tuple(rows))


@dataclass(frozen=True)
class SetPid(Pid):
    """SET_PID: same layout as PID; RAM only until EEPROM_WRITE. Empty acknowledgement."""

    CMD = SET_PID


@dataclass(frozen=True)
class RcTuning:
    """MultiWii 2.4 RC_TUNING: ``conf.rcRate8``, ``rcExpo8``, ``rollPitchRate``, ``yawRate``,
    ``dynThrPID``, ``thrMid8``, ``thrExpo8`` — seven u8 in hundredths (MultiWii's GUI shows them
    /100: RC rate 0.90, expo 0.65, throttle mid 0.50). Betaflight's RC_TUNING has another
    layout and is not read by the bridge."""

    CMD = RC_TUNING
    rc_rate8: int = 90
    rc_expo8: int = 65
    roll_pitch_rate: int = 0
    yaw_rate: int = 0
    dyn_thr_pid: int = 0
    thr_mid8: int = 50
    thr_expo8: int = 0

    FIELDS = ('rc_rate8', 'rc_expo8', 'roll_pitch_rate', 'yaw_rate', 'dyn_thr_pid', 'thr_mid8',
              'thr_expo8')

    def to_payload(self, dialect=MULTIWII):
        return bytes(getattr(self, f) for f in self.FIELDS)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        _need(payload, 7, 'RC_TUNING')
        return cls(*payload[:7])

    def values(self):
        """The seven bytes in payload order."""
        return tuple(getattr(self, f) for f in self.FIELDS)


@dataclass(frozen=True)
class SetRcTuning(RcTuning):
    """SET_RC_TUNING: same layout as RC_TUNING; RAM until EEPROM_WRITE, and MultiWii recomputes
    its stick and throttle curves only then (``readEEPROM``). Empty acknowledgement."""

    CMD = SET_RC_TUNING


@dataclass(frozen=True)
class Box:
    """MultiWii BOX: ``conf.activate`` of each box (u16; bit 3i / 3i+1 / 3i+2 = AUX(i+1) low /
    mid / high turns the box on), in the board's box order (BOXNAMES)."""

    CMD = BOX
    activate: tuple = ()

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.activate)}H', *self.activate)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'BOX'))


@dataclass(frozen=True)
class SetBox(Box):
    """SET_BOX: same layout as BOX. Empty acknowledgement."""

    CMD = SET_BOX


@dataclass(frozen=True)
class BoxNames:
    """BOXNAMES: the board's box names, ``;``-terminated ASCII (``ARM;ANGLE;HORIZON;MAG;``)."""

    CMD = BOXNAMES
    names: tuple = ()

    def to_payload(self, dialect=MULTIWII):
        return ''.join(f'{n};' for n in self.names).encode('ascii')

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(tuple(n for n in bytes(payload).decode('ascii', 'replace').split(';') if n))


@dataclass(frozen=True)
class BoxIds:
    """BOXIDS: the permanent id of each box, one byte per box in BOXNAMES' order (ARM 0, ANGLE 1,
    HORIZON 2, MAG 5, …)."""

    CMD = BOXIDS
    ids: tuple = ()

    def to_payload(self, dialect=MULTIWII):
        return bytes(self.ids)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(tuple(payload))


@dataclass(frozen=True)
class SetRawRc:
    """SET_RAW_RC: channel pulses (µs), MultiWii order roll, pitch, yaw, throttle, aux1–4.
    MultiWii sends no reply; the override lapses without refresh. Betaflight maps the channels
    through its rcmap (default AETR) and acknowledges with an empty reply."""

    CMD = SET_RAW_RC
    channels: tuple = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.channels)}H', *self.channels)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'SET_RAW_RC'))


@dataclass(frozen=True)
class SetMotor:
    """SET_MOTOR: eight motor pulses (µs). Betaflight: accepted only while disarmed;
    MultiWii: only in its dynamic-balance build. Empty acknowledgement."""

    CMD = SET_MOTOR
    values: tuple = (1000,) * 8

    def to_payload(self, dialect=MULTIWII):
        return struct.pack(f'<{len(self.values)}H', *self.values)

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls(_u16_list(payload, 'SET_MOTOR'))


@dataclass(frozen=True)
class EepromWrite:
    """EEPROM_WRITE: empty; stores PIDs and settings. Empty acknowledgement."""

    CMD = EEPROM_WRITE

    def to_payload(self, dialect=MULTIWII):
        return b''

    @classmethod
    def from_payload(cls, payload, dialect=MULTIWII):
        return cls()


MESSAGES = {cls.CMD: cls for cls in (
    Ident, ApiVersion, FcVariant, FcVersion, BoardInfo, Status, RawImu, Servo, Motor, Rc,
    Attitude, Altitude, Analog, RcTuning, Pid, Box, BoxNames, BoxIds, SetPid, SetBox,
    SetRcTuning, SetRawRc, SetMotor, EepromWrite)}


MESSAGES[STATUS_EX] = Status


def decode(frame, dialect=MULTIWII):
    """The typed message of a reply ``frame``; None for an unknown command or an empty ack.
    STATUS_EX decodes as :class:`Status` (same layout but for two bytes, see there).

    Acks of SET_* commands are empty replies and decode to None. Raises :class:`PayloadError`
    for a payload too short for its message.
    """
    cls = MESSAGES.get(frame.cmd)
    if cls is None or (frame.direction == FROM_BOARD and frame.cmd >= 200):
        return None
    return cls.from_payload(frame.payload, dialect)
