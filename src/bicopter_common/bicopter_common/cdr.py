"""CDR bytes of the loop's hot messages (``sensor_msgs/Imu``, ``sensor_msgs/JointState``,
``geometry_msgs/Vector3Stamped``, ``nav_msgs/Odometry``) without rclpy message objects.

Why: rclpy turns every received message into Python objects (an ``Imu`` is eight objects and
three numpy arrays) and every published one back; at the loop's ~2 100 messages per second that
conversion costs more CPU than the control itself. Measured on this 2-core machine: relaying
1 428 ``Imu`` messages per second took 16.4 % of a core as messages, 9.5 % as bytes
(``raw=True`` subscription, ``publish(bytes)``); decoding an ``Imu`` here takes ~1 µs against
~19 µs for ``rclpy.serialization.deserialize_message``. The bytes are the standard
serialization (XCDR1 plain CDR, the 4-byte encapsulation header first), the very bytes ``rmw``
would send, so every other subscriber — ``ros2 topic echo``, the recorder, Foxglove — sees an
ordinary message. The codec is checked against ``rclpy.serialization`` in
``bicopter_common/test/test_cdr.py``.

Layout rules used (OMG CDR 1.0 as Fast CDR writes it): primitives aligned to their size, counted
from the byte after the encapsulation header; strings are a uint32 length including the
terminating NUL, then the bytes; sequences are a uint32 count, then the elements (aligned to the
element size only when there is at least one). Both byte orders are read (encapsulation
``00 00`` big endian, ``00 01`` little endian); we write little endian.

Functions raise :class:`CdrError` (a ``ValueError``) for bytes that are not such a message, so a
node can count and drop them.
"""

from functools import lru_cache
import struct
from typing import NamedTuple, Tuple

LE_HEADER = b'\x00\x01\x00\x00'
_ORDER = {b'\x00\x00': '>', b'\x00\x01': '<'}
_HEAD = 4  # encapsulation header bytes

#: ``Imu`` field values for what a sensor does not provide (REP-145)
IDENTITY_XYZW = (0.0, 0.0, 0.0, 1.0)  # the orientation of an empty Imu, (x, y, z, w)
ORIENTATION_NOT_PROVIDED = (-1.0,) + (0.0,) * 8  # orientation_covariance[0] = -1
UNKNOWN_COVARIANCE = (0.0,) * 9


def diagonal_covariance(variance):
    """Row-major 3×3 covariance with ``variance`` on the diagonal (9 values)."""
    return (variance, 0.0, 0.0, 0.0, variance, 0.0, 0.0, 0.0, variance)


class CdrError(ValueError):
    """Bytes that do not decode as the expected message."""


class ImuData(NamedTuple):
    """A decoded ``sensor_msgs/Imu``: stamp (ns), frame, then the message's 37 doubles grouped.

    ``orientation`` is (x, y, z, w) in message order; covariances are 9-tuples, row major.
    """

    stamp_ns: int
    frame_id: str
    orientation: Tuple[float, float, float, float]
    orientation_covariance: Tuple[float, ...]
    angular_velocity: Tuple[float, float, float]
    angular_velocity_covariance: Tuple[float, ...]
    linear_acceleration: Tuple[float, float, float]
    linear_acceleration_covariance: Tuple[float, ...]


class JointStateData(NamedTuple):
    """A decoded ``sensor_msgs/JointState``: stamp (ns), frame, names and the three sequences."""

    stamp_ns: int
    frame_id: str
    name: Tuple[str, ...]
    position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    effort: Tuple[float, ...]


class OdometryData(NamedTuple):
    """A decoded ``nav_msgs/Odometry``: position, orientation (x, y, z, w), twist linear and
    angular, covariances as 36-tuples (row major)."""

    stamp_ns: int
    frame_id: str
    child_frame_id: str
    position: Tuple[float, float, float]
    orientation: Tuple[float, float, float, float]
    pose_covariance: Tuple[float, ...]
    linear: Tuple[float, float, float]
    angular: Tuple[float, float, float]
    twist_covariance: Tuple[float, ...]


class Vector3StampedData(NamedTuple):
    """A decoded ``geometry_msgs/Vector3Stamped``."""

    stamp_ns: int
    frame_id: str
    vector: Tuple[float, float, float]


def taking(decode, callback, counts=None, key='undecodable'):
    """A callback for a ``raw=True`` subscription: ``callback(decode(raw))``; bytes that do not
    decode add one to ``counts[key]`` (when ``counts`` is given) and are dropped."""
    def take(raw):
        try:
            msg = decode(raw)
        except CdrError:
            if counts is not None:
                counts[key] += 1
            return
        callback(msg)
    return take


def _pad(offset, size):
    return -offset % size


def _order(buf):
    if len(buf) < _HEAD + 12:
        raise CdrError(f'{len(buf)} bytes: too short for a stamped message')
    order = _ORDER.get(bytes(buf[0:2]))
    if order is None:
        raise CdrError(f'encapsulation {bytes(buf[0:2]).hex()} is not plain CDR')
    return order


class _Reader:
    """Sequential reads with CDR alignment; offsets count from the end of the header."""

    __slots__ = ('buf', 'order', 'pos')

    def __init__(self, buf):
        self.buf = buf
        self.order = _order(buf)
        self.pos = 0

    def take(self, fmt, size, align):
        self.pos += _pad(self.pos, align)
        try:
            out = struct.unpack_from(self.order + fmt, self.buf, _HEAD + self.pos)
        except struct.error:
            raise CdrError('message truncated') from None
        self.pos += size
        return out

    def string(self):
        (n,) = self.take('I', 4, 4)
        start = _HEAD + self.pos
        if n == 0 or start + n > len(self.buf):
            raise CdrError('bad string length')
        self.pos += n
        try:
            return bytes(self.buf[start:start + n - 1]).decode('utf-8')
        except UnicodeDecodeError:
            raise CdrError('string is not UTF-8') from None

    def stamp_ns(self):
        sec, nsec = self.take('iI', 8, 4)
        return sec * 1_000_000_000 + nsec

    def doubles(self):
        (n,) = self.take('I', 4, 4)
        if n > (len(self.buf) - _HEAD - self.pos) // 8:
            raise CdrError('bad sequence length')
        return self.take(f'{n}d', 8 * n, 8) if n else ()


def _stamp_fields(stamp_ns):
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return sec, nsec


def _string(text):
    raw = text.encode('utf-8') + b'\x00'
    return struct.pack('<I', len(raw)) + raw


def decode_imu(buf):
    """:class:`ImuData` of the CDR bytes of a ``sensor_msgs/Imu``."""
    r = _Reader(buf)
    stamp = r.stamp_ns()
    frame = r.string()
    v = r.take('37d', 37 * 8, 8)
    return ImuData(stamp, frame, v[0:4], v[4:13], v[13:16], v[16:25], v[25:28], v[28:37])


@lru_cache(maxsize=32)
def _imu_struct(frame_id):
    """Packer of an ``Imu`` with this frame: header, then stamp, frame string, padding, 37 d."""
    name = _string(frame_id)
    pad = _pad(8 + len(name), 8)
    return struct.Struct(f'<4siI{len(name)}s{pad}x37d'), name


def encode_imu(stamp_ns, frame_id, orientation, orientation_covariance, angular_velocity,
               angular_velocity_covariance, linear_acceleration, linear_acceleration_covariance):
    """CDR bytes of a ``sensor_msgs/Imu``; ``orientation`` is (x, y, z, w), covariances 9 values."""
    packer, name = _imu_struct(frame_id)
    return packer.pack(LE_HEADER, *_stamp_fields(stamp_ns), name, *orientation,
                       *orientation_covariance, *angular_velocity, *angular_velocity_covariance,
                       *linear_acceleration, *linear_acceleration_covariance)


def decode_joint_state(buf):
    """:class:`JointStateData` of the CDR bytes of a ``sensor_msgs/JointState``."""
    r = _Reader(buf)
    stamp = r.stamp_ns()
    frame = r.string()
    (n,) = r.take('I', 4, 4)
    if n > len(buf):
        raise CdrError('bad name count')
    names = tuple(r.string() for _ in range(n))
    return JointStateData(stamp, frame, names, r.doubles(), r.doubles(), r.doubles())


def encode_joint_state(stamp_ns, frame_id, name, position=(), velocity=(), effort=()):
    """CDR bytes of a ``sensor_msgs/JointState``."""
    out = bytearray(LE_HEADER)

    def align(size):
        out.extend(b'\x00' * _pad(len(out) - _HEAD, size))

    out += struct.pack('<iI', *_stamp_fields(stamp_ns)) + _string(frame_id)
    align(4)
    out += struct.pack('<I', len(name))
    for text in name:
        align(4)
        out += _string(text)
    for values in (position, velocity, effort):
        align(4)
        out += struct.pack('<I', len(values))
        if values:
            align(8)
            out += struct.pack(f'<{len(values)}d', *values)
    return bytes(out)


def decode_vector3_stamped(buf):
    """:class:`Vector3StampedData` of the CDR bytes of a ``geometry_msgs/Vector3Stamped``."""
    r = _Reader(buf)
    stamp = r.stamp_ns()
    frame = r.string()
    return Vector3StampedData(stamp, frame, r.take('3d', 24, 8))


@lru_cache(maxsize=32)
def _vector3_struct(frame_id):
    name = _string(frame_id)
    pad = _pad(8 + len(name), 8)
    return struct.Struct(f'<4siI{len(name)}s{pad}x3d'), name


def encode_vector3_stamped(stamp_ns, frame_id, x, y, z):
    """CDR bytes of a ``geometry_msgs/Vector3Stamped``."""
    packer, name = _vector3_struct(frame_id)
    return packer.pack(LE_HEADER, *_stamp_fields(stamp_ns), name, x, y, z)


def decode_odometry(buf):
    """:class:`OdometryData` of the CDR bytes of a ``nav_msgs/Odometry``."""
    r = _Reader(buf)
    stamp = r.stamp_ns()
    frame = r.string()
    child = r.string()
    v = r.take('85d', 85 * 8, 8)
    return OdometryData(stamp, frame, child, v[0:3], v[3:7], v[7:43], v[43:46], v[46:49],
                        v[49:85])


@lru_cache(maxsize=32)
def _odometry_struct(frame_id, child_frame_id):
    frame, child = _string(frame_id), _string(child_frame_id)
    pad1 = _pad(8 + len(frame), 4)
    pad2 = _pad(8 + len(frame) + pad1 + len(child), 8)
    return struct.Struct(f'<4siI{len(frame)}s{pad1}x{len(child)}s{pad2}x85d'), frame, child


def encode_odometry(stamp_ns, frame_id, child_frame_id, position, orientation, pose_covariance,
                    linear, angular, twist_covariance):
    """CDR bytes of a ``nav_msgs/Odometry``; ``orientation`` is (x, y, z, w)."""
    packer, frame, child = _odometry_struct(frame_id, child_frame_id)
    return packer.pack(LE_HEADER, *_stamp_fields(stamp_ns), frame, child, *position,
                       *orientation, *pose_covariance, *linear, *angular, *twist_covariance)
