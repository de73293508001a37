"""Reading a bag: every message deserialized with the bag's own embedded definitions, the test
parameters, and whether the writer closed it; or the serialized messages as stored."""

from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Iterable, Mapping, Optional, Sequence

from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.serde.errors import SerdeError
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from airspring_integrator.bag.msgtypes import _installed_types, unresolved
from airspring_integrator.bag.recovery import _closed_cleanly, _one_line, reindex
from airspring_integrator.bag.writer import KEY_TEST_PARAMETERS


@dataclasses.dataclass
class BagRecord:
    """Everything in one bag, deserialized.

    :ivar topics: topic -> [(receive time [ns], message)], in recorded order.
    :ivar types: topic -> 'pkg/msg/Type'.
    :ivar custom_data: the metadata's custom_data (str -> str).
    :ivar parameters: the test parameters (custom_data, else the last test_parameters message).
    :ivar complete: False when the writer did not close the bag (killed; recovered by reindex).
    :ivar storage: 'sqlite3' or 'mcap'.
    :ivar path: the bag directory it was read from.
    """

    topics: dict
    types: dict
    custom_data: dict
    parameters: dict
    complete: bool
    storage: str
    path: str = ''

    @property
    def message_count(self) -> int:
        return sum(len(v) for v in self.topics.values())

    def topic(self, name: str) -> list:
        """Messages of topic `name`, matched as stored or by its relative name in any namespace."""
        found = find_topic(self.topics, name)
        return self.topics[found] if found is not None else []


def find_topic(names: Iterable[str], name: str) -> Optional[str]:
    """The stored topic for `name`: exact, '/'+name, or '<namespace>/'+name; None if absent."""
    names = list(names)
    rel = name.lstrip('/')
    for candidate in names:
        if candidate == name or candidate == '/' + rel:
            return candidate
    for candidate in names:
        if candidate.endswith('/' + rel):
            return candidate
    return None


def _open(path) -> tuple:
    """Open a bag for reading (reindexing it if needed): (Reader, complete, storage)."""
    path = pathlib.Path(path)
    if not path.exists():
        raise FileNotFoundError(f'no bag at {path}')
    if not path.is_dir():
        raise ValueError(f'{path} is not a bag directory')
    if not (path / 'metadata.yaml').exists():
        reindex(path)
    storage = 'mcap' if list(path.glob('*.mcap')) else 'sqlite3'
    complete = _closed_cleanly(path, storage)
    reader = Reader(path)
    try:
        reader.open()
    except (ReaderError, KeyError, ValueError, OSError) as exc:
        raise ValueError(f'cannot read bag {path}: {_one_line(exc)}') from None
    return reader, complete, storage


def _reader_store(reader: Reader) -> Typestore:
    """A typestore with the bag's own embedded definitions. Those of an airspring bag define
    every type it holds, with their dependencies: they go into an empty store, which takes no
    import of rosbags' stock Jazzy store (about 0.1 s). A bag whose definitions leave a type
    undefined gets the Jazzy store and the installed airspring_msgs for the rest."""
    embedded: dict = {}
    for conn in reader.connections:
        if conn.msgdef.data and conn.msgdef.format == MessageDefinitionFormat.MSG:
            try:
                embedded.update(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            except TypesysError:  # (a definition rosbags cannot parse: the stock types may do)
                pass
    used = {c.msgtype for c in reader.connections}
    store = get_typestore(Stores.EMPTY)
    store.register(embedded)
    if not unresolved(store, used):
        return store
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({k: v for k, v in embedded.items() if k not in store.fielddefs})
    missing = used - set(store.fielddefs)
    if missing:
        store.register({k: v for k, v in _installed_types().items() if k in missing})
    return store


def _parameters(custom: Mapping[str, str], topics: Mapping[str, list]) -> dict:
    text = custom.get(KEY_TEST_PARAMETERS)
    if text is None:
        found = find_topic(topics, 'test_parameters')
        if found is not None and topics[found]:
            text = topics[found][-1][1].data
    if not text:
        return {}
    try:
        params = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f'test parameters in the bag are not valid JSON: {_one_line(exc)}') from None
    return params if isinstance(params, dict) else {'value': params}


class _BadMessage(ValueError):
    """A message of a bag that cannot be deserialized (its one-line reason names it)."""


def read_bag(path) -> BagRecord:
    """Read a whole bag: messages per topic in order, custom data, parameters, completeness.

    A bag whose writer was killed (no metadata.yaml) is reindexed first.
    :raises FileNotFoundError: no such path.
    :raises ValueError: not a bag, corrupt, or unreadable (one-line message).
    """
    reader, complete, storage = _open(path)
    try:
        store = _reader_store(reader)
        topics: dict = {c.topic: [] for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, timestamp, raw in reader.messages():
            try:
                msg = store.deserialize_cdr(raw, conn.msgtype)
            except SerdeError as exc:  # (a message whose bytes are not its type's)
                raise _BadMessage(f'cannot read bag {path}: its message on {conn.topic} at '
                                  f'{timestamp} ns is not a valid {conn.msgtype}: '
                                  f'{_one_line(exc)}') from None
            topics[conn.topic].append((timestamp, msg))
        custom = dict(reader.storage.metadata.custom or {})
    except _BadMessage:
        raise
    except (ReaderError, KeyError, IndexError, ValueError, AssertionError) as exc:
        raise ValueError(
            f'cannot read bag {path}: {type(exc).__name__}: {_one_line(exc)}') from None
    finally:
        reader.close()
    return BagRecord(topics=topics, types=types, custom_data=custom,
                     parameters=_parameters(custom, topics), complete=complete, storage=storage,
                     path=str(path))


def as_record(bag) -> BagRecord:
    """`bag` itself if it is a BagRecord (a bag read once, looked at several ways), else
    read_bag(bag)."""
    return bag if isinstance(bag, BagRecord) else read_bag(bag)


def read_raw(path, topics: Optional[Sequence[str]] = None) -> list:
    """Serialized messages of a bag in time order: [(topic, type, timestamp [ns], bytes)].

    :param topics: only these topics (matched like `find_topic`); None: all.
    """
    reader, _, _ = _open(path)
    try:
        conns = reader.connections
        if topics is not None:
            wanted = set()
            for name in topics:
                found = find_topic([c.topic for c in conns], name)
                if found is None:
                    raise ValueError(f'topic {name!r} is not in bag {path}')
                wanted.add(found)
            conns = [c for c in conns if c.topic in wanted]
        return [(c.topic, c.msgtype, t, bytes(raw))
                for c, t, raw in reader.messages(connections=conns)]
    except (ReaderError, KeyError, IndexError, AssertionError) as exc:
        raise ValueError(
            f'cannot read bag {path}: {type(exc).__name__}: {_one_line(exc)}') from None
    finally:
        reader.close()
