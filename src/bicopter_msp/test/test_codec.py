"""MSP framing on byte-exact frames worked out by hand."""

import pytest

from bicopter_msp.codec import (ERROR, FROM_BOARD, TO_BOARD, V1, V2, Frame, crc8_dvb_s2,
                                encode_v1, encode_v2)
from bicopter_msp.parser import decode_one


def test_v1_request_ident():
    # size 0, cmd 100 (0x64): checksum = 0x00 ^ 0x64
    assert encode_v1(100) == b'$M<\x00\x64\x64'


def test_v1_attitude_reply_by_hand():
    # roll 10, pitch -5, heading 90 → 0a 00 fb ff 5a 00
    # checksum 06^6c^0a^00^fb^ff^5a^00 = 0x3e
    payload = bytes.fromhex('0a00fbff5a00')
    frame = encode_v1(108, payload, FROM_BOARD)
    assert frame == b'$M>\x06\x6c' + payload + b'\x3e'
    assert decode_one(frame) == Frame(V1, FROM_BOARD, 108, payload)


def test_v1_error_frame():
    frame = encode_v1(1, b'', ERROR)
    assert frame == b'$M!\x00\x01\x01'
    assert decode_one(frame).is_error


def test_jumbo_frame_layout():
    # size 255 marks jumbo: then cmd, then the real size u16 (300 = 2c 01); XOR ff^74^2c^01 = a6
    frame = encode_v1(116, bytes(300), FROM_BOARD)
    assert frame[:8] == b'$M>\xff\x74\x2c\x01\x00'
    assert frame[-1] == 0xA6
    assert len(frame) == 7 + 300 + 1
    assert decode_one(frame).payload == bytes(300)


def test_crc8_dvb_s2_check_value():
    assert crc8_dvb_s2(b'123456789') == 0xBC


def test_v2_ident_request():
    # flags 0, cmd 100 = 64 00, size 0 = 00 00; CRC-8/DVB-S2 of 00 64 00 00 00 = 0x8f
    assert encode_v2(100) == bytes.fromhex('24583c00640000008f')


def test_v2_roundtrip_large_command():
    frame = encode_v2(0x1F01, b'\x01\x02\x03', FROM_BOARD, flags=0)
    f = decode_one(frame)
    assert (f.version, f.cmd, f.payload, f.direction) == (V2, 0x1F01, b'\x01\x02\x03', FROM_BOARD)


def test_encode_refuses_what_does_not_fit():
    with pytest.raises(ValueError):
        encode_v1(300)
    with pytest.raises(ValueError):
        encode_v2(70000)


def test_frame_encode_matches_functions():
    assert Frame(V1, TO_BOARD, 102).encode() == encode_v1(102)
    assert Frame(V2, TO_BOARD, 102, b'x').encode() == encode_v2(102, b'x')
