"""Recovering a bag whose writer was killed: rebuild metadata.yaml from the sqlite3 database, like
`ros2 bag reindex`, and tell whether a bag was closed cleanly."""

from __future__ import annotations

import pathlib
import sqlite3
from io import StringIO

from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos
from ruamel.yaml import YAML

from airspring_integrator.bag.writer import BAG_VERSION, CUSTOM_TABLE


def _one_line(exc: BaseException, limit: int = 300) -> str:
    """An exception's message on one line (YAML and sqlite errors span several)."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _database(path: pathlib.Path) -> pathlib.Path:
    dbs = sorted(path.glob('*.db3'))
    if not dbs:
        if list(path.glob('*.mcap')):
            raise ValueError(f'bag {path} has no metadata.yaml: its mcap writer did not close, '
                             f'and an unclosed mcap bag cannot be recovered (record with sqlite3)')
        if (path / 'metadata.yaml').exists():
            raise ValueError(f'{path} is not a readable bag: it has a metadata.yaml but no .db3 '
                             'or .mcap file')
        raise ValueError(f'{path} is not a bag (no metadata.yaml, no .db3 file)')
    return dbs[0]


def _connect(db: pathlib.Path) -> sqlite3.Connection:
    try:
        conn = sqlite3.connect(f'file:{db}?mode=rw', uri=True, timeout=0.2)
        conn.execute('SELECT count(*) FROM messages').fetchone()
        return conn
    except sqlite3.DatabaseError as exc:
        raise ValueError(f'bag database {db} is unreadable: {_one_line(exc)}') from None


def reindex(path) -> pathlib.Path:
    """Rebuild metadata.yaml of an sqlite3 bag from its database (like `ros2 bag reindex`).

    Recovers what a killed writer committed (WAL replayed), including custom_data. The bag stays
    marked incomplete (`read_bag(...).complete` is False). Returns the metadata.yaml path.
    """
    path = pathlib.Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f'no bag directory {path}')
    db = _database(path)
    conn = _connect(db)
    try:
        # Replays and removes the WAL; a live writer holding the database makes this fail.
        mode = conn.execute('PRAGMA journal_mode=DELETE').fetchone()[0]
        if mode.lower() != 'delete':
            raise ValueError(f'bag {path} is still being written')
        topics = conn.execute(
            'SELECT topics.id, name, type, serialization_format, offered_qos_profiles, '
            'type_description_hash, count(messages.id) FROM topics LEFT JOIN messages '
            'ON topics.id = messages.topic_id GROUP BY topics.id ORDER BY topics.id').fetchall()
        count, start, end = conn.execute(
            'SELECT count(*), min(timestamp), max(timestamp) FROM messages').fetchone()
        custom = {}
        if conn.execute('SELECT count(*) FROM sqlite_master WHERE name = ?',
                        (CUSTOM_TABLE,)).fetchone()[0]:
            custom = dict(conn.execute(f'SELECT key, value FROM {CUSTOM_TABLE}').fetchall())
    except sqlite3.OperationalError as exc:
        raise ValueError(f'cannot reindex bag {path}: {_one_line(exc)}') from None
    finally:
        conn.close()
    start = start or 0
    duration = max(0, (end or 0) - start)
    info = {
        'version': BAG_VERSION,
        'storage_identifier': 'sqlite3',
        'relative_file_paths': [db.name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': name,
                    'type': type_name,
                    'serialization_format': fmt,
                    'offered_qos_profiles': dump_qos_v9(parse_qos(qos)),
                    'type_description_hash': digest,
                },
                'message_count': n,
            }
            for _, name, type_name, fmt, qos, digest, n in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'files': [{
            'path': db.name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': count,
        }],
        'custom_data': custom or None,
        'ros_distro': 'rosbags',
    }
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    text = StringIO()
    yaml.dump({'rosbag2_bagfile_information': info}, text)
    meta = path / 'metadata.yaml'
    tmp = meta.with_suffix('.yaml.tmp')
    tmp.write_text(text.getvalue(), 'utf8')
    tmp.replace(meta)
    return meta


def _closed_cleanly(path: pathlib.Path, storage: str) -> bool:
    """True when the writer closed the bag (its final metadata row is in the database)."""
    if storage != 'sqlite3':
        return True  # an unclosed mcap bag has no metadata.yaml and is rejected before this
    db = _database(path)
    try:
        conn = sqlite3.connect(f'file:{db}?mode=ro', uri=True, timeout=1.0)
        try:
            return conn.execute('SELECT count(*) FROM metadata').fetchone()[0] > 0
        finally:
            conn.close()
    except sqlite3.DatabaseError as exc:
        raise ValueError(f'bag database {db} is unreadable: {_one_line(exc)}') from None
