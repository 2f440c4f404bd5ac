"""A recorded run on the sample grid of its IMU: what ``bicopter identify`` fits.

The IMU's samples (``imu/data_raw``: gyro and accelerometer, imu_link) define the grid: sample k
at time t_k ends period k, which starts at t_{k−1}. A command (``actuators/command`` from the
mixer, or ``board/actuators``, a real board's outputs through ``serial_bridge``) acts ``delay``
seconds after its stamp; period k runs under the last command acting at or before its start. In
lockstep the mixer stamps a command with the IMU sample it was computed from and the plant applies
it from that sample on: ``delay`` = 0, the default. A real-time graph adds its latency (a few
ms, rounded up to the plant's next period); a board's polled outputs are stamped when they
arrive, after they acted (a negative delay). The attitude at t_k is the vehicle's own estimate
(``attitude``, or ``board/attitude``), interpolated by stamp; it only starts the segments of the
replay. The ground truth
(``sim/state``) of a simulated run is read for the report, never for the fit.

Bad input is answered in one line (:class:`~bicopter_bags.errors.BagError`): a missing topic,
too few samples, a command without the four channels.
"""

from dataclasses import dataclass
import math

import numpy as np

from bicopter_bags.errors import BagError
from bicopter_common import cdr

#: Channel order of ``command`` (µs), as the plant takes them.
CHANNELS = ('motor_left', 'motor_right', 'servo_left', 'servo_right')
IMU_TOPIC = '/imu/data_raw'
COMMAND_TOPICS = ('/actuators/command', '/board/actuators')
ATTITUDE_TOPICS = ('/attitude', '/board/attitude')
TRUTH_TOPIC = '/sim/state'
MIN_SAMPLES = 200
REST_MARGIN_US = 1.0  # a motor pulse within this of the lowest recorded one counts as stopped


@dataclass
class Recording:
    """One run on its IMU grid. Times in s from the first IMU sample's stamp ``t0`` (s).

    t (N,): sample times; intervals (N,): length of the period ending at each sample (s);
    command (N, 4): the pulses applied during it (µs, :data:`CHANNELS`); gyro, accel (N, 3):
    the readings at its end (imu_link, rad/s and m/s²); attitude (N, 3): the estimate's roll,
    pitch, yaw (rad, base_link → world), or None; truth (N, 3): the simulator's, or None.
    """

    path: str
    t0: float
    t: np.ndarray
    intervals: np.ndarray
    command: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    attitude: np.ndarray = None
    truth: np.ndarray = None
    command_topic: str = ''
    attitude_topic: str = ''

    def __len__(self):
        return len(self.t)

    @property
    def period(self):
        """The median sample interval (s)."""
        return float(np.median(self.intervals))

    def rest(self, skip=0.2):
        """Indices of the samples before the motors first move, without the first ``skip`` s
        (the chip's filters start): the vehicle stands still there, motors stopped."""
        motors = self.command[:, :2]
        stopped = np.all(motors <= motors.min() + REST_MARGIN_US, axis=1)
        moving = np.flatnonzero(~stopped)
        end = moving[0] if len(moving) else len(self.t)
        idx = np.arange(end)
        return idx[self.t[idx] >= self.t[0] + skip]

    def armed(self):
        """Index of the first sample whose period ran the motors above stop, or None."""
        motors = self.command[:, :2]
        moving = np.flatnonzero(np.any(motors > motors.min() + REST_MARGIN_US, axis=1))
        return int(moving[0]) if len(moving) else None


def _decoded(reader, topic, decode):
    from bicopter_bags.reader import iter_messages
    out = []
    for conn, bag_ns, raw in iter_messages(reader, {topic}):
        try:
            out.append((decode(raw), bag_ns))
        except cdr.CdrError as exc:
            raise BagError(f'{reader.path}: {topic}: a message does not decode ({exc})') from None
    return out


def _first_present(have, names, what, path):
    for name in names:
        if name in have:
            return name
    raise BagError(f'{path}: no {what} topic ({" or ".join(names)}) in the bag; topics: '
                   f'{", ".join(sorted(have)) or "none"}')


def _stamp_s(stamp_ns, bag_ns):
    return (stamp_ns if stamp_ns > 0 else bag_ns) * 1e-9


def _unique(t, rows):
    """Sorted by time, the last of repeated stamps kept (lockstep re-sends a step)."""
    t = np.asarray(t, dtype=float)
    rows = np.asarray(rows, dtype=float)
    order = np.argsort(t, kind='stable')
    t, rows = t[order], rows[order]
    keep = np.append(t[1:] != t[:-1], True)
    return t[keep], rows[keep]


def load(path, delay=0.0, command_topic=None, attitude_topic=None):
    """The :class:`Recording` of the bag at ``path``.

    ``delay``: seconds from a command's stamp to when it acts (default 0: the lockstep
    graph's order, module docstring); ``command_topic`` / ``attitude_topic``: which
    topics to take (default: the first of :data:`COMMAND_TOPICS` / :data:`ATTITUDE_TOPICS` in
    the bag). Raises :class:`BagError` with one line for anything unusable.
    """
    from bicopter_bags.reader import open_bag
    with open_bag(path) as reader:
        have = {c.topic for c in reader.connections}
        if IMU_TOPIC not in have:
            raise BagError(f'{path}: no {IMU_TOPIC} in the bag (the IMU is what is fitted); '
                           f'topics: {", ".join(sorted(have)) or "none"}')
        ctopic = command_topic or _first_present(have, COMMAND_TOPICS, 'actuator command', path)
        atopic = attitude_topic or _first_present(have, ATTITUDE_TOPICS, 'attitude', path)
        for topic in (ctopic, atopic):
            if topic not in have:
                raise BagError(f'{path}: no topic {topic} in the bag')
        imu = _decoded(reader, IMU_TOPIC, cdr.decode_imu)
        cmds = _decoded(reader, ctopic, cdr.decode_joint_state)
        att = _decoded(reader, atopic, cdr.decode_vector3_stamped)
        truth = _decoded(reader, TRUTH_TOPIC, cdr.decode_odometry) if TRUTH_TOPIC in have \
            else []
    if len(imu) < MIN_SAMPLES:
        raise BagError(f'{path}: {IMU_TOPIC} has {len(imu)} messages; identification needs at '
                       f'least {MIN_SAMPLES}')
    t, rows = _unique([_stamp_s(m.stamp_ns, b) for m, b in imu],
                      [m.angular_velocity + m.linear_acceleration for m, b in imu])
    if not np.all(np.isfinite(rows)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(rows), axis=1)))
        raise BagError(f'{path}: {bad} {IMU_TOPIC} messages hold NaN or inf')
    intervals = np.diff(t, prepend=t[0] - (t[1] - t[0]))
    command = _commands(path, ctopic, cmds, t - intervals, float(delay))
    attitude = _angles(path, atopic, [(_stamp_s(m.stamp_ns, b), m.vector) for m, b in att], t)
    truth_rpy = None
    if truth:
        from bicopter_common.rotations import quat_to_rpy
        truth_rpy = _angles(path, TRUTH_TOPIC, [
            (_stamp_s(m.stamp_ns, b), quat_to_rpy(m.orientation[3], *m.orientation[:3]))
            for m, b in truth], t)
    t0 = float(t[0])
    return Recording(str(path), t0, t - t0, intervals, command, rows[:, :3], rows[:, 3:],
                     attitude, truth_rpy, ctopic, atopic)


def _commands(path, topic, msgs, starts, delay):
    """(N, 4) µs: the command of each period (starting at ``starts``, s): the last one whose
    stamp + ``delay`` is at or before the start; the plant's start pulses before any."""
    if not msgs:
        raise BagError(f'{path}: {topic} has no messages')
    stamps, rows = [], []
    held = [math.nan] * 4
    for m, bag_ns in msgs:
        for name, value in zip(m.name, m.effort):
            if name in CHANNELS:
                held[CHANNELS.index(name)] = float(value)
        stamps.append(_stamp_s(m.stamp_ns, bag_ns))
        rows.append(list(held))
    ts, rows = _unique(stamps, rows)
    if np.isnan(rows[-1]).any():
        missing = [c for c, v in zip(CHANNELS, rows[-1]) if math.isnan(v)]
        raise BagError(f'{path}: {topic} never carries {", ".join(missing)} (it needs '
                       f'{", ".join(CHANNELS)} by name)')
    i = np.searchsorted(ts + delay, starts + 1e-9, side='right') - 1
    out = np.empty((len(starts), 4))
    before = i < 0
    out[before] = (1000.0, 1000.0, 1500.0, 1500.0)  # the plant's pulses before any command
    out[~before] = rows[i[~before]]
    bad = ~np.all(np.isfinite(out), axis=1)
    if bad.any():  # a channel not yet named: the plant's start pulse, as it holds
        out[bad] = np.where(np.isfinite(out[bad]), out[bad], (1000.0, 1000.0, 1500.0, 1500.0))
    return out


def _angles(path, topic, stamped, t):
    """(N, 3) angles (rad) at the grid ``t`` from ``(stamp s, (roll, pitch, yaw))`` by linear
    interpolation (yaw unwrapped); held at the ends."""
    if not stamped:
        raise BagError(f'{path}: {topic} has no messages')
    ts, v = _unique([s for s, _ in stamped], [tuple(a) for _, a in stamped])
    v = v.copy()
    v[:, 2] = np.unwrap(v[:, 2])
    out = np.column_stack([np.interp(t, ts, v[:, j]) for j in range(3)])
    out[:, 2] = (out[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return out
