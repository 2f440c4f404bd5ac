"""QoS profiles of the interface table (docs/interfaces.md), and every other profile the
packages use (:func:`keep_last`, :func:`like`): no module builds its own.

"sensor" is ``qos_profile_sensor_data`` on both ends; "reliable" is reliable, keep last 10. In the
lockstep profile every loop topic is reliable on both ends, because a lost message would stall the
step: :func:`loop_qos` picks between the two.
"""

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

SENSOR = qos_profile_sensor_data

RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# A reliable publisher re-sends a lost message only while it is still in its history: 1000
# (2.8 s of a loop topic) lets a subscriber that falls behind under load, such as the recorder,
# catch up without a gap (measured: with 100, a loaded recorder missed ~2 000 of 57 500 messages
# in 10 s; with 1000, none; benchmarks/bench_recorder.py --qos lockstep --publisher-depth).
LOCKSTEP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def loop_qos(lockstep):
    """QoS for a control-loop topic: sensor data in real time, reliable in lockstep."""
    return LOCKSTEP if lockstep else SENSOR


def keep_last(depth, reliable=False, transient=False):
    """Keep the last ``depth`` samples; best effort unless ``reliable``, volatile unless
    ``transient`` (transient local)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def like(profile, depth):
    """Keep the last ``depth`` samples with ``profile``'s reliability and durability."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=profile.reliability, durability=profile.durability)
