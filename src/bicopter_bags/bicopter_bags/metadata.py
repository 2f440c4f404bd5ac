"""rosbag2's ``metadata.yaml`` (version 9, Jazzy), key for key as rosbag2 writes it (ROS-free).

Also the per-topic record of a bag (:class:`Topic`) and the offered-QoS dicts rosbag2 stores for
each topic. ``custom_data`` carries what the recorder counted (string values, as rosbag2's
``custom_data`` map requires): ``missed_messages`` and ``published_before_recording`` are JSON
objects ``{topic: messages}`` (:mod:`bicopter_bags.missed`).

A bag comes from anywhere, so its YAML is hostile input: :func:`parse_yaml` turns whatever
PyYAML's safe loader raises on it (its own errors, and the ``RecursionError``, ``ValueError``,
``KeyError`` … that deep nesting or a malformed tagged value give) into one
:class:`MetadataError` with a one-line reason, and :func:`read_metadata` checks the type of every
field this package reads.
"""

from dataclasses import dataclass
import json
import os
from pathlib import Path

import yaml

from .errors import reason

ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
LIBRARY = 'bicopter_bags'
MISSED_KEY = 'missed_messages'
BEFORE_KEY = 'published_before_recording'

# rosbag2's metadata.yaml is a few KiB (about 1 KiB per topic); far larger is not a bag's
MAX_METADATA_BYTES = 16 << 20

QOS_DEFAULTS = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
    'liveliness': 'automatic', 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
    'avoid_ros_namespace_conventions': False,
}


class MetadataError(ValueError):
    """YAML of a bag that cannot be used; the message is a one-line reason."""


def parse_yaml(text):
    """``text`` loaded with PyYAML's safe loader; :class:`MetadataError` for anything it raises."""
    try:
        return yaml.safe_load(text)
    except RecursionError:
        raise MetadataError('nested too deeply to be rosbag2 metadata') from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f', line {mark.line + 1} column {mark.column + 1}' if mark is not None else ''
        raise MetadataError(f'not valid YAML ({exc.problem or reason(exc)}{where})') from None
    except yaml.YAMLError as exc:
        raise MetadataError(f'not valid YAML ({reason(exc)})') from None
    except Exception as exc:  # the safe loader's constructors on malformed tagged values
        raise MetadataError(f'not valid YAML ({type(exc).__name__}: {reason(exc)})') from None


def complete_qos(profile):
    """An offered-QoS dict with every key rosbag2's metadata (v9) has; missing ones default."""
    return {**QOS_DEFAULTS, **dict(profile)}


def qos_yaml(profiles):
    """Offered QoS profiles as the YAML text rosbag2 puts in MCAP channel metadata and sqlite3."""
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip() \
        if profiles else ''


def qos_list(text):
    """The offered QoS profiles in ``text`` (rosbag2's YAML); ``[]`` if it is not a list of them."""
    try:
        value = parse_yaml(text) if isinstance(text, str) and text else []
    except MetadataError:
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
    """The ``rosbag2_bagfile_information`` of ``bag_dir/metadata.yaml``; ``{}`` if there is none.

    Raises :class:`MetadataError` (a one-line reason) when the file is there but not usable:
    unreadable, larger than :data:`MAX_METADATA_BYTES`, not UTF-8 or YAML, not a rosbag2 mapping,
    or a field read here (``ros_distro``, ``message_count``, ``custom_data``) of the wrong type.
    ``custom_data`` comes back as str → str.
    """
    path = Path(bag_dir) / 'metadata.yaml'
    try:
        with open(path, 'rb') as f:
            raw = f.read(MAX_METADATA_BYTES + 1)
    except FileNotFoundError:
        return {}
    except OSError as exc:
        raise MetadataError(f'cannot be read ({exc.strerror or reason(exc)})') from None
    if len(raw) > MAX_METADATA_BYTES:
        raise MetadataError(f'larger than {MAX_METADATA_BYTES >> 20} MiB, not rosbag2 metadata')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError:
        raise MetadataError('not UTF-8 text') from None
    data = parse_yaml(text)
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise MetadataError('no rosbag2_bagfile_information mapping in it')
    return _checked(info)


def _checked(info):
    """``info`` with the fields read here type-checked; ``custom_data`` as str → str."""
    if not isinstance(info.get('ros_distro', ''), str):
        raise MetadataError('ros_distro is not a string')
    count = info.get('message_count', 0)
    if isinstance(count, bool) or not isinstance(count, int):
        raise MetadataError('message_count is not an integer')
    custom = info.get('custom_data') or {}
    if not isinstance(custom, dict) or not all(
            v is None or isinstance(v, (str, int, float, bool)) for v in custom.values()):
        raise MetadataError('custom_data is not a map of strings')
    return {**info, 'custom_data': {str(k): '' if v is None else str(v)
                                    for k, v in custom.items()}}


def counted(custom_data, key):
    """``{topic: messages}`` stored under ``key`` of a bag's ``custom_data`` (``{}`` if none, or
    if it is not a JSON object of counts)."""
    try:
        value = json.loads((custom_data or {}).get(key) or '{}')
        return {str(t): int(n) for t, n in value.items()} if isinstance(value, dict) else {}
    except (TypeError, ValueError, RecursionError):
        return {}
