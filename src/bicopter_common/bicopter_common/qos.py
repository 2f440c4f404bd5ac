"""QoS profiles of the interface table (docs/interfaces.md).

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
