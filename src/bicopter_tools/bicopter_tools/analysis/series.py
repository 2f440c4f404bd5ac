"""A recorded run as numpy time series: estimate, ground truth, setpoint, PID terms, actuators.

Times are seconds from the first estimate sample, or from a given origin (header stamps; messages
whose stamp is zero use the bag's receive time). Angles are FLU radians (REP-103) as on the
topics; humans get degrees through :mod:`bicopter_common.conventions`.
"""

from dataclasses import dataclass, field

import numpy as np

from bicopter_bags.errors import BagError
from bicopter_bags.reader import check_topics, deserializer, iter_messages, open_bag
from bicopter_common.rotations import quat_to_rpy
from bicopter_common.stamps import to_sec

AXES = ('roll', 'pitch', 'yaw')
TOPICS = {
    'attitude': 'attitude',
    'truth': 'sim/state',
    'setpoint': 'setpoint/attitude',
    'actuators': 'actuators/command',
}


@dataclass
class Angles:
    """``t`` (s, shape (n,)) and ``rpy`` (rad, shape (n, 3): roll, pitch, yaw)."""

    t: np.ndarray
    rpy: np.ndarray

    def __len__(self):
        return len(self.t)


@dataclass
class Run:
    """What :func:`load_run` read. Missing topics are ``None`` (terms/actuators: empty)."""

    path: str
    t0: float
    estimate: Angles
    truth: Angles = None
    setpoint: Angles = None
    terms: dict = field(default_factory=dict)      # axis -> (t (n,), pid (n, 3))
    actuators: dict = field(default_factory=dict)  # name -> (t (n,), effort µs (n,))
    topics: list = field(default_factory=list)


def _absolute(name):
    return name if name.startswith('/') else '/' + name


def _stamp(msg, bag_ns):
    s = to_sec(msg.header.stamp)
    return s if s > 0 else bag_ns * 1e-9


def _dedup(t, values):
    """Sort by time; keep the last of repeated stamps (lockstep re-sends the same step)."""
    if len(t) == 0:
        return np.zeros(0), np.zeros((0,) + np.shape(values)[1:])
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    order = np.argsort(t, kind='stable')
    t, values = t[order], values[order]
    keep = np.append(t[1:] != t[:-1], True)
    return t[keep], values[keep]


def load_run(path, attitude_topic='attitude', truth_topic='sim/state',
             setpoint_topic='setpoint/attitude', actuators_topic='actuators/command',
             origin=None):
    """Read a run from the bag at ``path``; :class:`BagError` for an unusable bag or topic.

    The estimate topic must exist (the error lists the bag's topics); the others are optional.
    Times are seconds from ``origin`` (an absolute stamp in s; default: the first estimate
    sample). A lockstep run's sim time starts at 0, so ``origin=0`` gives sim time.
    """
    names = {'attitude': _absolute(attitude_topic), 'truth': _absolute(truth_topic),
             'setpoint': _absolute(setpoint_topic), 'actuators': _absolute(actuators_topic)}
    terms_topics = {f'/control/{a}/terms': a for a in AXES}
    with open_bag(path) as reader:
        check_topics(reader, [names['attitude']])
        topics = sorted({c.topic for c in reader.connections})
        wanted = set(names.values()) | set(terms_topics)
        decode = deserializer(reader)
        raw = {k: ([], []) for k in ('attitude', 'truth', 'setpoint')}
        terms = {a: ([], []) for a in AXES}
        actuators = {}
        for conn, bag_ns, data in iter_messages(reader, wanted & set(topics)):
            msg = decode(data, conn)
            topic = conn.topic
            if topic == names['attitude'] or topic == names['setpoint']:
                key = 'attitude' if topic == names['attitude'] else 'setpoint'
                raw[key][0].append(_stamp(msg, bag_ns))
                raw[key][1].append((msg.vector.x, msg.vector.y, msg.vector.z))
            elif topic == names['truth']:
                q = msg.pose.pose.orientation
                raw['truth'][0].append(_stamp(msg, bag_ns))
                raw['truth'][1].append(quat_to_rpy(q.w, q.x, q.y, q.z))
            elif topic in terms_topics:
                box = terms[terms_topics[topic]]
                box[0].append(_stamp(msg, bag_ns))
                box[1].append((msg.vector.x, msg.vector.y, msg.vector.z))
            elif topic == names['actuators']:
                t = _stamp(msg, bag_ns)
                for name, effort in zip(msg.name, msg.effort):
                    box = actuators.setdefault(name, ([], []))
                    box[0].append(t)
                    box[1].append(effort)
    if not raw['attitude'][0]:
        raise BagError(f'{path}: topic {names["attitude"]} has no messages')
    est_t, est = _dedup(*raw['attitude'])
    t0 = float(est_t[0]) if origin is None else float(origin)

    def angles(key):
        if not raw[key][0]:
            return None
        t, v = _dedup(*raw[key])
        return Angles(t - t0, v)

    run = Run(str(path), t0, Angles(est_t - t0, est), angles('truth'), angles('setpoint'),
              topics=topics)
    for axis, (t, v) in terms.items():
        if t:
            tt, vv = _dedup(t, v)
            run.terms[axis] = (tt - t0, vv)
    for name, (t, v) in actuators.items():
        tt, vv = _dedup(t, v)
        run.actuators[name] = (tt - t0, vv)
    return run
