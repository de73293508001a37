"""Writing a test bag: rosbag2 format version 9 through `rosbags`, with a kill-safe sqlite3
storage (WAL mode, `synchronous=NORMAL`, commit when told to) and `custom_data` mirrored into a
table of its own so that `reindex` recovers it (see the package docstring)."""

from __future__ import annotations

import os
import pathlib
import sqlite3
import threading
from typing import Any, Mapping, Optional

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

from airspring_integrator.bag.msgtypes import to_qos, typestore

BAG_VERSION = 9
STORAGES = ('sqlite3', 'mcap')

# custom_data keys (values are strings, as rosbag2 requires).
KEY_TEST_PARAMETERS = 'test_parameters'
KEY_SOFTWARE_VERSION = 'software_version'

# Table of custom_data kept inside the sqlite3 database, so that reindex() recovers it.
CUSTOM_TABLE = 'airspring_custom_data'


class _WalFlusher:
    """Writes a WAL file's data to the disk every `PERIOD` seconds, on a thread of its own.

    In WAL mode with `synchronous=NORMAL` a commit writes no data to the disk; the checkpoint
    that sqlite runs inside a commit every 1,000 pages (about 280 steps of a test) first syncs
    the WAL, everything written since the last one, and the committing thread waits for it.
    Synced here beforehand, most of it is on the disk already when the checkpoint comes: 90
    against 111 µs of wall time a step (`python bench/bag_commit.py --rest-us 400`). The sync
    only moves data to the disk sooner: what a commit or a checkpoint guarantees, and when, is
    as without it.
    """

    PERIOD = 0.02  # [s] (read when a flusher starts)

    def __init__(self, wal: pathlib.Path) -> None:
        self._fd = os.open(wal, os.O_RDONLY | os.O_CLOEXEC)
        self._stop = threading.Event()
        self.syncs = 0
        self._thread = threading.Thread(target=self._run, args=(self.PERIOD,), daemon=True,
                                        name=f'wal-flush {wal}')
        self._thread.start()

    def _run(self, period: float) -> None:
        while not self._stop.wait(period):
            try:
                os.fdatasync(self._fd)  # (the GIL released meanwhile)
            except OSError:
                return  # the commit's own checkpoint syncs as without this thread
            self.syncs += 1

    @property
    def running(self) -> bool:
        return self._fd is not None

    def stop(self) -> None:
        """Stop the thread and close the file; idempotent."""
        if self._fd is None:
            return
        self._stop.set()
        self._thread.join()
        os.close(self._fd)
        self._fd = None


class _KillSafeSqlite3Writer(Sqlite3Writer):
    """rosbags' sqlite3 storage in a WAL-mode database, committing when told to."""

    def __init__(self, path: pathlib.Path, compression) -> None:
        super().__init__(path, compression)
        self.flusher = None
        mode = self.conn.execute('PRAGMA journal_mode=WAL').fetchone()[0]
        # NORMAL in WAL mode: a process crash loses nothing committed; a power cut may lose the
        # last commits but never corrupts the database.
        self.conn.execute('PRAGMA synchronous=NORMAL')
        self.conn.execute(
            f'CREATE TABLE {CUSTOM_TABLE}(key TEXT PRIMARY KEY, value TEXT NOT NULL)')
        self.conn.commit()
        if str(mode).lower() == 'wal':  # (a file system without WAL keeps sqlite's journal)
            self.flusher = _WalFlusher(self.path.with_name(self.path.name + '-wal'))

    def add_connection(self, connection, offered_qos_profiles: str) -> None:
        super().add_connection(connection, offered_qos_profiles)
        self.conn.commit()

    INSERT = 'INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)'

    def commit(self, rows=()) -> None:
        """Insert `rows` ((topic id, timestamp, data) each) and commit them with everything
        before, in one transaction; on an error nothing of `rows` stays."""
        if rows:
            try:
                self.cursor.executemany(self.INSERT, rows)
            except BaseException:
                self.conn.rollback()
                raise
        self.conn.commit()

    def set_custom_data(self, key: str, value: str) -> None:
        self.conn.execute(f'INSERT OR REPLACE INTO {CUSTOM_TABLE} VALUES(?, ?)', (key, value))
        self.conn.commit()

    def _stop_flusher(self) -> None:
        if self.flusher is not None:
            self.flusher.stop()

    def close(self, version: int, metadata: str) -> None:
        """Write the metadata row, and leave a single .db3 file. A close that failed (a reader
        holding the database) may be tried again: each try replaces the row."""
        self._stop_flusher()
        try:
            self.cursor.execute('DELETE FROM metadata')
            self.cursor.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                                (version, metadata))
            self.conn.commit()
        except BaseException:
            self.conn.rollback()
            raise
        self.conn.execute('PRAGMA optimize')
        # Back to a plain rollback-journal file: checkpoints the WAL and removes -wal/-shm, so
        # the closed bag is a single .db3 as rosbag2 writes it.
        self.conn.execute('PRAGMA journal_mode=DELETE')
        self.conn.close()

    def abort(self) -> None:
        self._stop_flusher()
        super().abort()


class _Writer(Writer):
    STORAGE_PLUGINS = {
        StoragePlugin.SQLITE3: _KillSafeSqlite3Writer,
        StoragePlugin.MCAP: McapWriter,
    }


class BagWriter:
    """One test bag being written: connections are added on first use of a topic.

    :param path: bag directory to create; must not exist (like `ros2 bag record -o`).
    :param storage: 'sqlite3' (default, kill-safe) or 'mcap' (complete only when closed).
    :param custom_data: str -> str pairs for the metadata's custom_data (e.g. test parameters).
    """

    def __init__(self, path, storage: str = 'sqlite3',
                 custom_data: Optional[Mapping[str, str]] = None):
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {", ".join(STORAGES)}, not {storage!r}')
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise FileExistsError(f'bag {self.path} exists already; choose a new output path')
        self.storage = storage
        self._typestore, self._full = typestore(), False
        self._writer = _Writer(self.path, version=BAG_VERSION,
                               storage_plugin=StoragePlugin[storage.upper()])
        try:
            self._writer.open()
        except WriterError as exc:
            raise FileExistsError(str(exc)) from None
        self._connections: dict = {}
        # sqlite3: the messages written since the last commit, (topic id, timestamp, data),
        # inserted together by the next commit (one executemany; a killed writer loses them
        # as it would lose inserted rows not committed); None for mcap
        self._rows = [] if isinstance(self._writer.storage, _KillSafeSqlite3Writer) else None
        self.message_count = 0
        self.committed_count = 0
        try:
            for key, value in (custom_data or {}).items():
                self.set_custom_data(key, value)
        except BaseException:
            self._writer.abort()  # (the database stays, as a bag without metadata)
            raise

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one custom_data entry (strings only); persisted at once with sqlite3."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f'custom_data must map str to str, got {key!r}: {value!r}')
        self._writer.set_custom_data(key, value)
        storage = self._writer.storage
        if isinstance(storage, _KillSafeSqlite3Writer):
            storage.set_custom_data(key, value)

    def write(self, topic: str, type_name: str, qos: Any, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message.

        :param topic: topic name as stored (absolute, like rosbag2: '/displacement_command').
        :param type_name: 'pkg/msg/Type'.
        :param qos: offered QoS (rosbags `Qos` or rclpy `QoSProfile`), used on first use only.
        :param timestamp_ns: receive time [ns since the epoch].
        :param data: CDR bytes exactly as received.
        """
        key = (topic, type_name)
        connection = self._connections.get(key)
        if connection is None:
            if type_name not in self._typestore.fielddefs and not self._full:
                self._typestore, self._full = typestore(full=True), True  # the stock types
            try:
                connection = self._writer.add_connection(
                    topic, type_name, typestore=self._typestore,
                    offered_qos_profiles=[to_qos(qos)])
            except KeyError:
                raise ValueError(f'unknown message type {type_name!r}') from None
            self._connections[key] = connection
        if self._rows is None:
            self._writer.write(connection, int(timestamp_ns), bytes(data))
        else:
            self._rows.append((connection.id, int(timestamp_ns), bytes(data)))
        self.message_count += 1

    def commit(self) -> None:
        """Make every message written so far durable (sqlite3; a no-op for mcap, which is
        complete only when closed). A killed writer leaves exactly the committed messages.
        On a write error (sqlite3.Error, OSError) the messages since the last commit are
        dropped, and the error is raised."""
        storage = self._writer.storage
        if isinstance(storage, _KillSafeSqlite3Writer):
            rows, self._rows = self._rows, []
            try:
                storage.commit(rows)  # (on any error nothing of `rows` is in the database)
            except (sqlite3.Error, OSError):
                raise  # dropped: the recorder stops recording
            except BaseException:
                self._rows = rows + self._rows  # interrupted (Ctrl-C): close() commits them
                raise
            self._counted(rows)
        self.committed_count = self.message_count

    def _counted(self, rows) -> None:
        """Count committed `rows` in the metadata (per topic, first and last timestamp), as
        rosbags' own write does."""
        if not rows:
            return
        writer = self._writer
        counts = writer.counts
        for topic_id, _, _ in rows:
            counts[topic_id] += 1
        stamps = [row[1] for row in rows]
        writer.min_timestamp = min(writer.min_timestamp, *stamps)
        writer.max_timestamp = max(writer.max_timestamp, *stamps)

    def close(self) -> None:
        """Commit what is written, write the index and metadata.yaml; idempotent."""
        if self._writer.storage is not None:
            try:
                if self._rows:
                    self.commit()
            finally:
                self._writer.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
