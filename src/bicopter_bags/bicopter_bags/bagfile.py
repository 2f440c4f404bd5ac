"""rosbag2 bags on disk: a crash-tolerant writer, ``ros2 bag info``, repair, and clear errors.

ROS-free. A bag is a directory holding ``metadata.yaml`` and one storage file, as rosbag2 writes
it (metadata version 9, Jazzy):

- **MCAP** (default): written here rather than with rosbags' MCAP writer, which keeps everything in
  memory until it closes. Messages go into an in-memory chunk; every :meth:`BagWriter.flush` writes
  the chunk with its message indexes to the file and then the data-end record, the summary
  (schemas, channels, chunk indexes, statistics, the rosbag2 metadata record) and the footer, and
  hands an fsync to a background thread (so a slow disk never stalls the writer). The next flush
  seeks back over the summary and writes on. So the file is a complete, indexed MCAP after every
  flush: a SIGKILL loses at most the messages since the last flush (a power loss: since the last
  finished fsync), and a reader needs no repair unless the kill hit the flush itself. Once the
  summary outgrows ``SUMMARY_REWRITE_LIMIT`` (a long recording: it grows by one chunk index per
  flush) it is written only at close; the chunks still reach the disk at every flush and
  :func:`repair` makes such a killed file whole. Schemas (the ``.msg``
  text, ``ros2msg`` encoding) and channels (with ``offered_qos_profiles`` and
  ``topic_type_hash`` metadata) are also written in the data section when added.
- **sqlite3**: rosbag2's schema (version 4 tables), one transaction per flush.

``metadata.yaml`` is rewritten atomically on every flush and at close. :func:`repair` rebuilds a
bag that was cut short (truncated file, torn last chunk, missing metadata) from whatever records
are complete and pass their CRC. Every problem a user can cause (missing path, foreign file,
truncated or corrupt data) raises :class:`BagError` whose message is one line naming the file.
"""

from binascii import crc32
from contextlib import contextmanager
from dataclasses import dataclass, field
import datetime
import io
import os
from pathlib import Path
import sqlite3
import struct

import yaml

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL = 0x01, 0x02, 0x03, 0x04
OP_MESSAGE, OP_CHUNK = 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA = 0x07, 0x08, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F

SUMMARY_REWRITE_LIMIT = 1 << 20   # bytes of summary rewritten per flush before it waits for close
ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
LIBRARY = 'bicopter_bags'


QOS_DEFAULTS = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': {'sec': 0, 'nsec': 0}, 'lifespan': {'sec': 0, 'nsec': 0},
    'liveliness': 'automatic', 'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
    'avoid_ros_namespace_conventions': False,
}


def complete_qos(profile):
    """An offered-QoS dict with every key rosbag2's metadata (v9) has; missing ones default."""
    return {**QOS_DEFAULTS, **dict(profile)}


class BagError(Exception):
    """A bag cannot be used; the message is one line naming the file and what is wrong."""


@dataclass
class Topic:
    """A topic of a bag being written."""

    id: int
    name: str
    type: str
    definition: str
    type_hash: str
    offered_qos: list
    serialization_format: str = 'cdr'
    count: int = 0


# --- MCAP records -------------------------------------------------------------------------------

def _u16(v):
    return struct.pack('<H', v)


def _u32(v):
    return struct.pack('<I', v)


def _u64(v):
    return struct.pack('<Q', v)


def _str(s):
    b = s.encode('utf-8')
    return _u32(len(b)) + b


def _bytes(b):
    return _u32(len(b)) + b


def _map(pairs):
    body = b''.join(_str(k) + _str(v) for k, v in pairs)
    return _u32(len(body)) + body


def _record(op, body):
    return bytes([op]) + _u64(len(body)) + body


def schema_record(schema_id, name, text):
    return _record(OP_SCHEMA, _u16(schema_id) + _str(name) + _str('ros2msg') +
                   _bytes(text.encode('utf-8')))


def channel_record(topic, schema_id):
    qos = yaml.safe_dump(topic.offered_qos, default_flow_style=False, sort_keys=False).strip() \
        if topic.offered_qos else ''
    return _record(OP_CHANNEL, _u16(topic.id) + _u16(schema_id) + _str(topic.name) +
                   _str(topic.serialization_format) +
                   _map([('offered_qos_profiles', qos), ('topic_type_hash', topic.type_hash)]))


class McapStorage:
    """The MCAP file of a bag, complete and indexed after every :meth:`flush`."""

    def __init__(self, path, fsync=True):
        self.path = Path(path)
        self.fsync = fsync
        self.file = open(self.path, 'xb')
        self.summary_size = 0
        self._syncer = _Syncer(self.file.fileno()) if fsync else None
        self.file.write(MAGIC + _record(OP_HEADER, _str('ros2') + _str(LIBRARY)))
        self.schemas = {}           # type name -> (id, record bytes)
        self.channels = {}          # topic id -> record bytes
        self.chunk = io.BytesIO()
        self.chunk_index = {}       # channel id -> [(log_time, offset in chunk)]
        self.chunk_times = [None, None]
        self.chunk_indexes = []     # ChunkIndex record bodies
        self.counts = {}
        self.times = [None, None]
        self.data_end = self.file.tell()
        self.metadata_text = ''

    def add_topic(self, topic):
        if topic.type not in self.schemas:
            sid = len(self.schemas) + 1
            self.schemas[topic.type] = (sid, schema_record(sid, topic.type, topic.definition))
            self._append(self.schemas[topic.type][1])
        self.channels[topic.id] = channel_record(topic, self.schemas[topic.type][0])
        self.counts[topic.id] = 0
        self._append(self.channels[topic.id])

    def _append(self, data):
        """Write data-section bytes where the summary of the last flush began."""
        self.file.seek(self.data_end)
        self.file.write(data)
        self.data_end = self.file.tell()

    def write(self, topic_id, log_time, data, publish_time=None):
        offset = self.chunk.tell()
        self.chunk.write(_record(OP_MESSAGE, _u16(topic_id) + _u32(self.counts[topic_id]) +
                                 _u64(log_time) + _u64(log_time if publish_time is None
                                                       else publish_time) + bytes(data)))
        self.chunk_index.setdefault(topic_id, []).append((log_time, offset))
        self.counts[topic_id] += 1
        for times in (self.chunk_times, self.times):
            times[0] = log_time if times[0] is None else min(times[0], log_time)
            times[1] = log_time if times[1] is None else max(times[1], log_time)

    def pending(self):
        return self.chunk.tell()

    def _close_chunk(self):
        raw = self.chunk.getvalue()
        if not raw:
            return
        start, end = self.chunk_times
        body = (_u64(start) + _u64(end) + _u64(len(raw)) + _u32(crc32(raw)) + _str('') +
                _u64(len(raw)) + raw)
        self.file.seek(self.data_end)
        chunk_start = self.file.tell()
        self.file.write(_record(OP_CHUNK, body))
        chunk_end = self.file.tell()
        offsets = []
        for cid, entries in sorted(self.chunk_index.items()):
            offsets.append((cid, self.file.tell()))
            self.file.write(_record(OP_MESSAGE_INDEX, _u16(cid) + _u32(16 * len(entries)) +
                                    b''.join(_u64(t) + _u64(o) for t, o in entries)))
        index_end = self.file.tell()
        self.data_end = index_end
        self.chunk_indexes.append(
            _u64(start) + _u64(end) + _u64(chunk_start) + _u64(chunk_end - chunk_start) +
            _u32(10 * len(offsets)) + b''.join(_u16(c) + _u64(o) for c, o in offsets) +
            _u64(index_end - chunk_end) + _str('') + _u64(len(raw)) + _u64(len(raw)))
        self.chunk = io.BytesIO()
        self.chunk_index = {}
        self.chunk_times = [None, None]

    def _write_summary(self):
        f = self.file
        f.seek(self.data_end)
        metadata_start = f.tell()
        f.write(_record(OP_METADATA, _str('rosbag2') +
                        _map([('serialized_metadata', self.metadata_text)])))
        metadata_end = f.tell()
        f.write(_record(OP_DATA_END, _u32(0)))
        groups = []
        for op, records in ((OP_SCHEMA, [r for _, r in self.schemas.values()]),
                            (OP_CHANNEL, list(self.channels.values())),
                            (OP_CHUNK_INDEX, [_record(OP_CHUNK_INDEX, b)
                                              for b in self.chunk_indexes])):
            if records:
                start = f.tell()
                f.write(b''.join(records))
                groups.append((op, start, f.tell() - start))
        start = f.tell()
        f.write(_record(OP_METADATA_INDEX, _u64(metadata_start) +
                        _u64(metadata_end - metadata_start) + _str('rosbag2')))
        groups.append((OP_METADATA_INDEX, start, f.tell() - start))
        summary_start = groups[0][1]
        counts = sorted(self.counts.items())
        t0, t1 = self.times
        start = f.tell()
        f.write(_record(OP_STATISTICS, _u64(sum(self.counts.values())) +
                        _u16(len(self.schemas)) + _u32(len(self.channels)) + _u32(0) + _u32(1) +
                        _u32(len(self.chunk_indexes)) + _u64(t0 or 0) + _u64(t1 or 0) +
                        _u32(10 * len(counts)) + b''.join(_u16(c) + _u64(n) for c, n in counts)))
        groups.append((OP_STATISTICS, start, f.tell() - start))
        offsets_start = f.tell()
        for op, start, length in groups:
            f.write(_record(OP_SUMMARY_OFFSET, bytes([op]) + _u64(start) + _u64(length)))
        f.write(_record(OP_FOOTER, _u64(summary_start) + _u64(offsets_start) + _u32(0)))
        f.write(MAGIC)
        f.truncate()

    def flush(self, metadata_text, final=False):
        """Write the pending chunk, the summary and the footer; start an fsync."""
        self.metadata_text = metadata_text
        self._close_chunk()
        if final or self.summary_size <= SUMMARY_REWRITE_LIMIT:
            self._write_summary()
            self.summary_size = self.file.tell() - self.data_end
        else:
            self.file.truncate()  # no stale summary behind the new chunk
        self.file.flush()
        if self._syncer is not None:
            self._syncer.request()

    def close(self, metadata_text):
        self.flush(metadata_text, final=True)
        if self._syncer is not None:
            self._syncer.stop()
            os.fsync(self.file.fileno())
        self.file.close()


class _Syncer:
    """fsyncs a file descriptor in a background thread whenever asked (requests coalesce)."""

    def __init__(self, fd):
        import threading
        self.fd = fd
        self._wanted = threading.Event()
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name='bag_fsync', daemon=True)
        self._thread.start()

    def request(self):
        self._wanted.set()

    def _run(self):
        while True:
            self._wanted.wait()
            self._wanted.clear()
            if self._stopped:
                return
            try:
                os.fsync(self.fd)
            except OSError:
                return  # the file is gone (closed); nothing left to make durable

    def stop(self):
        self._stopped = True
        self._wanted.set()
        self._thread.join(timeout=10.0)


class Sqlite3Storage:
    """The ``.db3`` file of a bag (rosbag2's sqlite3 schema); one transaction per flush."""

    SCHEMA = '''
    CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
    CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                          metadata TEXT NOT NULL);
    CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                        serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                        type_description_hash TEXT NOT NULL);
    CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                     encoding TEXT NOT NULL,
                                     encoded_message_definition TEXT NOT NULL,
                                     type_description_hash TEXT NOT NULL);
    CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                          timestamp INTEGER NOT NULL, data BLOB NOT NULL);
    CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    '''

    def __init__(self, path, fsync=True):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already')
        self.conn = sqlite3.connect(str(self.path), isolation_level='DEFERRED',
                                    check_same_thread=False)
        self.conn.execute(f'PRAGMA synchronous={"FULL" if fsync else "NORMAL"}')
        self.conn.executescript(self.SCHEMA)
        self.conn.execute('INSERT INTO schema VALUES (4, ?)', (ROS_DISTRO,))
        self.conn.commit()
        self.types = set()
        self.rows = 0

    def add_topic(self, topic):
        if topic.type not in self.types:
            self.types.add(topic.type)
            self.conn.execute('INSERT INTO message_definitions (topic_type, encoding, '
                              'encoded_message_definition, type_description_hash) '
                              'VALUES (?, ?, ?, ?)',
                              (topic.type, 'ros2msg', topic.definition, topic.type_hash))
        qos = yaml.safe_dump(topic.offered_qos, sort_keys=False).strip() \
            if topic.offered_qos else ''
        self.conn.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)',
                          (topic.id, topic.name, topic.type, topic.serialization_format, qos,
                           topic.type_hash))
        self.conn.commit()

    def write(self, topic_id, log_time, data, publish_time=None):
        self.conn.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                          (topic_id, log_time, bytes(data)))
        self.rows += 1

    def pending(self):
        return self.rows

    def flush(self, metadata_text):
        self.conn.commit()
        self.rows = 0

    def close(self, metadata_text):
        self.conn.execute('INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                          (METADATA_VERSION, metadata_text))
        self.conn.commit()
        self.conn.close()


STORAGES = {'mcap': ('.mcap', McapStorage), 'sqlite3': ('.db3', Sqlite3Storage)}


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
        'custom_data': dict(custom_data or {}),
        'ros_distro': ROS_DISTRO,
    }}


class BagWriter:
    """A rosbag2 bag directory being written: topics, messages, flushes, ``metadata.yaml``.

    ``path`` must not exist. Timestamps are integer nanoseconds (receive time on the recorder's
    clock). Not thread-safe: the caller serialises calls.
    """

    def __init__(self, path, storage='mcap', fsync=True, custom_data=None):
        if storage not in STORAGES:
            raise BagError(f'{path}: unknown storage {storage!r} (mcap or sqlite3)')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already, not overwriting')
        self.path.mkdir(parents=True)
        suffix, cls = STORAGES[storage]
        self.storage_id = storage
        self.file_name = self.path.name + suffix
        self.storage = cls(self.path / self.file_name, fsync=fsync)
        self.topics = {}
        self.custom_data = dict(custom_data or {})
        self.start_ns = None
        self.end_ns = None
        self.closed = False
        self._write_metadata()

    def add_topic(self, name, type_name, definition, type_hash, offered_qos=()):
        """Register a topic; returns its :class:`Topic` (pass it to :meth:`write`)."""
        if name in self.topics:
            return self.topics[name]
        topic = Topic(len(self.topics) + 1, name, type_name, definition, type_hash,
                      [complete_qos(q) for q in offered_qos])
        self.storage.add_topic(topic)
        self.topics[name] = topic
        return topic

    def write(self, topic, timestamp_ns, data):
        self.storage.write(topic.id, timestamp_ns, data)
        topic.count += 1
        self.start_ns = timestamp_ns if self.start_ns is None else min(self.start_ns,
                                                                       timestamp_ns)
        self.end_ns = timestamp_ns if self.end_ns is None else max(self.end_ns, timestamp_ns)

    def metadata(self):
        return metadata_dict(self.storage_id, self.file_name, list(self.topics.values()),
                             self.start_ns or 0, self.end_ns or 0, self.custom_data)

    def _metadata_text(self):
        return yaml.safe_dump(self.metadata()['rosbag2_bagfile_information'],
                              default_flow_style=False, sort_keys=False)

    def _write_metadata(self):
        write_metadata(self.path, self.metadata())

    def flush(self):
        """Make everything written so far durable (file complete and indexed, metadata)."""
        self.storage.flush(self._metadata_text())
        self._write_metadata()

    def close(self):
        if self.closed:
            return
        self.closed = True
        self.storage.close(self._metadata_text())
        self._write_metadata()

    @property
    def message_count(self):
        return sum(t.count for t in self.topics.values())


def write_metadata(bag_dir, metadata):
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump(metadata, default_flow_style=False, sort_keys=False),
                   encoding='utf-8')
    os.replace(tmp, path)


# --- reading --------------------------------------------------------------------------------------

def _reason(exc):
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text.rstrip('.')


@contextmanager
def open_bag(path):
    """A rosbags ``Reader`` on a bag directory or a bare ``.mcap``/``.db3`` file.

    Raises :class:`BagError` with one line naming the file for anything wrong with it.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        files = sorted(p.name for p in path.iterdir() if p.suffix in ('.mcap', '.db3'))
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml' +
                       (f'; has {", ".join(files)}: try `bicopter bag repair {path}`)'
                        if files else ')'))
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, ValueError, KeyError, TypeError, struct.error,
            sqlite3.Error, yaml.YAMLError) as exc:
        raise BagError(f'{path}: {_describe_open_error(path, exc)}') from None
    try:
        yield reader
    finally:
        reader.close()


def _describe_open_error(path, exc):
    reason = _reason(exc)
    lower = reason.lower()
    if 'end magic' in lower or 'footer' in lower or 'seems to be empty' in lower:
        return (f'truncated or unfinished MCAP file ({reason}); '
                f'`bicopter bag repair {path}` recovers what is complete')
    if 'file magic' in lower or 'profile is not ros2' in lower:
        return f'not a ROS 2 MCAP file ({reason})'
    if 'not a database' in lower or 'file is encrypted' in lower:
        return f'not a sqlite3 bag ({reason})'
    if 'unrecognized storage format' in lower:
        return f'not a bag ({reason}; expected a bag directory, .mcap or .db3)'
    return reason


def iter_messages(reader, topics=None):
    """``(connection, timestamp_ns, raw bytes)`` in time order; BagError on corrupt data."""
    from rosbags.rosbag2.errors import ReaderError
    conns = [c for c in reader.connections if topics is None or c.topic in topics]
    try:
        yield from reader.messages(connections=conns)
    except (ReaderError, OSError, ValueError, struct.error, sqlite3.Error) as exc:
        raise BagError(f'{reader.path}: corrupt data ({_reason(exc)}); '
                       f'`bicopter bag repair {reader.path}` keeps what is intact') from None


def check_topics(reader, names):
    """Raise :class:`BagError` listing the bag's topics if any of ``names`` is not in it."""
    have = sorted({c.topic for c in reader.connections})
    missing = [n for n in names if n not in have]
    if missing:
        raise BagError(f'{reader.path}: no topic {", ".join(missing)} in the bag; topics: '
                       f'{", ".join(have) or "none"}')


def deserializer(reader):
    """``f(raw, connection) -> message`` (rosbags types) for the bag's embedded definitions."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    for conn in reader.connections:
        if conn.msgtype not in store.fielddefs and conn.msgdef.data:
            try:
                store.register(_types_from_msgdef(conn.msgtype, conn.msgdef.data,
                                                  get_types_from_msg))
            except Exception as exc:  # a definition we cannot parse is that bag's problem
                raise BagError(f'{reader.path}: cannot read the definition of '
                               f'{conn.msgtype} ({_reason(exc)})') from None

    def deserialize(raw, conn):
        # rosbags' deserialize_cdr refuses more than 3 bytes after the message; Fast-CDR (what
        # rclpy and the nodes use) pads some messages (e.g. JointState) with up to 8, so the
        # size check is left out here and only the decoding itself must succeed.
        try:
            if len(raw) < 4 or bytes(raw[:2]) not in (b'\x00\x00', b'\x00\x01'):
                raise ValueError('not CDR (bad encapsulation header)')
            msgdef = store.get_msgdef(conn.msgtype)
            func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
            return func(memoryview(raw)[4:], 0, msgdef.cls, store)[0]
        except Exception as exc:
            raise BagError(f'{reader.path}: a {conn.topic} message does not decode as '
                           f'{conn.msgtype} ({_reason(exc)})') from None
    return deserialize


def _types_from_msgdef(type_name, text, parse):
    """All types in a concatenated rosbag2 ``ros2msg`` definition."""
    types = {}
    sep = '=' * 80
    name = type_name
    for block in text.split(sep):
        lines = block.strip('\n').splitlines()
        if lines and lines[0].startswith('MSG: '):
            name = lines[0][5:].strip()
            lines = lines[1:]
        types.update(parse('\n'.join(lines), name))
    return types


# --- info -----------------------------------------------------------------------------------------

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
    """What ``ros2 bag info`` shows, as a dict."""
    path = Path(path)
    with open_bag(path) as reader:
        files = ([path / f for f in (p.name for p in _storage_files(path))]
                 if path.is_dir() else [path])
        topics = {}
        for conn in reader.connections:
            t = topics.setdefault(conn.topic, {'name': conn.topic, 'type': conn.msgtype,
                                               'count': 0,
                                               'serialization_format':
                                                   conn.ext.serialization_format})
            t['count'] += conn.msgcount
        count = reader.message_count
        return {
            'files': [f.name for f in files],
            'size': sum(f.stat().st_size for f in files if f.exists()),
            'storage': 'mcap' if files and files[0].suffix == '.mcap' else 'sqlite3',
            'ros_distro': reader.ros_distro or '',
            # rosbags reports end = last stamp + 1 ns; ros2 bag info shows the last stamp
            'duration_ns': reader.duration - 1 if count else 0,
            'start_ns': reader.start_time if count else 0,
            'end_ns': reader.end_time - 1 if count else 0,
            'message_count': count,
            'topics': sorted(topics.values(), key=lambda t: t['name']),
        }


def _storage_files(bag_dir):
    return sorted(p for p in Path(bag_dir).iterdir() if p.suffix in ('.mcap', '.db3'))


def format_info(info):
    """The text ``ros2 bag info`` prints."""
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
    return '\n'.join(lines)


# --- salvage and repair -----------------------------------------------------------------------

@dataclass
class Salvage:
    """What :func:`salvage_mcap` could read from an MCAP file."""

    schemas: dict = field(default_factory=dict)    # id -> (name, encoding, text)
    channels: dict = field(default_factory=dict)   # id -> (topic, schema id, encoding, metadata)
    messages: list = field(default_factory=list)   # (log_time, channel id, data)
    problem: str = ''                               # why reading stopped early, '' if it did not
    complete: bool = False                          # data-end record reached


def _read_str(buf, pos):
    (n,) = struct.unpack_from('<I', buf, pos)
    return buf[pos + 4:pos + 4 + n].decode('utf-8'), pos + 4 + n


def _read_map(buf, pos):
    (n,) = struct.unpack_from('<I', buf, pos)
    end, pos, out = pos + 4 + n, pos + 4, {}
    while pos < end:
        k, pos = _read_str(buf, pos)
        v, pos = _read_str(buf, pos)
        out[k] = v
    return out, end


def _parse_records(buf, out, nested):
    """Parse MCAP records in ``buf`` into ``out``; return (offset reached, problem)."""
    pos = 0
    while pos < len(buf):
        if len(buf) - pos < 9:
            return pos, f'{len(buf) - pos} stray bytes at the end'
        op = buf[pos]
        (length,) = struct.unpack_from('<Q', buf, pos + 1)
        body_start, body_end = pos + 9, pos + 9 + length
        if body_end > len(buf):
            return pos, f'record 0x{op:02x} cut off ({len(buf) - body_start} of {length} bytes)'
        body = buf[body_start:body_end]
        try:
            if op == OP_SCHEMA:
                (sid,) = struct.unpack_from('<H', body, 0)
                name, p = _read_str(body, 2)
                enc, p = _read_str(body, p)
                (n,) = struct.unpack_from('<I', body, p)
                out.schemas[sid] = (name, enc, body[p + 4:p + 4 + n].decode('utf-8'))
            elif op == OP_CHANNEL:
                cid, sid = struct.unpack_from('<HH', body, 0)
                topic, p = _read_str(body, 4)
                enc, p = _read_str(body, p)
                meta, _ = _read_map(body, p)
                out.channels[cid] = (topic, sid, enc, meta)
            elif op == OP_MESSAGE:
                cid, _, log_time, _ = struct.unpack_from('<HIQQ', body, 0)
                out.messages.append((log_time, cid, bytes(body[22:])))
            elif op == OP_CHUNK and not nested:
                _, _, size, crc = struct.unpack_from('<QQQI', body, 0)
                comp, p = _read_str(body, 28)
                (n,) = struct.unpack_from('<Q', body, p)
                data = body[p + 8:p + 8 + n]
                if comp == 'zstd':
                    from backports import zstd
                    data = zstd.decompress(data)
                elif comp == 'lz4':
                    from lz4.frame import decompress
                    data = decompress(data)
                elif comp:
                    return pos, f'chunk compression {comp!r} not supported'
                if len(data) != size or (crc and crc32(data) != crc):
                    return pos, f'chunk at byte {pos} fails its size/CRC check'
                _, problem = _parse_records(bytes(data), out, True)
                if problem:
                    return pos, f'chunk at byte {pos}: {problem}'
            elif op == OP_DATA_END and not nested:
                out.complete = True
                return body_end, ''
        except (struct.error, UnicodeDecodeError, ValueError) as exc:
            return pos, f'record 0x{op:02x} at byte {pos} is malformed ({exc})'
        pos = body_end
    return pos, ''


def salvage_mcap(path):
    """Read every complete, CRC-valid record of an MCAP file (truncated or not)."""
    path = Path(path)
    buf = path.read_bytes()
    out = Salvage()
    if not buf.startswith(MAGIC):
        raise BagError(f'{path}: not an MCAP file (bad magic)')
    if len(buf) < 9 + len(MAGIC) or buf[len(MAGIC)] != OP_HEADER:
        raise BagError(f'{path}: MCAP file too short to hold a header')
    (hlen,) = struct.unpack_from('<Q', buf, len(MAGIC) + 1)
    header = buf[len(MAGIC) + 9:len(MAGIC) + 9 + hlen]
    try:
        profile, _ = _read_str(header, 0)
    except (struct.error, UnicodeDecodeError):
        raise BagError(f'{path}: MCAP header cut off') from None
    if profile != 'ros2':
        raise BagError(f'{path}: MCAP profile is {profile!r}, not ros2')
    data_start = len(MAGIC) + 9 + hlen
    _, problem = _parse_records(buf[data_start:], out, False)
    out.problem = problem
    if not out.complete and not problem:
        out.problem = 'no data-end record (recording was not closed)'
    return out


@dataclass
class RepairReport:
    path: Path
    messages: int
    topics: int
    problem: str

    def __str__(self):
        what = f'{self.path}: {self.messages} messages on {self.topics} topics recovered'
        return what + (f' (stopped at: {self.problem})' if self.problem else '')


def repair(path):
    """Make a bag whole: rebuild its storage file's index/summary and ``metadata.yaml``.

    ``path`` is a bag directory (or its ``.mcap``/``.db3``). The original MCAP file is kept as
    ``<name>.mcap.orig``. Returns a :class:`RepairReport`.
    """
    path = Path(path)
    bag_dir = path if path.is_dir() else path.parent
    if not bag_dir.exists():
        raise BagError(f'{path}: no such file or directory')
    files = [path] if path.is_file() else _storage_files(bag_dir)
    if not files:
        raise BagError(f'{bag_dir}: no .mcap or .db3 file to repair')
    storage_file = files[0]
    if storage_file.suffix == '.db3':
        return _repair_sqlite(bag_dir, storage_file)
    return _repair_mcap(bag_dir, storage_file)


def _qos_list(text):
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def _repair_mcap(bag_dir, mcap):
    found = salvage_mcap(mcap)
    orig = mcap.with_name(mcap.name + '.orig')
    os.replace(mcap, orig)
    storage = McapStorage(mcap, fsync=True)
    topics = []
    for cid, (topic_name, sid, enc, meta) in sorted(found.channels.items()):
        name, _, text = found.schemas.get(sid, ('', '', ''))
        topic = Topic(cid, topic_name, name, text, meta.get('topic_type_hash', ''),
                      _qos_list(meta.get('offered_qos_profiles', '')), enc or 'cdr')
        storage.add_topic(topic)
        topics.append(topic)
    by_id = {t.id: t for t in topics}
    kept = 0
    for log_time, cid, data in sorted(found.messages, key=lambda m: m[0]):
        if cid not in by_id:
            continue
        storage.write(cid, log_time, data)
        by_id[cid].count += 1
        kept += 1
        if storage.pending() > 2**22:
            storage._close_chunk()
    times = [m[0] for m in found.messages if m[1] in by_id]
    meta = metadata_dict('mcap', mcap.name, topics, min(times, default=0),
                         max(times, default=0))
    storage.close(yaml.safe_dump(meta['rosbag2_bagfile_information'], sort_keys=False))
    write_metadata(bag_dir, meta)
    return RepairReport(bag_dir, kept, len(topics),
                        '' if found.complete else found.problem)


def _repair_sqlite(bag_dir, db3):
    try:
        conn = sqlite3.connect(str(db3))
        rows = conn.execute('SELECT id, name, type, serialization_format, '
                            'offered_qos_profiles, type_description_hash FROM topics').fetchall()
        counts = dict(conn.execute('SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id'))
        t0, t1 = conn.execute('SELECT MIN(timestamp), MAX(timestamp) FROM messages').fetchone()
        conn.close()
    except sqlite3.Error as exc:
        raise BagError(f'{db3}: not a readable rosbag2 sqlite3 file ({_reason(exc)})') from None
    topics = [Topic(i, n, t, '', h, _qos_list(q), f, counts.get(i, 0))
              for i, n, t, f, q, h in rows]
    write_metadata(bag_dir, metadata_dict('sqlite3', db3.name, topics, t0 or 0, t1 or 0))
    return RepairReport(bag_dir, sum(counts.values()), len(topics), '')
