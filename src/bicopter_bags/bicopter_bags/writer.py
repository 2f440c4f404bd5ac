"""Writing rosbag2 bags (ROS-free): a bag directory with ``metadata.yaml`` and one storage file.

- **MCAP** (default) is written with the ``mcap`` package's :class:`mcap.writer.Writer`
  (profile ``ros2``; schemas in ``ros2msg`` encoding with the full ``.msg`` text; channel
  metadata ``offered_qos_profiles`` and ``topic_type_hash``; the rosbag2 metadata record at
  close), as rosbag2's own MCAP storage writes it. Messages collect in the writer's chunk;
  :meth:`BagWriter.flush` ends the chunk and writes it with its message indexes, and hands an
  fsync to a background thread (a slow disk never stalls the caller). Between flushes the file is
  an *unfinished* MCAP: every flushed chunk is complete and CRC-checked, only the summary and
  footer are missing, which mcap's and rosbag2's readers (and :mod:`bicopter_bags.reader`) read
  by scanning, and which :func:`bicopter_bags.repair.repair` adds. Close writes the summary.
- **sqlite3**: rosbag2's schema (version 4 tables), one transaction per flush.

``metadata.yaml`` is rewritten atomically after every flush and at close. While a bag is
written its directory's lock is held (:mod:`bicopter_bags.lock`). A write that fails
(a full disk: ``ENOSPC``) raises ``OSError`` from :meth:`BagWriter.write` or
:meth:`BagWriter.flush`; :meth:`BagWriter.abandon` then cuts the file back to its last complete
flush and closes it, so everything flushed before stays readable.
"""

import os
from pathlib import Path
import sqlite3
import threading

from mcap.writer import CompressionType, Writer

from .errors import BagError
from .lock import BagLock
from .metadata import (LIBRARY, METADATA_VERSION, ROS_DISTRO, Topic, complete_qos,
                       metadata_dict, metadata_text, qos_yaml, write_metadata)

CHUNK_SIZE = 1 << 20  # bytes of messages after which a chunk is written even between flushes


class McapStorage:
    """The MCAP file of a bag, written by mcap's Writer; chunks reach the file at every flush."""

    def __init__(self, path, fsync=True):
        self.path = Path(path)
        self.file = open(self.path, 'xb')
        self.writer = Writer(self.file, chunk_size=CHUNK_SIZE, compression=CompressionType.NONE)
        self.writer.start(profile='ros2', library=LIBRARY)
        self.schemas = {}  # type name -> schema id
        self._syncer = _Syncer(self.file.fileno()) if fsync else None
        self.file.flush()
        self.complete_size = self.file.tell()  # the file up to here is whole (last flush)

    def add_topic(self, topic):
        """Register ``topic`` (:class:`~bicopter_bags.metadata.Topic`); return its channel id."""
        sid = self.schemas.get(topic.type)
        if sid is None:
            sid = self.schemas[topic.type] = self.writer.register_schema(
                name=topic.type, encoding='ros2msg', data=topic.definition.encode('utf-8'))
        return self.writer.register_channel(
            topic=topic.name, message_encoding=topic.serialization_format, schema_id=sid,
            metadata={'offered_qos_profiles': qos_yaml(topic.offered_qos),
                      'topic_type_hash': topic.type_hash})

    def write(self, topic_id, log_time, data, sequence=0):
        self.writer.add_message(channel_id=topic_id, log_time=log_time, data=bytes(data),
                                publish_time=log_time, sequence=sequence & 0xFFFFFFFF)

    def flush(self):
        """Write the pending chunk and its message indexes; start an fsync."""
        self.writer.flush()
        self.complete_size = self.file.tell()
        if self._syncer is not None:
            self._syncer.request()

    def close(self, metadata):
        """Write the rosbag2 metadata record, the summary and the footer; fsync; close."""
        self.writer.add_metadata('rosbag2', {'serialized_metadata': metadata})
        self.writer.finish()
        self.file.flush()
        self._stop_syncer()
        if self._syncer is not None:
            os.fsync(self.file.fileno())
        self.file.close()

    def abandon(self):
        """After a failed write: cut the file back to the last flush and close it (best effort)."""
        self._stop_syncer()
        try:
            self.file.truncate(self.complete_size)
        except (OSError, ValueError):
            pass
        try:
            self.file.close()  # may try to write what is buffered, and fail again
        except OSError:
            pass
        try:
            os.truncate(self.path, self.complete_size)
        except OSError:
            pass

    def _stop_syncer(self):
        if self._syncer is not None:
            self._syncer.stop()


class _Syncer:
    """fsyncs a file descriptor in a background thread whenever asked (requests coalesce)."""

    def __init__(self, fd):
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
                return  # the file is gone (closed), or the disk failed: nothing more to sync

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
        self.ids = 0

    def add_topic(self, topic):
        if topic.type not in self.types:
            self.types.add(topic.type)
            self.conn.execute('INSERT INTO message_definitions (topic_type, encoding, '
                              'encoded_message_definition, type_description_hash) '
                              'VALUES (?, ?, ?, ?)',
                              (topic.type, 'ros2msg', topic.definition, topic.type_hash))
        self.ids += 1
        self.conn.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)',
                          (self.ids, topic.name, topic.type, topic.serialization_format,
                           qos_yaml(topic.offered_qos), topic.type_hash))
        self.conn.commit()
        return self.ids

    def write(self, topic_id, log_time, data, sequence=0):
        self.conn.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                          (topic_id, log_time, bytes(data)))

    def flush(self):
        self.conn.commit()

    def close(self, metadata):
        self.conn.execute('INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                          (METADATA_VERSION, metadata))
        self.conn.commit()
        self.conn.close()

    def abandon(self):
        try:
            self.conn.rollback()
            self.conn.close()
        except sqlite3.Error:
            pass


STORAGES = {'mcap': ('.mcap', McapStorage), 'sqlite3': ('.db3', Sqlite3Storage)}


class BagWriter:
    """A rosbag2 bag directory being written: topics, messages, flushes, ``metadata.yaml``.

    ``path`` must not exist. Timestamps are integer nanoseconds (receive time on the recorder's
    clock). ``custom_data`` (str → str) goes into ``metadata.yaml`` at every flush. From creation
    to :meth:`close` (or :meth:`abandon`) the bag's lock is held in ``holder``'s name
    (:mod:`bicopter_bags.lock`), so ``bag repair`` and ``replay`` leave it alone. Not
    thread-safe: the caller serialises calls. An ``OSError`` (a full disk) propagates; call
    :meth:`abandon` then.
    """

    def __init__(self, path, storage='mcap', fsync=True, custom_data=None, holder='bag writer'):
        if storage not in STORAGES:
            raise BagError(f'{path}: unknown storage {storage!r} (mcap or sqlite3)')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already, not overwriting')
        self.path.mkdir(parents=True)
        self.lock = BagLock.acquire(self.path, holder)  # a new directory: nobody else holds it
        try:
            suffix, cls = STORAGES[storage]
            self.storage_id = storage
            self.file_name = self.path.name + suffix
            self.storage = cls(self.path / self.file_name, fsync=fsync)
            self.topics = {}
            self.custom_data = dict(custom_data or {})
            self.start_ns = None
            self.end_ns = None
            self.closed = False
            write_metadata(self.path, self.metadata())
        except BaseException:
            self.lock.release()
            raise

    def add_topic(self, name, type_name, definition, type_hash, offered_qos=()):
        """Register a topic; returns its :class:`Topic` (pass it to :meth:`write`)."""
        if name in self.topics:
            return self.topics[name]
        topic = Topic(0, name, type_name, definition, type_hash,
                      [complete_qos(q) for q in offered_qos])
        topic.id = self.storage.add_topic(topic)
        self.topics[name] = topic
        return topic

    def write(self, topic, timestamp_ns, data, sequence=0):
        """Add one message; ``sequence`` = the publisher's sequence number (0 = unknown)."""
        self.storage.write(topic.id, timestamp_ns, data, sequence)
        topic.count += 1
        self.start_ns = timestamp_ns if self.start_ns is None else min(self.start_ns,
                                                                       timestamp_ns)
        self.end_ns = timestamp_ns if self.end_ns is None else max(self.end_ns, timestamp_ns)

    def metadata(self):
        return metadata_dict(self.storage_id, self.file_name, list(self.topics.values()),
                             self.start_ns or 0, self.end_ns or 0, self.custom_data)

    def flush(self):
        """Put everything written so far in the file, then rewrite ``metadata.yaml``."""
        self.storage.flush()
        write_metadata(self.path, self.metadata())

    def close(self):
        """Finish the storage file and ``metadata.yaml``, then release the bag's lock."""
        if self.closed:
            return
        self.closed = True
        try:
            meta = self.metadata()
            self.storage.close(metadata_text(meta))
            write_metadata(self.path, meta)
        finally:
            self.lock.release()

    def abandon(self):
        """Stop after a failed write, keeping the file as of the last flush (nothing raises)."""
        if not self.closed:
            self.closed = True
            self.storage.abandon()
            self.lock.release()

    @property
    def message_count(self):
        return sum(t.count for t in self.topics.values())
