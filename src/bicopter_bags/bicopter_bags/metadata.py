"""rosbag2's ``metadata.yaml`` (version 9, Jazzy), key for key as rosbag2 writes it (ROS-free).

Also the per-topic record of a bag (:class:`Topic`) and the offered-QoS dicts rosbag2 stores for
each topic. ``custom_data`` carries what the recorder counted (string values, as rosbag2's
``custom_data`` map requires): ``missed_messages`` and ``published_before_recording`` are JSON
objects ``{topic: messages}`` (:mod:`bicopter_bags.missed`).
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path

import yaml

ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
LIBRARY = 'bicopter_bags'
MISSED_KEY = 'missed_messages'
BEFORE_KEY = 'published_before_recording'

QOS_DEFAULTS = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
    'liveliness': 'automatic', 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
    'avoid_ros_namespace_conventions': False,
}


def complete_qos(profile):
    """An offered-QoS dict with every key rosbag2's metadata (v9) has; missing ones default."""
    return {**QOS_DEFAULTS, **dict(profile)}


def qos_yaml(profiles):
    """Offered QoS profiles as the YAML text rosbag2 puts in MCAP channel metadata and sqlite3."""
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip() \
        if profiles else ''


def qos_list(text):
    """The offered QoS profiles in ``text`` (rosbag2's YAML); ``[]`` if it is not a list."""
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return [q for q in value if isinstance(q, dict)] if isinstance(value, list) else []


@dataclass
class Topic:
    """A topic of a bag: ``id`` is its channel (MCAP) or row (sqlite3) id; ``count`` messages."""

    id: int
    name: str
    type: str
    definition: str
    type_hash: str
    offered_qos: list
    serialization_format: str = 'cdr'
    count: int = 0


def metadata_dict(storage_id, file_name, topics, start_ns, end_ns, custom_data=None):
    """rosbag2 ``metadata.yaml`` content (version 9) for ``topics`` (list of :class:`Topic`)."""
    count = sum(t.count for t in topics)
    start = start_ns if count else 0
    duration = (end_ns - start_ns) if count else 0
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': storage_id,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': t.offered_qos,
                                'type_description_hash': t.type_hash},
             'message_count': t.count} for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': ROS_DISTRO,
    }}


def metadata_text(metadata):
    """The YAML of the ``rosbag2_bagfile_information`` mapping (rosbag2's MCAP metadata record)."""
    return yaml.safe_dump(metadata['rosbag2_bagfile_information'], default_flow_style=False,
                          sort_keys=False)


def write_metadata(bag_dir, metadata):
    """Write ``metadata.yaml`` atomically (temporary file, then rename).

    On an error (a full disk) the temporary file is removed and the old ``metadata.yaml`` stays;
    the ``OSError`` propagates.
    """
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    try:
        tmp.write_text(yaml.safe_dump(metadata, default_flow_style=False, sort_keys=False),
                       encoding='utf-8')
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def read_metadata(bag_dir):
    """The ``rosbag2_bagfile_information`` of ``bag_dir``; ``{}`` if absent or unreadable."""
    try:
        data = yaml.safe_load((Path(bag_dir) / 'metadata.yaml').read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return {}
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    return info if isinstance(info, dict) else {}


def counted(custom_data, key):
    """``{topic: messages}`` stored under ``key`` of a bag's ``custom_data`` (``{}`` if none)."""
    try:
        value = json.loads((custom_data or {}).get(key) or '{}')
    except (TypeError, ValueError):
        return {}
    return {str(t): int(n) for t, n in value.items()} if isinstance(value, dict) else {}
