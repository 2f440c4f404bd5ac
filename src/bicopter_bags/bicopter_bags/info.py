"""``ros2 bag info`` for a bag (ROS-free): what is in it, counted from its storage file.

The counts and times are those of the storage file (:mod:`bicopter_bags.reader`), so a bag whose
recorder was killed is not under-counted by a ``metadata.yaml`` that lags the file. After the
lines ``ros2 bag info`` prints come what the recorder counted (publisher sequence gaps,
:mod:`bicopter_bags.missed`), who is writing the bag when a recorder still is (its lock,
:mod:`bicopter_bags.lock`), and, for an unfinished file or a stale ``metadata.yaml``, a note.
"""

import datetime

from .lock import lock_holder
from .metadata import BEFORE_KEY, MISSED_KEY, counted
from .reader import open_bag


def _size(n):
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n} B'


def _stamp(ns):
    dt = datetime.datetime.fromtimestamp(ns // 1_000_000_000, tz=datetime.timezone.utc)
    frac = ns % 1_000_000_000
    return (f'{dt.strftime("%b %e %Y %H:%M:%S")}.{frac:09d} '
            f'({ns // 1_000_000_000}.{frac:09d})')


def bag_info(path):
    """What ``ros2 bag info`` shows, as a dict (plus ``missed``, ``before``, ``notes`` and
    ``writer``: who is writing the bag now, None when nobody is)."""
    with open_bag(path) as bag:
        topics = {}
        for conn in bag.connections:
            t = topics.setdefault(conn.topic, {'name': conn.topic, 'type': conn.msgtype,
                                               'count': 0,
                                               'serialization_format':
                                                   conn.serialization_format})
            t['count'] += conn.msgcount
        count = bag.message_count
        holder = lock_holder(path)
        writing = holder is not None and holder.live
        notes = []
        if not bag.finished and not writing:
            notes.append('unfinished MCAP file (no summary: the recorder was killed or the '
                         'disk filled up); counted from its complete chunks' +
                         (f', reading stopped at: {bag.problem}' if bag.problem else '') +
                         f'; `bicopter bag repair {path}` adds the index')
        if holder is not None and not holder.live:
            notes.append(f'its lock file names {holder}, which ended without closing the bag; '
                         f'`bicopter bag repair {path}` finishes it')
        meta_count = bag.metadata.get('message_count')
        if isinstance(meta_count, int) and meta_count != count and not writing:
            notes.append(f'metadata.yaml says {meta_count} messages (as of the last flush), the '
                         f'file holds {count}; `bicopter bag repair {path}` rewrites it')
        return {
            'files': [f.name for f in bag.files],
            'size': sum(f.stat().st_size for f in bag.files if f.exists()),
            'storage': bag.storage,
            'ros_distro': bag.ros_distro or '',
            'duration_ns': bag.end_ns - bag.start_ns if count else 0,
            'start_ns': bag.start_ns if count else 0,
            'end_ns': bag.end_ns if count else 0,
            'message_count': count,
            'topics': sorted(topics.values(), key=lambda t: t['name']),
            'finished': bag.finished,
            'writer': str(holder) if writing else None,
            'missed': counted(bag.custom_data, MISSED_KEY),
            'before': counted(bag.custom_data, BEFORE_KEY),
            'notes': notes,
        }


def format_info(info):
    """The text ``ros2 bag info`` prints, then the recorder's counts and notes."""
    pad = ' ' * 19
    lines = [
        '',
        f'Files:             {(chr(10) + pad).join(info["files"])}',
        f'Bag size:          {_size(info["size"])}',
        f'Storage id:        {info["storage"]}',
        f'ROS Distro:        {info["ros_distro"]}',
        f'Duration:          {info["duration_ns"] / 1e9:.9f}s',
        f'Start:             {_stamp(info["start_ns"])}',
        f'End:               {_stamp(info["end_ns"])}',
        f'Messages:          {info["message_count"]}',
    ]
    rows = [f'Topic: {t["name"]} | Type: {t["type"]} | Count: {t["count"]} | '
            f'Serialization Format: {t["serialization_format"]}' for t in info['topics']]
    lines.append('Topic information: ' + ('\n' + pad).join(rows))
    lines.append('Service:           0')
    lines.append('Service information: ')
    missed = info.get('missed') or {}
    if missed:
        lines.append(f'Missed:            {sum(missed.values())} messages published while '
                     'recording never reached the bag (publisher sequence gaps): ' +
                     ', '.join(f'{t} {n}' for t, n in missed.items()))
    before = info.get('before') or {}
    if before:
        lines.append('Before start:      published before the recorder subscribed: ' +
                     ', '.join(f'{t} {n}' for t, n in before.items()))
    if info.get('writer'):
        lines.append(f'Being written:     by {info["writer"]}: counted as of its last flush '
                     '(`bag repair` and `replay` refuse it until it has stopped)')
    for note in info.get('notes') or []:
        lines.append(f'Note:              {note}')
    return '\n'.join(lines)
