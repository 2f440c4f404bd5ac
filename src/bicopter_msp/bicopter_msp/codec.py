"""MSP framing: encode and check frames of MSP v1 (with Betaflight's jumbo frames) and MSP v2.

No ROS, no I/O. All multi-byte fields are little-endian.

- v1: ``$ M dir size:u8 cmd:u8 payload checksum``; checksum = XOR of size, cmd and the payload.
  Jumbo (Betaflight): size byte 255, cmd, then the real size as u16 (all in the XOR), for
  payloads of 255 bytes or more.
- v2: ``$ X dir flags:u8 cmd:u16 size:u16 payload crc``; crc = CRC-8/DVB-S2 (poly 0xD5, init 0)
  over flags..payload.

``dir`` is ``<`` (to the board), ``>`` (a reply) or ``!`` (an error reply: unknown command).
"""

from dataclasses import dataclass
import struct

TO_BOARD = ord('<')
FROM_BOARD = ord('>')
ERROR = ord('!')
DIRECTIONS = (TO_BOARD, FROM_BOARD, ERROR)

V1 = 1
V2 = 2

JUMBO_SIZE = 255


@dataclass(frozen=True)
class Frame:
    """One MSP frame: ``version`` 1 or 2, ``direction`` (``TO_BOARD``, ``FROM_BOARD``,
    ``ERROR``), command ``cmd``, ``payload`` bytes and (v2 only) ``flags``."""

    version: int
    direction: int
    cmd: int
    payload: bytes = b''
    flags: int = 0

    @property
    def is_error(self):
        """True for an error reply (``$M!`` / ``$X!``)."""
        return self.direction == ERROR

    def encode(self):
        """The frame's bytes on the wire."""
        if self.version == V1:
            return encode_v1(self.cmd, self.payload, self.direction)
        return encode_v2(self.cmd, self.payload, self.direction, self.flags)


def xor_checksum(data, start=0):
    """XOR of ``start`` and every byte of ``data`` (MSP v1 checksum)."""
    c = start
    for b in data:
        c ^= b
    return c


def _crc8_table():
    table = []
    for i in range(256):
        crc = i
        for _ in range(8):
            crc = ((crc << 1) ^ 0xD5) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return bytes(table)


_CRC8_TABLE = _crc8_table()


def crc8_dvb_s2(data, crc=0):
    """CRC-8/DVB-S2 (poly 0xD5, init ``crc``, no reflection, no final XOR) of ``data``."""
    table = _CRC8_TABLE
    for b in data:
        crc = table[crc ^ b]
    return crc


def encode_v1(cmd, payload=b'', direction=TO_BOARD):
    """An MSP v1 frame; payloads of 255 bytes or more become a jumbo frame.

    ``cmd`` must fit a byte (0..255); payload at most 65535 bytes.
    """
    if not 0 <= cmd <= 255:
        raise ValueError(f'MSP v1 command {cmd} does not fit a byte (use v2)')
    payload = bytes(payload)
    n = len(payload)
    if n >= JUMBO_SIZE:
        if n > 0xFFFF:
            raise ValueError(f'payload of {n} bytes is too long for a jumbo frame')
        head = bytes((JUMBO_SIZE, cmd)) + struct.pack('<H', n)
    else:
        head = bytes((n, cmd))
    body = head + payload
    return b'$M' + bytes((direction,)) + body + bytes((xor_checksum(body),))


def encode_v2(cmd, payload=b'', direction=TO_BOARD, flags=0):
    """An MSP v2 frame (``cmd`` 0..65535, payload at most 65535 bytes)."""
    if not 0 <= cmd <= 0xFFFF:
        raise ValueError(f'MSP v2 command {cmd} does not fit 16 bits')
    payload = bytes(payload)
    if len(payload) > 0xFFFF:
        raise ValueError(f'payload of {len(payload)} bytes is too long for MSP v2')
    body = struct.pack('<BHH', flags, cmd, len(payload)) + payload
    return b'$X' + bytes((direction,)) + body + bytes((crc8_dvb_s2(body),))
