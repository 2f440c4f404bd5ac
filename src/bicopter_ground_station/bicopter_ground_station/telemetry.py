"""What the page plots, taken from the graph's messages: ROS-free core of the ground station.

The shell drops each topic's newest serialized sample into a :class:`TopicBuffer` (latest sample,
and publisher sequence numbers for the rate) once per display frame; everything else happens on
the HTTP side, per browser client, at the display rate the client asked for. A client thread
calls :meth:`Telemetry.frame` once per display frame: it takes the latest sample of every topic
that has a new one since the client's previous frame, decodes it and turns it into plot points.
With no client connected nothing here runs.

Plot points are lists ``[t, v1, v2, …]``: ``t`` is the sample's ``header.stamp`` in seconds (sim
time in lockstep, wall time in real time), values are in the units humans read (degrees, deg/s,
m/s², PWM µs), for the plots.
"""

from collections import deque
import math
import threading
import time

from bicopter_common.conventions import AIRCRAFT_SIGNS
from bicopter_common.rotations import quat_to_rpy
from bicopter_common.stamps import to_sec

SIGNS = ('rep103', 'aircraft')
"""Sign conventions a page may ask for: REP-103 (FLU, as on the topics) or the paper's aircraft
signs (pitch nose up, yaw nose right positive), mapped by :mod:`bicopter_common.conventions`."""
ANGLE_KEYS = ('attitude', 'setpoint', 'truth', 'board')
"""Series holding ``[t, roll°, pitch°, yaw°]``, the ones the sign convention applies to."""

RATE_WINDOW_S = 2.0
"""Receive times older than this do not count toward a topic's rate (s)."""


class TopicBuffer:
    """Latest serialized sample of one topic, and how fast the topic is published.

    The shell takes the newest sample from a depth-1 subscription once per display frame (DDS
    drops the ones in between, so the GUI's work follows the display rate, not the graph's rate)
    and calls :meth:`put` with the publisher's sequence number: the rate is the growth of that
    number over time, so it counts the messages the GUI never looked at. Without a sequence
    number, each ``put`` counts as one message. ``latest`` is replaced as a whole tuple, so a
    reader never sees a torn sample.
    """

    def __init__(self, topic, msg_type, history=256):
        self.topic = topic
        self.msg_type = msg_type
        self.latest = None  # (count, receive monotonic time, serialized bytes)
        self.count = 0
        self._marks = deque(maxlen=history)  # (monotonic time, sequence number)

    def put(self, data, now=None, sequence=None):
        """Store ``data`` (serialized message) taken at monotonic time ``now``.

        ``sequence``: the publisher's sequence number of this sample (None: count puts).
        """
        now = time.monotonic() if now is None else now
        self.count += 1
        self.latest = (self.count, now, data)
        seq = self.count if sequence is None else sequence
        if self._marks and seq < self._marks[-1][1]:
            self._marks.clear()  # the publisher restarted
        self._marks.append((now, seq))

    def rate(self, now=None):
        """Publish rate in Hz over the last :data:`RATE_WINDOW_S` (0 when silent)."""
        now = time.monotonic() if now is None else now
        marks = [m for m in list(self._marks) if now - m[0] <= RATE_WINDOW_S]
        if len(marks) < 2:
            return 0.0
        span = max(marks[-1][0] - marks[0][0], now - marks[-1][0])
        return (marks[-1][1] - marks[0][1]) / span if span > 0 else 0.0


def stamp_sec(header):
    """``header.stamp`` in seconds."""
    return to_sec(header.stamp)


def _deg(*values):
    return [round(math.degrees(v), 4) for v in values]


def _round(*values, digits=4):
    return [round(float(v), digits) for v in values]


def vector3_points(msg):
    """``Vector3Stamped`` in rad → ``[t, x°, y°, z°]``."""
    v = msg.vector
    return [stamp_sec(msg.header), *_deg(v.x, v.y, v.z)]


def odometry_points(msg):
    """Ground truth ``Odometry`` → ``[t, roll°, pitch°, yaw°]`` of its orientation."""
    q = msg.pose.pose.orientation
    return [stamp_sec(msg.header), *_deg(*quat_to_rpy(q.w, q.x, q.y, q.z))]


def gyro_points(msg):
    """``Imu`` → ``[t, ωx, ωy, ωz]`` in deg/s."""
    w = msg.angular_velocity
    return [stamp_sec(msg.header), *_deg(w.x, w.y, w.z)]


def accel_points(msg):
    """``Imu`` → ``[t, ax, ay, az]`` in m/s²."""
    a = msg.linear_acceleration
    return [stamp_sec(msg.header), *_round(a.x, a.y, a.z)]


def joint_efforts(msg, names):
    """``[t, effort of each name…]`` of a ``JointState`` (None for a name it lacks)."""
    index = {n: i for i, n in enumerate(msg.name)}
    out = [stamp_sec(msg.header)]
    for name in names:
        i = index.get(name)
        out.append(round(float(msg.effort[i]), 2) if i is not None and i < len(msg.effort)
                   else None)
    return out


MOTORS = ('motor_left', 'motor_right')
SERVOS = ('servo_left', 'servo_right')


def control_points(msg):
    """``control/<axis>`` ``JointState`` → ``[t, error°, output µs]``."""
    err = math.degrees(msg.position[0]) if len(msg.position) else None
    out = float(msg.effort[0]) if len(msg.effort) else None
    return [stamp_sec(msg.header), None if err is None else round(err, 4),
            None if out is None else round(out, 2)]


def battery_value(msg):
    """``BatteryState`` → ``{'voltage': V, 'current': A}`` (NaN fields left out)."""
    out = {}
    for key in ('voltage', 'current'):
        v = float(getattr(msg, key))
        if math.isfinite(v):
            out[key] = round(v, 3)
    return out


def float_value(msg):
    """``Float64`` → its value."""
    return round(float(msg.data), 3)


class Stream:
    """One thing the page shows: a topic, its message type name and how to turn a sample into
    what the page gets (``series`` → plot points under ``key``, ``value`` → latest value)."""

    def __init__(self, topic, type_name, key, convert, kind='series', reliable=False):
        self.topic = topic
        self.type_name = type_name
        self.key = key
        self.convert = convert
        self.kind = kind
        self.reliable = reliable


def default_streams():
    """The page's streams (relative topic names, types as ``pkg/msg/Type``), docs/interfaces.md."""
    s = [
        Stream('attitude', 'geometry_msgs/msg/Vector3Stamped', 'attitude', vector3_points),
        Stream('setpoint/attitude', 'geometry_msgs/msg/Vector3Stamped', 'setpoint',
               vector3_points, reliable=True),
        Stream('sim/state', 'nav_msgs/msg/Odometry', 'truth', odometry_points),
        Stream('board/attitude', 'geometry_msgs/msg/Vector3Stamped', 'board', vector3_points),
        Stream('imu/data_raw', 'sensor_msgs/msg/Imu', 'gyro', gyro_points),
        Stream('imu/data_raw', 'sensor_msgs/msg/Imu', 'accel', accel_points),
        Stream('actuators/command', 'sensor_msgs/msg/JointState', 'motors',
               lambda m: joint_efforts(m, MOTORS)),
        Stream('actuators/command', 'sensor_msgs/msg/JointState', 'servos',
               lambda m: joint_efforts(m, SERVOS)),
        Stream('board/actuators', 'sensor_msgs/msg/JointState', 'board_motors',
               lambda m: joint_efforts(m, MOTORS)),
        Stream('board/actuators', 'sensor_msgs/msg/JointState', 'board_servos',
               lambda m: joint_efforts(m, SERVOS)),
        Stream('setpoint/throttle', 'std_msgs/msg/Float64', 'throttle', float_value,
               kind='value', reliable=True),
        Stream('board/battery', 'sensor_msgs/msg/BatteryState', 'battery', battery_value,
               kind='value', reliable=True),
    ]
    for axis in ('roll', 'pitch', 'yaw'):
        s.append(Stream(f'control/{axis}', 'sensor_msgs/msg/JointState', f'control_{axis}',
                        control_points))
    return s


class Telemetry:
    """The topic buffers of the page's streams and per-client frame building.

    ``decode(type_name, data)`` turns serialized bytes into a message (the shell passes rclpy's
    deserializer); a sample that fails to decode or convert is counted in ``bad_samples`` and
    skipped, never raised to the client.
    """

    def __init__(self, streams, decode, types):
        self.streams = list(streams)
        self.decode = decode
        self.buffers = {}
        for st in self.streams:
            if st.topic not in self.buffers:
                self.buffers[st.topic] = TopicBuffer(st.topic, types[st.type_name])
        self.bad_samples = 0
        self._lock = threading.Lock()

    def frame(self, seen, now=None, signs='rep103'):
        """Plot points and values that are new since ``seen`` (``{topic: count}``, updated).

        Returns ``{'series': {key: points}, 'values': {key: value}, 'rates': {topic: Hz}}``; a
        topic with no new sample since the client's last frame contributes no points. With
        ``signs='aircraft'`` the attitude series are in the paper's aircraft signs.
        """
        now = time.monotonic() if now is None else now
        series, values = {}, {}
        decoded = {}
        for st in self.streams:
            buf = self.buffers[st.topic]
            latest = buf.latest
            if latest is None:
                continue
            count, _, data = latest
            if seen.get(st.topic) == count and st.topic not in decoded:
                continue
            if st.topic not in decoded:
                try:
                    decoded[st.topic] = self.decode(buf.msg_type, data)
                except Exception:  # a corrupt or mistyped sample must not end the stream
                    decoded[st.topic] = None
                    self._count_bad()
            msg = decoded[st.topic]
            if msg is None:
                continue
            try:
                out = st.convert(msg)
            except (AttributeError, IndexError, TypeError, ValueError):
                self._count_bad()
                continue
            (series if st.kind == 'series' else values)[st.key] = out
        for topic in decoded:
            seen[topic] = self.buffers[topic].latest[0]
        if signs == 'aircraft':
            for key in ANGLE_KEYS:
                if key in series:
                    t, *angles = series[key]
                    series[key] = [t, *(a * k for a, k in zip(angles, AIRCRAFT_SIGNS))]
        rates = {t: round(b.rate(now), 1) for t, b in self.buffers.items() if b.count}
        return {'series': series, 'values': values, 'rates': rates}

    def _count_bad(self):
        with self._lock:
            self.bad_samples += 1
