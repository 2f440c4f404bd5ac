"""Reading rosbag2 bags (ROS-free): topics, counts and messages of MCAP and sqlite3 bags.

:func:`open_bag` takes a bag directory or a bare ``.mcap`` / ``.db3`` file and gives a
:class:`Bag`. Counts and times come from the **storage file**, never from ``metadata.yaml`` alone
(which lags the file when a recorder was killed between writing a chunk and the metadata):

- a finished MCAP file: its summary (statistics, channels, schemas) via mcap's seeking reader;
- an **unfinished** MCAP file (a recorder killed, or a disk that filled up): every complete
  chunk, read in order by mcap's stream reader until the file ends; a torn last record is left
  out. Messages are then sorted in memory (:func:`bicopter_bags.repair.repair` writes the
  summary, after which reading is indexed again);
- sqlite3: rosbag2's tables, with SQL.

Every problem a user can cause (missing path, foreign file, corrupt data, a bag directory's
``metadata.yaml`` that cannot be used) raises :class:`~bicopter_bags.errors.BagError` with one
line naming the file. Beside a storage file given on its own, ``metadata.yaml`` is optional.
"""

from contextlib import contextmanager
from dataclasses import dataclass, field
import os
from pathlib import Path
import sqlite3
import struct

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Header, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from .errors import BagError, reason
from .metadata import MetadataError, qos_list, read_metadata

MCAP_MAGIC = b'\x89MCAP0\r\n'
STORAGE_SUFFIXES = ('.mcap', '.db3')


@dataclass
class Connection:
    """One topic of a bag: name, type, the ``.msg`` definition text and the offered QoS."""

    id: int
    topic: str
    msgtype: str
    msgdef: str
    serialization_format: str
    offered_qos: list       # dicts as in metadata.yaml
    msgcount: int = 0


@dataclass
class Bag:
    """What is in a bag. Times are integer ns of the recording clock (receive times)."""

    path: Path
    storage: str                       # 'mcap' | 'sqlite3'
    files: list                        # storage file paths
    connections: list                  # [Connection]
    start_ns: int = 0
    end_ns: int = 0
    finished: bool = True              # False: an MCAP file without summary (read by scanning)
    problem: str = ''                  # why a scan stopped before the end of the file
    metadata: dict = field(default_factory=dict)   # metadata.yaml (may lag the file)
    _messages: list = None             # an unfinished MCAP's messages, sorted

    @property
    def message_count(self):
        return sum(c.msgcount for c in self.connections)

    @property
    def ros_distro(self):
        return self.metadata.get('ros_distro', '')

    @property
    def custom_data(self):
        value = self.metadata.get('custom_data')
        return value if isinstance(value, dict) else {}

    def messages(self, connections=None):
        """``(connection, timestamp ns, raw bytes)`` in time order."""
        wanted = {c.id for c in (self.connections if connections is None else connections)}
        by_id = {c.id: c for c in self.connections}
        if self.storage == 'sqlite3':
            yield from _sqlite_messages(self.files[0], wanted, by_id)
        elif self._messages is not None:
            for cid, t, data in self._messages:
                if cid in wanted:
                    yield by_id[cid], t, data
            if self.problem:  # corrupt, not merely cut short: say so after the intact part
                raise McapError(self.problem)
        else:
            yield from _mcap_messages(self.files[0], wanted, by_id)


def storage_files(bag_dir):
    """The ``.mcap`` / ``.db3`` files of a bag directory, sorted."""
    return sorted(p for p in Path(bag_dir).iterdir() if p.suffix in STORAGE_SUFFIXES)


@contextmanager
def open_bag(path):
    """A :class:`Bag` for a bag directory or a bare ``.mcap``/``.db3`` file.

    Raises :class:`BagError` with one line naming the file for anything wrong with it.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such file or directory')
    if path.is_dir():
        files = storage_files(path)
        if not (path / 'metadata.yaml').exists():
            raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml' +
                           (f'; has {", ".join(f.name for f in files)}: try '
                            f'`bicopter bag repair {path}`)' if files else ')'))
        if not files:
            raise BagError(f'{path}: no .mcap or .db3 file in the bag directory')
        try:
            metadata = read_metadata(path)
        except MetadataError as exc:
            raise BagError(f'{path / "metadata.yaml"}: {exc}; `bicopter bag repair {path}` '
                           'rewrites it from the storage file') from None
    elif path.suffix in STORAGE_SUFFIXES:
        files, metadata = [path], _metadata_beside(path)
    else:
        raise BagError(f'{path}: not a bag (expected a bag directory, .mcap or .db3)')
    if files[0].suffix == '.db3':
        bag = _open_sqlite(path, files, metadata)
    else:
        bag = _open_mcap(path, files, metadata)
    yield bag


def _metadata_beside(storage_file):
    """The ``metadata.yaml`` next to a storage file given on its own: optional, so one that
    cannot be used is left out (the directory need not be the file's bag)."""
    try:
        return read_metadata(storage_file.parent)
    except MetadataError:
        return {}


def iter_messages(bag, topics=None):
    """``(connection, timestamp_ns, raw bytes)`` in time order; BagError on corrupt data."""
    conns = [c for c in bag.connections if topics is None or c.topic in topics]
    try:
        yield from bag.messages(conns)
    except (McapError, CRCValidationError, OSError, ValueError, struct.error,
            sqlite3.Error) as exc:
        raise BagError(f'{bag.path}: corrupt data ({reason(exc)}); '
                       f'`bicopter bag repair {bag.path}` keeps what is intact') from None


def check_topics(bag, names):
    """Raise :class:`BagError` listing the bag's topics if any of ``names`` is not in it."""
    have = sorted({c.topic for c in bag.connections})
    missing = [n for n in names if n not in have]
    if missing:
        cut = '' if bag.finished else ' (a truncated or unfinished file: only its complete ' \
                                      'chunks count)'
        raise BagError(f'{bag.path}: no topic {", ".join(missing)} in the bag{cut}; topics: '
                       f'{", ".join(have) or "none"}')


# --- MCAP ----------------------------------------------------------------------------------------

def _connection(channel, schema):
    meta = channel.metadata or {}
    return Connection(channel.id, channel.topic, schema.name if schema else '',
                      schema.data.decode('utf-8', 'replace') if schema else '',
                      channel.message_encoding, qos_list(meta.get('offered_qos_profiles', '')))


def _check_mcap_start(path, f):
    """Check the magic and the ros2 header; return where the header ends (bytes)."""
    head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise BagError(f'{path}: not a ROS 2 MCAP file (File magic is invalid)')
    try:
        header = next(StreamReader(f, skip_magic=True).records)
    except (McapError, EndOfFile, struct.error, StopIteration, ValueError):
        raise BagError(f'{path}: MCAP header cut off') from None
    if not isinstance(header, Header):
        raise BagError(f'{path}: MCAP file does not start with a header record')
    if header.profile != 'ros2':
        raise BagError(f'{path}: not a ROS 2 MCAP file (profile is {header.profile!r})')
    header_end = f.tell()
    f.seek(0)
    return header_end


def _open_mcap(path, files, metadata):
    mcap = files[0]
    try:
        f = open(mcap, 'rb')
    except OSError as exc:
        raise BagError(f'{mcap}: {reason(exc)}') from None
    with f:
        header_end = _check_mcap_start(mcap, f)
        summary = _summary(f)
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            conns = []
            for cid, channel in sorted(summary.channels.items()):
                conn = _connection(channel, summary.schemas.get(channel.schema_id))
                conn.msgcount = stats.channel_message_counts.get(cid, 0)
                conns.append(conn)
            return Bag(path, 'mcap', files, conns, stats.message_start_time,
                       stats.message_end_time, metadata=metadata)
        return _scan_mcap(path, files, metadata, f, header_end)


def _summary(f):
    """The summary of a finished MCAP file, or None when it has none (unfinished)."""
    try:
        return SeekingReader(f, validate_crcs=True).get_summary()
    except (McapError, EndOfFile, struct.error, ValueError, OSError):
        return None
    finally:
        f.seek(0)


def _scan_mcap(path, files, metadata, f, header_end):
    """Read an unfinished MCAP file record by record up to its first incomplete one (a file
    that holds only its header is a recording that has not flushed yet: an empty bag)."""
    schemas, channels, messages, problem = {}, {}, [], ''
    try:
        for record in StreamReader(f, validate_crcs=True).records:
            if isinstance(record, Message):
                messages.append((record.channel_id, record.log_time, record.data))
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Schema):
                schemas[record.id] = record
    except EndOfFile:
        problem = ''  # the file ends inside (or right after) a record: the unflushed rest
    except (McapError, CRCValidationError, struct.error, ValueError) as exc:
        problem = reason(exc)
    if not channels and os.path.getsize(f.name) > header_end:
        raise BagError(f'{path}: truncated or unfinished MCAP file with no complete chunk' +
                       (f' ({problem})' if problem else '') +
                       f'; nothing to read (`bicopter bag repair {path}` says what is there)')
    conns = {cid: _connection(ch, schemas.get(ch.schema_id)) for cid, ch in channels.items()}
    messages = [m for m in messages if m[0] in conns]
    messages.sort(key=lambda m: m[1])
    for cid, _, _ in messages:
        conns[cid].msgcount += 1
    return Bag(path, 'mcap', files, [conns[c] for c in sorted(conns)],
               messages[0][1] if messages else 0, messages[-1][1] if messages else 0,
               finished=False, problem=problem, metadata=metadata, _messages=messages)


def _mcap_messages(mcap, wanted, by_id):
    with open(mcap, 'rb') as f:
        reader = SeekingReader(f, validate_crcs=True)
        for _, channel, message in reader.iter_messages(log_time_order=True):
            if channel.id in wanted:
                yield by_id[channel.id], message.log_time, message.data


# --- sqlite3 -------------------------------------------------------------------------------------

def _sqlite_connect(db3):
    try:
        conn = sqlite3.connect(f'file:{db3}?mode=ro', uri=True)
        conn.execute('SELECT 1 FROM sqlite_master').fetchall()
        return conn
    except sqlite3.Error as exc:
        raise BagError(f'{db3}: not a sqlite3 bag ({reason(exc)})') from None


def _open_sqlite(path, files, metadata):
    db3 = files[0]
    db = _sqlite_connect(db3)
    try:
        cols = [r[1] for r in db.execute('PRAGMA table_info(topics)')]
        if not cols:
            raise BagError(f'{db3}: not a rosbag2 sqlite3 bag (no topics table)')
        defs = {}
        if db.execute("SELECT name FROM sqlite_master WHERE name='message_definitions'").fetchone():
            defs = dict(db.execute('SELECT topic_type, encoded_message_definition '
                                   'FROM message_definitions'))
        counts = dict(db.execute('SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id'))
        t0, t1 = db.execute('SELECT MIN(timestamp), MAX(timestamp) FROM messages').fetchone()
        conns = []
        for row in db.execute('SELECT * FROM topics ORDER BY id'):
            r = dict(zip(cols, row))
            conns.append(Connection(r['id'], r['name'], r['type'], defs.get(r['type'], ''),
                                    r.get('serialization_format', 'cdr'),
                                    qos_list(r.get('offered_qos_profiles', '')),
                                    counts.get(r['id'], 0)))
    except sqlite3.Error as exc:
        raise BagError(f'{db3}: not a readable rosbag2 sqlite3 bag ({reason(exc)})') from None
    finally:
        db.close()
    return Bag(path, 'sqlite3', files, conns, t0 or 0, t1 or 0, metadata=metadata)


def _sqlite_messages(db3, wanted, by_id):
    db = _sqlite_connect(db3)
    try:
        for topic_id, t, data in db.execute('SELECT topic_id, timestamp, data FROM messages '
                                            'ORDER BY timestamp, id'):
            if topic_id in wanted:
                yield by_id[topic_id], t, data
    finally:
        db.close()


# --- decoding ------------------------------------------------------------------------------------

def deserializer(bag):
    """``f(raw, connection) -> message`` (rosbags types) for the bag's embedded definitions."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    for conn in bag.connections:
        if conn.msgtype not in store.fielddefs and conn.msgdef:
            try:
                store.register(_types_from_msgdef(conn.msgtype, conn.msgdef, get_types_from_msg))
            except Exception as exc:  # a definition we cannot parse is that bag's problem
                raise BagError(f'{bag.path}: cannot read the definition of '
                               f'{conn.msgtype} ({reason(exc)})') from None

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
            raise BagError(f'{bag.path}: a {conn.topic} message does not decode as '
                           f'{conn.msgtype} ({reason(exc)})') from None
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
