"""Conversions between ``builtin_interfaces/Time`` stamps and seconds or nanoseconds: the one
place for them. :func:`to_ns` and :func:`to_sec` take anything with ``sec`` and ``nanosec`` (a
message of rclpy or of rosbags) and import nothing of ROS."""


def to_ns(stamp):
    """Stamp → integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def to_sec(stamp):
    """Stamp → float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def from_ns(ns):
    """Integer nanoseconds (≥ 0) → stamp."""
    from builtin_interfaces.msg import Time
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_sec(seconds):
    """Float seconds (≥ 0) → stamp, rounded to the nanosecond."""
    return from_ns(round(seconds * 1e9))
