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

LOCKSTEP = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def loop_qos(lockstep):
    """QoS for a control-loop topic: sensor data in real time, reliable in lockstep."""
    return LOCKSTEP if lockstep else SENSOR
