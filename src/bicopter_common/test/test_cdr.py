"""The hand-written CDR codec against rclpy's own serialization, both byte orders, bad input."""

import math
import struct

from geometry_msgs.msg import Vector3Stamped
from hypothesis import given, settings, strategies as st
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from bicopter_common import cdr

SETTINGS = settings(max_examples=150, deadline=None)

secs = st.integers(0, 2**31 - 1)
nsecs = st.integers(0, 999_999_999)
# Any Unicode text rclpy can carry: no surrogates (not encodable), no NUL (C string terminator).
texts = st.one_of(
    st.just(''),
    st.text(alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x7e), max_size=24),
    st.text(alphabet=st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'),
            max_size=24),
    st.sampled_from(['base_link', 'ñandú', '機体', 'rotor_é_😀', 'x' * 7, 'y' * 8]),
)
finite = st.floats(allow_nan=False, allow_infinity=False)
doubles = st.lists(finite, max_size=6)
names = st.lists(texts, max_size=6)


def bits(values):
    """The IEEE bit patterns of ``values``, so -0.0 vs 0.0 and NaN payloads count as different."""
    return tuple(struct.pack('<d', v) for v in values)


def ns(sec, nsec):
    return sec * 1_000_000_000 + nsec


def imu_msg(sec, nsec, frame, v):
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    msg.header.frame_id = frame
    o = msg.orientation
    o.x, o.y, o.z, o.w = v[0:4]
    msg.orientation_covariance = list(v[4:13])
    a = msg.angular_velocity
    a.x, a.y, a.z = v[13:16]
    msg.angular_velocity_covariance = list(v[16:25])
    lin = msg.linear_acceleration
    lin.x, lin.y, lin.z = v[25:28]
    msg.linear_acceleration_covariance = list(v[28:37])
    return msg


def imu_encode(sec, nsec, frame, v):
    return cdr.encode_imu(ns(sec, nsec), frame, v[0:4], v[4:13], v[13:16], v[16:25], v[25:28],
                          v[28:37])


def joint_msg(sec, nsec, frame, name, position, velocity, effort):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    msg.header.frame_id = frame
    msg.name = list(name)
    msg.position = list(position)
    msg.velocity = list(velocity)
    msg.effort = list(effort)
    return msg


def vector_msg(sec, nsec, frame, xyz):
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
    msg.header.frame_id = frame
    msg.vector.x, msg.vector.y, msg.vector.z = xyz
    return msg


def vector3_stamped_be(sec, nsec, frame, xyz):
    """A ``Vector3Stamped`` written big endian by hand (encapsulation ``00 00``)."""
    raw = frame.encode('utf-8') + b'\x00'
    body = struct.pack('>iI', sec, nsec) + struct.pack('>I', len(raw)) + raw
    body += b'\x00' * (-len(body) % 8)  # doubles align to 8, counted after the 4-byte header
    return b'\x00\x00\x00\x00' + body + struct.pack('>3d', *xyz)


# --- decode(rclpy bytes) ---------------------------------------------------------------------


def test_cdr_error_is_a_value_error():
    """Callers may catch CdrError as the ValueError it is."""
    assert issubclass(cdr.CdrError, ValueError)


@SETTINGS
@given(secs, nsecs, texts, st.lists(finite, min_size=37, max_size=37))
def test_imu_decodes_rclpy_bytes(sec, nsec, frame, v):
    """decode_imu of serialize_message(Imu) gives the stamp, frame and all 37 doubles in order."""
    d = cdr.decode_imu(serialize_message(imu_msg(sec, nsec, frame, v)))
    assert d.stamp_ns == ns(sec, nsec)
    assert d.frame_id == frame
    assert bits(d.orientation) == bits(v[0:4])
    assert bits(d.orientation_covariance) == bits(v[4:13])
    assert bits(d.angular_velocity) == bits(v[13:16])
    assert bits(d.angular_velocity_covariance) == bits(v[16:25])
    assert bits(d.linear_acceleration) == bits(v[25:28])
    assert bits(d.linear_acceleration_covariance) == bits(v[28:37])


@SETTINGS
@given(secs, nsecs, texts, names, doubles, doubles, doubles)
def test_joint_state_decodes_rclpy_bytes(sec, nsec, frame, name, pos, vel, eff):
    """decode_joint_state of serialize_message(JointState) gives every field back."""
    d = cdr.decode_joint_state(serialize_message(joint_msg(sec, nsec, frame, name, pos, vel, eff)))
    assert d.stamp_ns == ns(sec, nsec)
    assert d.frame_id == frame
    assert d.name == tuple(name)
    assert bits(d.position) == bits(pos)
    assert bits(d.velocity) == bits(vel)
    assert bits(d.effort) == bits(eff)


@SETTINGS
@given(secs, nsecs, texts, st.tuples(finite, finite, finite))
def test_vector3_stamped_decodes_rclpy_bytes(sec, nsec, frame, xyz):
    """decode_vector3_stamped of serialize_message(Vector3Stamped) gives every field back."""
    d = cdr.decode_vector3_stamped(serialize_message(vector_msg(sec, nsec, frame, xyz)))
    assert (d.stamp_ns, d.frame_id) == (ns(sec, nsec), frame)
    assert bits(d.vector) == bits(xyz)


# --- rclpy deserialize(our bytes) ------------------------------------------------------------


@SETTINGS
@given(secs, nsecs, texts, st.lists(finite, min_size=37, max_size=37))
def test_imu_encoding_deserializes_in_rclpy(sec, nsec, frame, v):
    """deserialize_message(encode_imu(...)) equals the Imu, in no more bytes than rclpy's."""
    msg = imu_msg(sec, nsec, frame, v)
    data = imu_encode(sec, nsec, frame, v)
    assert deserialize_message(data, Imu) == msg
    assert len(data) <= len(serialize_message(msg))


@SETTINGS
@given(secs, nsecs, texts, names, doubles, doubles, doubles)
def test_joint_state_encoding_deserializes_in_rclpy(sec, nsec, frame, name, pos, vel, eff):
    """deserialize_message(encode_joint_state(...)) is the JointState; not longer than rclpy's."""
    msg = joint_msg(sec, nsec, frame, name, pos, vel, eff)
    data = cdr.encode_joint_state(ns(sec, nsec), frame, name, pos, vel, eff)
    assert deserialize_message(data, JointState) == msg
    assert len(data) <= len(serialize_message(msg))
    assert cdr.decode_joint_state(data) == (ns(sec, nsec), frame, tuple(name), tuple(pos),
                                            tuple(vel), tuple(eff))


@SETTINGS
@given(secs, nsecs, texts, st.tuples(finite, finite, finite))
def test_vector3_stamped_encoding_deserializes_in_rclpy(sec, nsec, frame, xyz):
    """deserialize_message(encode_vector3_stamped(...)) is the message; not longer than rclpy's."""
    msg = vector_msg(sec, nsec, frame, xyz)
    data = cdr.encode_vector3_stamped(ns(sec, nsec), frame, *xyz)
    assert deserialize_message(data, Vector3Stamped) == msg
    assert len(data) <= len(serialize_message(msg))


NAN_PAYLOAD = struct.unpack('<d', struct.pack('<Q', 0x7ff8_0000_dead_beef))[0]
NEG_NAN = struct.unpack('<d', struct.pack('<Q', 0xfff8_0000_0000_0001))[0]
SPECIAL = [math.nan, math.inf, -math.inf, -0.0, NAN_PAYLOAD, NEG_NAN]


def test_non_finite_effort_survives_bit_exactly():
    """NaN (with payload and sign), ±inf and -0.0 in effort cross both codecs bit for bit."""
    msg = joint_msg(5, 6, 'j', ['a', 'b', 'c', 'd', 'e', 'f'], [], [1.0], SPECIAL)

    d = cdr.decode_joint_state(serialize_message(msg))
    assert math.isnan(d.effort[0]) and math.isnan(d.effort[4]) and math.isnan(d.effort[5])
    assert d.effort[1] == math.inf and d.effort[2] == -math.inf
    assert d.effort[3] == 0.0 and math.copysign(1.0, d.effort[3]) == -1.0
    assert bits(d.effort) == bits(SPECIAL)

    back = deserialize_message(cdr.encode_joint_state(5_000_000_006, 'j', msg.name, (), (1.0,),
                                                      SPECIAL), JointState)
    assert math.isnan(back.effort[0]) and math.isinf(back.effort[1])
    assert math.copysign(1.0, back.effort[5]) == -1.0
    assert bits(back.effort) == bits(SPECIAL)
    assert list(back.name) == msg.name and list(back.velocity) == [1.0]


# --- big endian ------------------------------------------------------------------------------


def test_big_endian_vector3_stamped_literal():
    """A hand-written big-endian Vector3Stamped (frame 'ab') decodes to its values."""
    data = (b'\x00\x00\x00\x00'                      # encapsulation CDR_BE, options
            + b'\x00\x00\x00\x01' + b'\x00\x00\x00\x02'  # sec 1, nanosec 2
            + b'\x00\x00\x00\x03' + b'ab\x00'        # string length 3 incl. NUL, 'ab'
            + b'\x00'                                # pad body offset 15 -> 16
            + struct.pack('>3d', 1.5, -2.0, 3.25))
    assert data == vector3_stamped_be(1, 2, 'ab', (1.5, -2.0, 3.25))
    assert cdr.decode_vector3_stamped(data) == (1_000_000_002, 'ab', (1.5, -2.0, 3.25))


@SETTINGS
@given(secs, nsecs, texts, st.tuples(finite, finite, finite))
def test_big_endian_vector3_stamped(sec, nsec, frame, xyz):
    """Big-endian bytes decode to the same values as rclpy's little-endian ones."""
    d = cdr.decode_vector3_stamped(vector3_stamped_be(sec, nsec, frame, xyz))
    assert (d.stamp_ns, d.frame_id) == (ns(sec, nsec), frame)
    assert bits(d.vector) == bits(xyz)
    le = cdr.decode_vector3_stamped(serialize_message(vector_msg(sec, nsec, frame, xyz)))
    assert bits(le.vector) == bits(d.vector) and le[:2] == d[:2]


# --- bad input -------------------------------------------------------------------------------

IMU_ARGS = (7, 8, 'imu_link', [float(i) for i in range(37)])
JOINT_ARGS = (7, 8, 'base', ['left_tilt', 'r', 'wheel_joint'], [0.1, 0.2, 0.3], [1.0], [2.0, 3.0])
VECTOR_ARGS = (7, 8, 'frame', (1.0, 2.0, 3.0))
IMU_FULL = serialize_message(imu_msg(*IMU_ARGS))
JOINT_FULL = serialize_message(joint_msg(*JOINT_ARGS))
VECTOR_FULL = serialize_message(vector_msg(*VECTOR_ARGS))
DECODERS = [(cdr.decode_imu, IMU_FULL), (cdr.decode_joint_state, JOINT_FULL),
            (cdr.decode_vector3_stamped, VECTOR_FULL)]
DECODER_IDS = ['imu', 'joint_state', 'vector3_stamped']
# Our encodings end at the last value's last byte (no trailing padding): the content length.
CONTENT_LEN = {
    'imu': len(imu_encode(*IMU_ARGS)),
    'joint_state': len(cdr.encode_joint_state(ns(7, 8), *JOINT_ARGS[2:])),
    'vector3_stamped': len(cdr.encode_vector3_stamped(ns(7, 8), 'frame', 1.0, 2.0, 3.0)),
}


def decodes_or_cdr_error(decode, data):
    """``decode(data)``, or None when it raised CdrError (any other exception propagates)."""
    try:
        return decode(data)
    except cdr.CdrError:
        return None


@pytest.mark.parametrize('kind', DECODER_IDS)
def test_every_truncation_is_cdr_error_or_correct(kind):
    """Each prefix shorter than the message raises CdrError, or (padding cut) decodes correctly.

    A prefix that lacks any byte of the last value must fail, whatever the trailing padding.
    """
    decode, full = DECODERS[DECODER_IDS.index(kind)]
    expected = decode(full)
    content = CONTENT_LEN[kind]
    assert content <= len(full)
    for n in range(len(full)):
        got = decodes_or_cdr_error(decode, full[:n])
        assert got is None or got == expected, f'prefix of {n} of {len(full)} bytes: {got}'
        if n < content:
            assert got is None, f'prefix of {n} bytes decoded, content is {content}: {got}'


@pytest.mark.parametrize('decode, full', DECODERS, ids=DECODER_IDS)
@pytest.mark.parametrize('encapsulation', [b'\x00\x07', b'\x00\x02', b'\x00\x03', b'\x00\x06',
                                           b'\x01\x01', b'\xff\xff'])
def test_unknown_encapsulation_is_cdr_error(decode, full, encapsulation):
    """Encapsulations other than plain CDR BE/LE (00 00, 00 01) are refused."""
    with pytest.raises(cdr.CdrError):
        decode(encapsulation + full[2:])


@pytest.mark.parametrize('decode', [d for d, _ in DECODERS], ids=DECODER_IDS)
@pytest.mark.parametrize('data', [b'', b'\x00', b'\x00\x01', b'\x00\x01\x00\x00',
                                  b'\x00\x01\x00\x00' + bytes(11)])
def test_empty_and_tiny_input_is_cdr_error(decode, data):
    """Empty bytes, a bare header and anything shorter than a stamp plus string length fail."""
    with pytest.raises(cdr.CdrError):
        decode(data)


def le(fmt, *values):
    return struct.pack('<' + fmt, *values)


STAMP = le('iI', 1, 2)
ABSURD = [0xFFFFFFFF, 0x80000000, 0x10000000, 1000]


@pytest.mark.parametrize('count', ABSURD)
@pytest.mark.parametrize('decode', [d for d, _ in DECODERS], ids=DECODER_IDS)
def test_absurd_frame_string_length_is_cdr_error(decode, count):
    """A frame_id length beyond the buffer is refused."""
    with pytest.raises(cdr.CdrError):
        decode(cdr.LE_HEADER + STAMP + le('I', count) + b'abc\x00' + bytes(64))


@pytest.mark.parametrize('decode', [d for d, _ in DECODERS], ids=DECODER_IDS)
def test_zero_string_length_is_cdr_error(decode):
    """A string length of 0 (no room for the NUL every CDR string has) is refused."""
    with pytest.raises(cdr.CdrError):
        decode(cdr.LE_HEADER + STAMP + le('I', 0) + bytes(400))


@pytest.mark.parametrize('count', ABSURD)
def test_absurd_name_count_is_cdr_error(count):
    """A JointState claiming more names than the bytes hold is refused."""
    data = cdr.LE_HEADER + STAMP + le('I', 2) + b'b\x00' + bytes(2) + le('I', count)
    with pytest.raises(cdr.CdrError):
        cdr.decode_joint_state(data + le('I', 2) + b'a\x00' + bytes(2) + le('III', 0, 0, 0))


@pytest.mark.parametrize('count', ABSURD)
@pytest.mark.parametrize('which', [0, 1, 2])
def test_absurd_double_count_is_cdr_error(count, which):
    """A JointState position/velocity/effort count beyond the bytes is refused."""
    counts = [0, 0, 0]
    counts[which] = count
    data = cdr.LE_HEADER + STAMP + le('I', 2) + b'b\x00' + bytes(2) + le('I', 0)
    for c in counts:
        data += le('I', c)
        if c:
            data += bytes(4) + le('2d', 1.0, 2.0)  # align to 8, then two doubles, not `count`
    with pytest.raises(cdr.CdrError):
        cdr.decode_joint_state(data)


def test_invalid_utf8_frame_is_cdr_error():
    """A frame_id that is not UTF-8 is refused as CdrError, not UnicodeDecodeError."""
    data = cdr.LE_HEADER + STAMP + le('I', 3) + b'\xff\xfe\x00' + bytes(1) + le('3d', 1, 2, 3)
    with pytest.raises(cdr.CdrError):
        cdr.decode_vector3_stamped(data)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(range(3)), st.data())
def test_corrupted_bytes_raise_only_cdr_error(which, data):
    """Random byte overwrites and cuts of valid messages either decode or raise CdrError."""
    decode, full = DECODERS[which]
    buf = bytearray(full)
    for _ in range(data.draw(st.integers(1, 8))):
        buf[data.draw(st.integers(0, len(buf) - 1))] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(0, len(buf)))
    decodes_or_cdr_error(decode, bytes(buf[:cut]))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(range(3)), st.binary(max_size=200), st.sampled_from([b'\x00\x00',
                                                                              b'\x00\x01']))
def test_random_bytes_raise_only_cdr_error(which, body, encapsulation):
    """Arbitrary bytes behind a valid encapsulation header either decode or raise CdrError."""
    decodes_or_cdr_error(DECODERS[which][0], encapsulation + b'\x00\x00' + body)


def odometry_msg(sec, nsec, frame, child, v):
    """An Odometry from 85 doubles in message order (position, orientation x y z w, pose
    covariance, linear, angular, twist covariance)."""
    from nav_msgs.msg import Odometry
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
    m.header.frame_id, m.child_frame_id = frame, child
    p, q = m.pose.pose.position, m.pose.pose.orientation
    p.x, p.y, p.z = v[0:3]
    q.x, q.y, q.z, q.w = v[3:7]
    m.pose.covariance = list(v[7:43])
    t = m.twist.twist
    t.linear.x, t.linear.y, t.linear.z = v[43:46]
    t.angular.x, t.angular.y, t.angular.z = v[46:49]
    m.twist.covariance = list(v[49:85])
    return m


@SETTINGS
@given(secs, nsecs, texts, texts, st.lists(finite, min_size=85, max_size=85))
def test_odometry_round_trips_with_rclpy(sec, nsec, frame, child, v):
    """decode_odometry reads rclpy's bytes; rclpy reads encode_odometry's, in no more bytes."""
    from nav_msgs.msg import Odometry
    msg = odometry_msg(sec, nsec, frame, child, v)
    d = cdr.decode_odometry(serialize_message(msg))
    assert (d.stamp_ns, d.frame_id, d.child_frame_id) == (ns(sec, nsec), frame, child)
    flat = d.position + d.orientation + d.pose_covariance + d.linear + d.angular + \
        d.twist_covariance
    assert bits(flat) == bits(v)
    data = cdr.encode_odometry(*d)
    assert deserialize_message(data, Odometry) == msg
    assert len(data) <= len(serialize_message(msg))
    with pytest.raises(cdr.CdrError):
        cdr.decode_odometry(data[:len(data) - 8])


def test_taking_decodes_for_the_callback_and_counts_what_does_not_decode():
    """cdr.taking: good bytes reach the callback decoded; bad ones only bump the counter."""
    got, counts = [], {'bad': 0}
    take = cdr.taking(cdr.decode_vector3_stamped, got.append, counts, 'bad')
    take(cdr.encode_vector3_stamped(7, 'base_link', 1.0, 2.0, 3.0))
    take(b'\x00\x07' + bytes(40))
    take(b'')
    assert got == [cdr.Vector3StampedData(7, 'base_link', (1.0, 2.0, 3.0))]
    assert counts == {'bad': 2}
    cdr.taking(cdr.decode_imu, got.append)(b'junk')  # no counter: dropped silently
    assert len(got) == 1
