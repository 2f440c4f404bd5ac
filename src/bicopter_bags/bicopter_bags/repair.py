"""``bicopter bag repair`` (ROS-free): make a bag that was cut short whole again, never losing it.

An MCAP file is read record by record with mcap's stream reader (schemas and channels wherever
they are, every chunk that is complete and passes its CRC) up to the first record that is cut
off or corrupt. The recovered messages are written, in time order, to a new MCAP file **beside**
the original (``<name>.mcap.repairing``) with the bag writer, which is fsynced; only then is the
original renamed to ``<name>.mcap.orig`` (``.orig.2``, … if that exists: an earlier original is
never overwritten) and the new file put in its place, and ``metadata.yaml`` rewritten. If
anything fails on the way (a full disk), the new file is removed and the original stays as it
was. For sqlite3 the database is recounted and ``metadata.yaml`` rewritten. A bag that a running
recorder holds (:mod:`bicopter_bags.lock`) is refused: renaming its file would leave the
recorder writing the renamed one.
"""

from dataclasses import dataclass
import errno
import os
from pathlib import Path
import sqlite3
import struct

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from .errors import BagError, reason
from .lock import BagLock
from .metadata import MetadataError, Topic, metadata_dict, metadata_text, qos_list, \
    read_metadata, write_metadata
from .reader import MCAP_MAGIC, storage_files
from .writer import McapStorage


@dataclass
class RepairReport:
    path: Path
    messages: int
    topics: int
    problem: str               # why reading stopped before the end of the file ('' if it did not)
    metadata_problem: str = ''  # why the old metadata.yaml could not be used ('' if it could)

    def __str__(self):
        what = f'{self.path}: {self.messages} messages on {self.topics} topics recovered'
        if self.problem:
            what += f' (stopped at: {self.problem})'
        if self.metadata_problem:
            what += (f'; the old metadata.yaml could not be used ({self.metadata_problem}): '
                     "rewritten from the file, without the recorder's counts")
        return what


@dataclass
class Salvage:
    """What could be read from an MCAP file."""

    schemas: dict      # id -> Schema
    channels: dict     # id -> Channel
    messages: list     # (log_time, channel id, sequence, data)
    problem: str       # why reading stopped before the end, '' if it did not


def salvage_mcap(path):
    """Every complete, CRC-valid record of an MCAP file, truncated or not."""
    path = Path(path)
    with open(path, 'rb') as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f'{path}: not an MCAP file (bad magic)')
        f.seek(0)
        out = Salvage({}, {}, [], '')
        finished = False
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Message):
                    out.messages.append((record.log_time, record.channel_id, record.sequence,
                                         record.data))
                elif isinstance(record, Channel):
                    out.channels[record.id] = record
                elif isinstance(record, Schema):
                    out.schemas[record.id] = record
            finished = True
        except EndOfFile:
            out.problem = f'the file ends inside a record (byte {f.tell()}: recording cut short)'
        except (McapError, CRCValidationError, struct.error, ValueError) as exc:
            out.problem = f'{reason(exc)} (byte {f.tell()})'
        if not finished and not out.channels and not out.messages and f.tell() < 64:
            raise BagError(f'{path}: MCAP file too short to hold a header')
    return out


REFUSAL = ('repair it once the recording has stopped (a recorder that stops closes its bag '
           'whole: no repair needed)')


def repair(path):
    """Make a bag whole: rebuild its storage file's index/summary and ``metadata.yaml``.

    ``path`` is a bag directory (or its ``.mcap``/``.db3``). Returns a :class:`RepairReport`;
    raises :class:`BagError` (one line) when it cannot, leaving the bag as it was: also when a
    live process holds the bag's lock (a recorder still writing it, :mod:`bicopter_bags.lock`).
    The lock is held while repairing, and a stale lock file is removed.
    """
    path = Path(path)
    bag_dir = path if path.is_dir() else path.parent
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    files = [path] if path.is_file() else storage_files(bag_dir)
    if not files:
        raise BagError(f'{bag_dir}: no .mcap or .db3 file to repair')
    storage_file = files[0]
    try:
        old = read_metadata(bag_dir)
        unusable = ''
    except MetadataError as exc:  # what repair is for: rewritten from the storage file
        old, unusable = {}, str(exc)
    lock = None
    try:
        lock = BagLock.acquire(bag_dir, 'bicopter bag repair', REFUSAL)
        if storage_file.suffix == '.db3':
            report = _repair_sqlite(bag_dir, storage_file, old.get('custom_data'))
        else:
            report = _repair_mcap(bag_dir, storage_file, old.get('custom_data'))
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            raise BagError(f'{storage_file}: no room to write the repaired copy beside it '
                           f'({exc.strerror}; it needs about '
                           f'{_mib(storage_file.stat().st_size)}); the original is untouched') \
                from None
        raise BagError(f'{storage_file}: cannot repair ({reason(exc)}); the original is '
                       'untouched') from None
    finally:
        if lock is not None:
            lock.release()  # also removes a lock file a killed recorder left
    report.metadata_problem = unusable
    return report


def _mib(n):
    return f'{n / 2**20:.1f} MiB'


def _free_name(path):
    if not path.exists():
        return path
    n = 2
    while path.with_name(f'{path.name}.{n}').exists():
        n += 1
    return path.with_name(f'{path.name}.{n}')


def _repair_mcap(bag_dir, mcap, custom_data):
    found = salvage_mcap(mcap)
    topics = []
    for cid, channel in sorted(found.channels.items()):
        schema = found.schemas.get(channel.schema_id)
        topics.append(Topic(cid, channel.topic, schema.name if schema else '',
                            schema.data.decode('utf-8', 'replace') if schema else '',
                            channel.metadata.get('topic_type_hash', ''),
                            qos_list(channel.metadata.get('offered_qos_profiles', '')),
                            channel.message_encoding or 'cdr'))
    new = mcap.with_name(mcap.name + '.repairing')
    new.unlink(missing_ok=True)
    storage = None
    try:
        storage = McapStorage(new, fsync=True)
        by_id = {}
        for topic in topics:
            by_id[topic.id] = topic
            topic.id = storage.add_topic(topic)
        kept = [m for m in found.messages if m[1] in by_id]
        kept.sort(key=lambda m: m[0])
        for log_time, cid, sequence, data in kept:
            topic = by_id[cid]
            storage.write(topic.id, log_time, data, sequence)
            topic.count += 1
        meta = metadata_dict('mcap', mcap.name, topics, kept[0][0] if kept else 0,
                             kept[-1][0] if kept else 0, custom_data)
        storage.close(metadata_text(meta))
        storage = None
        orig = _free_name(mcap.with_name(mcap.name + '.orig'))
        os.replace(mcap, orig)
        try:
            os.replace(new, mcap)
        except OSError:
            os.replace(orig, mcap)
            raise
    except BaseException:
        if storage is not None:
            storage.abandon()
        new.unlink(missing_ok=True)
        raise
    try:
        write_metadata(bag_dir, meta)
    except OSError as exc:  # the storage file is whole already: say so, not "untouched"
        raise BagError(f'{bag_dir / "metadata.yaml"}: cannot be written ({reason(exc)}); '
                       f'{mcap.name} is repaired, the original kept as {orig.name}') from None
    return RepairReport(bag_dir, len(kept), len(topics), found.problem)


def _repair_sqlite(bag_dir, db3, custom_data):
    try:
        conn = sqlite3.connect(str(db3))
        rows = conn.execute('SELECT id, name, type, serialization_format, '
                            'offered_qos_profiles, type_description_hash FROM topics').fetchall()
        counts = dict(conn.execute('SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id'))
        t0, t1 = conn.execute('SELECT MIN(timestamp), MAX(timestamp) FROM messages').fetchone()
        conn.close()
    except sqlite3.Error as exc:
        raise BagError(f'{db3}: not a readable rosbag2 sqlite3 file ({reason(exc)})') from None
    topics = [Topic(i, n, t, '', h, qos_list(q), f, counts.get(i, 0))
              for i, n, t, f, q, h in rows]
    write_metadata(bag_dir, metadata_dict('sqlite3', db3.name, topics, t0 or 0, t1 or 0,
                                          custom_data))
    return RepairReport(bag_dir, sum(counts.values()), len(topics), '')
