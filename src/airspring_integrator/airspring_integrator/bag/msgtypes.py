"""The message types of a bag: the installed airspring_msgs definitions registered in a rosbags
typestore, and QoS profiles as rosbag2 stores them (no rclpy here)."""

from __future__ import annotations

import functools
import pathlib
from typing import Any, Optional

from rosbags.interfaces import Nodetype, Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability
from rosbags.interfaces import QosTime
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from airspring_core import topology

MSG_PACKAGE = 'airspring_msgs'


@functools.lru_cache(maxsize=None)
def _installed_types(msg_dir: Optional[str] = None) -> dict:
    if msg_dir is None:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            msg_dir = str(pathlib.Path(get_package_share_directory(MSG_PACKAGE)) / 'msg')
        except PackageNotFoundError:
            raise FileNotFoundError(
                f'package {MSG_PACKAGE!r} is not installed (source the workspace)') from None
    files = sorted(pathlib.Path(msg_dir).glob('*.msg'))
    if not files:
        raise FileNotFoundError(f'no .msg files in {msg_dir}')
    types: dict = {}
    for path in files:
        types.update(get_types_from_msg(path.read_text(), f'{MSG_PACKAGE}/msg/{path.stem}'))
    return types


def _names(fielddef) -> set:
    """The message types a rosbags field definition refers to (nested arrays and sequences
    included)."""
    kind, detail = fielddef
    if kind == Nodetype.NAME:
        return {detail}
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _names(detail[0])
    return set()


def unresolved(store: Typestore, types) -> set:
    """`types` and every type their fields refer to, less those `store` defines."""
    missing, todo, seen = set(), list(types), set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if name not in store.fielddefs:
            missing.add(name)
            continue
        for _, fielddef in store.fielddefs[name][1]:
            todo.extend(_names(fielddef))
    return missing


@functools.lru_cache(maxsize=None)
def _package_type(name: str) -> dict:
    """The definition of 'pkg/msg/Type' from the installed package's share/pkg/msg/Type.msg."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    package, _, stem = name.split('/')
    try:
        path = pathlib.Path(get_package_share_directory(package)) / 'msg' / f'{stem}.msg'
        return get_types_from_msg(path.read_text(), name)
    except (PackageNotFoundError, OSError, TypesysError):
        raise FileNotFoundError(f'no installed definition of {name}') from None


# The types a test's bag holds that are not airspring_msgs' own (the test parameters' String)
OTHER_RECORDED_TYPES = tuple(sorted({t for _, t, _ in topology.RECORDED_TOPICS
                                     if not t.startswith(MSG_PACKAGE + '/')}))


def typestore(msg_dir: Optional[str] = None, full: bool = False) -> Typestore:
    """A rosbags typestore with the installed airspring_msgs types registered, and what a bag of
    a test holds besides (`OTHER_RECORDED_TYPES`).

    By default their installed .msg definitions, and those of the types they use, go into an
    empty store (rosbags' EMPTY store has builtin_interfaces' Time and Duration): the same
    definitions as the stock store's (tests/test_bag.py), without importing it (about 0.1 s of
    a process's start). With `full`, or when a type they use has no installed .msg, rosbags'
    stock ROS 2 Jazzy store with airspring_msgs registered.

    :param msg_dir: directory of .msg files; default: the installed airspring_msgs share/msg.
    """
    own = _installed_types(msg_dir)
    if not full:
        store = get_typestore(Stores.EMPTY)
        store.register(own)
        try:
            while missing := unresolved(store, [*own, *OTHER_RECORDED_TYPES]):
                found: dict = {}
                for name in missing:
                    found.update(_package_type(name))
                store.register(found)
            return store
        except FileNotFoundError:
            pass
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(own)
    return store


def to_qos(qos: Any) -> Qos:
    """A rosbags `Qos` from a rosbags `Qos` or an rclpy `QoSProfile` (duck-typed, no rclpy import).

    Infinite/default durations (0 ns in rclpy) are stored as rosbag2 writes them.
    """
    if isinstance(qos, Qos):
        return qos

    def time(duration) -> QosTime:
        ns = int(getattr(duration, 'nanoseconds', 0))
        if ns <= 0:
            return QosTime(0, 0)
        return QosTime(ns // 10**9, ns % 10**9)

    return Qos(
        history=QosHistory(int(qos.history.value)),
        depth=int(qos.depth),
        reliability=QosReliability(int(qos.reliability.value)),
        durability=QosDurability(int(qos.durability.value)),
        deadline=time(qos.deadline),
        lifespan=time(qos.lifespan),
        liveliness=QosLiveliness(int(qos.liveliness.value)),
        liveliness_lease_duration=time(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )
