"""The state, step and stamp of a serialized TestStatus, read from its CDR bytes without building
the message (the recorder and `airspring run`'s monitor take every step's status).

TestStatus starts with std_msgs/Header (stamp: int32 sec, uint32 nanosec; string frame_id:
uint32 length with its NUL, then the characters), then uint8 state, then uint64 step aligned
to 8 bytes from the start of the payload (plain CDR, little-endian: encapsulation 0x0001, as
rmw_fastrtps writes). `peek` gives None for any other encoding, or bytes too short for it;
`state_and_step` then deserializes the message.
"""

import struct
from typing import Optional, Tuple

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: int32 sec, uint32 nanosec


def peek(data: bytes) -> Optional[Tuple[int, int]]:
    """(state, step) of a serialized TestStatus, or None when it is not plain CDR LE."""
    if len(data) < 16 or data[:2] != _CDR_LE:
        return None
    n = _U32.unpack_from(data, 12)[0]  # frame_id's length, its NUL included
    state_at = 4 + 12 + n  # 4 bytes of encapsulation, then the payload
    step_at = 4 + ((12 + n + 1 + 7) & ~7)
    if n < 1 or step_at + 8 > len(data) or data[state_at - 1] != 0:
        return None  # not a NUL-terminated frame_id: not this layout
    return data[state_at], _U64.unpack_from(data, step_at)[0]


def state_and_step(data: bytes) -> Tuple[int, int]:
    """(state, step) of a serialized TestStatus: read from its bytes, else deserialized."""
    found = peek(data)
    if found is None:
        status = _deserialized(data)
        found = status.state, status.step
    return found


def _deserialized(data: bytes):
    """The TestStatus itself, for bytes not in the layout read here."""
    from airspring_msgs.msg import TestStatus
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, TestStatus)


def stamp_ns(sec: int, nanosec: int) -> int:
    """A header stamp as one integer [ns] (what recorder/final carries)."""
    return sec * 1_000_000_000 + nanosec


def status_stamp_ns(data: bytes) -> int:
    """The header stamp [ns] of a serialized TestStatus: read from its bytes, else deserialized."""
    if len(data) >= 12 and data[:2] == _CDR_LE:
        return stamp_ns(*_STAMP.unpack_from(data, 4))
    stamp = _deserialized(data).header.stamp
    return stamp_ns(stamp.sec, stamp.nanosec)
