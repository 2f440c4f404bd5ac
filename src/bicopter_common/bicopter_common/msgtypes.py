"""Message types by name, their definitions for bags, and QoS that matches a topic's publishers.

Shared by the ``bicopter`` CLI (topic echo/hz), the recorder and the replay node:

- :func:`message_class` turns ``sensor_msgs/msg/Imu`` (or ``sensor_msgs/Imu``) into the rclpy class,
  as ``rosidl_runtime_py.utilities.get_message`` would.
- :func:`message_definition` gives the concatenated ``.msg`` text (rosbag2's ``ros2msg`` encoding,
  dependencies after ``====…`` / ``MSG: pkg/msg/Type`` lines) and the RIHS01 type hash, from the
  rosbags Jazzy type store or, for types it does not know, from the ``.msg`` files installed in the
  packages' share directories (where rosbag2 finds them too).
- :func:`qos_matching_publishers` picks a subscription QoS that receives from every publisher and
  is reliable wherever they all are (what ``ros2 bag record`` and ``ros2 topic echo`` do).
"""

import importlib
import os
from pathlib import Path
import sys

_TYPESTORE = None


def normalize_type_name(name):
    """``pkg/Type`` or ``pkg/msg/Type`` → ``pkg/msg/Type``; raise ValueError for anything else."""
    parts = [p for p in str(name).strip().split('/') if p]
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(p.replace('_', 'a').isalnum() for p in parts):
        raise ValueError(f"'{name}' is not a message type name like sensor_msgs/msg/Imu")
    return '/'.join(parts)


def _interface_class(name, kind):
    parts = [p for p in str(name).strip().split('/') if p]
    if len(parts) == 2:
        parts = [parts[0], kind, parts[1]]
    if len(parts) != 3 or parts[1] != kind:
        raise LookupError(f"'{name}' is not a {kind} type name like "
                          f"{'sensor_msgs/msg/Imu' if kind == 'msg' else 'std_srvs/srv/Trigger'}")
    package, _, type_name = parts
    try:
        module = importlib.import_module(f'{package}.{kind}')
    except ImportError:
        raise LookupError(f"unknown {kind} type '{name}': package '{package}' is not "
                          'installed') from None
    cls = getattr(module, type_name, None)
    if cls is None:
        raise LookupError(f"unknown {kind} type '{name}': '{package}' has no {type_name}")
    return cls


def message_class(name):
    """The rclpy message class of ``name``; LookupError with a one-line reason if unknown."""
    return _interface_class(name, 'msg')


def service_class(name):
    """The rclpy service class of ``name`` (``std_srvs/srv/Trigger``)."""
    return _interface_class(name, 'srv')


def type_name_of(msg_or_class):
    """``pkg/msg/Type`` of a message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    package = cls.__module__.split('.')[0]
    return f'{package}/msg/{cls.__name__}'


def typestore():
    """The rosbags type store of ROS 2 Jazzy (extended with types registered on the way)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def _share_dirs():
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in prefixes]


def _msg_file(type_name):
    package, _, name = type_name.split('/')
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    return None


def _register(type_name, seen=None):
    """Add ``type_name`` and what it uses to the type store from installed ``.msg`` files."""
    from rosbags.typesys import get_types_from_msg
    store = typestore()
    seen = set() if seen is None else seen
    if type_name in store.fielddefs or type_name in seen:
        return
    seen.add(type_name)
    path = _msg_file(type_name)
    if path is None:
        raise LookupError(f"no message definition found for '{type_name}' "
                          '(no .msg file in any share directory on AMENT_PREFIX_PATH)')
    types = get_types_from_msg(path.read_text(encoding='utf-8'), type_name)
    for _, (_, fields) in types.items():
        for _, field in fields:
            for dep in _referenced_types(field):
                _register(dep, seen)
    store.register(types)


def _referenced_types(field):
    """Names of message types a rosbags field description refers to."""
    kind, detail = field
    if getattr(kind, 'name', '') == 'NAME':
        yield detail
    elif isinstance(detail, tuple) and detail and isinstance(detail[0], tuple):
        yield from _referenced_types(detail[0])


def message_definition(type_name):
    """``(definition_text, rihs01_hash)`` of ``type_name`` for a bag's schema/topic records."""
    type_name = normalize_type_name(type_name)
    store = typestore()
    if type_name not in store.fielddefs:
        _register(type_name)
    text, _ = store.generate_msgdef(type_name, ros_version=2)
    return text, store.hash_rihs01(type_name)


# --- QoS ------------------------------------------------------------------------------------------

def qos_matching_publishers(infos, depth=100):
    """A subscription QoS that matches every publisher in ``infos`` (``TopicEndpointInfo``).

    Reliable when every publisher is reliable (best effort as soon as one is not, else that one
    would not match); transient-local when every publisher is, so latched data arrives. With no
    publisher (not discovered yet), best effort/volatile, which matches whatever publisher comes.
    ``depth`` is the history kept while the callback is busy.
    """
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from .qos import keep_last
    profiles = [i.qos_profile for i in infos]
    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE
                                      for p in profiles)
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return keep_last(depth, reliable, transient)


def _duration_dict(duration):
    ns = duration.nanoseconds if hasattr(duration, 'nanoseconds') else int(duration)
    if ns <= 0 or ns >= 2**63 - 1:  # infinite / unset, as rosbag2 writes it
        return {'sec': 9223372036, 'nsec': 854775807} if ns else {'sec': 0, 'nsec': 0}
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_to_dict(profile):
    """An rclpy ``QoSProfile`` as rosbag2's metadata (version 9) writes an offered QoS profile."""
    def name(policy):
        return policy.name.lower()
    return {
        'history': name(profile.history),
        'depth': int(profile.depth),
        'reliability': name(profile.reliability),
        'durability': name(profile.durability),
        'deadline': _duration_dict(profile.deadline),
        'lifespan': _duration_dict(profile.lifespan),
        'liveliness': name(profile.liveliness),
        'liveliness_lease_duration': _duration_dict(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def qos_from_dict(item, min_depth=10):
    """A recorded offered-QoS dict (metadata v8 ints or v9 names) → rclpy ``QoSProfile``.

    Reliability and durability are what matters for replay; history is keep-last with the
    recorded depth, at least ``min_depth``.
    """
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from .qos import keep_last

    def policy(enum, value, default):
        if isinstance(value, int):
            try:
                return enum(value)
            except ValueError:
                return default
        return enum.__members__.get(str(value).upper(), default)

    reliability = policy(ReliabilityPolicy, item.get('reliability'), ReliabilityPolicy.RELIABLE)
    durability = policy(DurabilityPolicy, item.get('durability'), DurabilityPolicy.VOLATILE)
    if reliability not in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
        reliability = ReliabilityPolicy.RELIABLE
    if durability not in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
        durability = DurabilityPolicy.VOLATILE
    depth = max(int(min_depth), int(item.get('depth') or 0))
    return keep_last(depth, reliability == ReliabilityPolicy.RELIABLE,
                     durability == DurabilityPolicy.TRANSIENT_LOCAL)
