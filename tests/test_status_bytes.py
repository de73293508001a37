"""status_bytes reads the state and step of a serialized TestStatus as rclpy's deserializer
does, for every frame_id length (the step's alignment moves with it) and any step, and gives
None (deserialize instead) for what is not plain little-endian CDR."""

import pytest
from airspring_msgs.msg import TestStatus
from rclpy.serialization import deserialize_message, serialize_message

from airspring_integrator.status_bytes import peek, state_and_step


@pytest.mark.parametrize('frame', ['', 'a', 'ab', 'abc', 'abcd', 'x' * 7, 'y' * 8, 'z' * 19])
def test_state_and_step_are_the_deserialized_ones(frame):
    for state in (TestStatus.STATE_IDLE, TestStatus.STATE_RUNNING, TestStatus.STATE_ABORTED,
                  TestStatus.STATE_DONE):
        for step in (0, 1, 255, 256, 2**32 + 3, 2**64 - 1):
            msg = TestStatus(state=state, step=step, time=1.5, stroke=-0.01, force=3.0,
                             reason='why not' if state == TestStatus.STATE_ABORTED else '')
            msg.header.frame_id = frame
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1797422791, 371926879
            data = serialize_message(msg)
            back = deserialize_message(data, TestStatus)
            assert peek(data) == state_and_step(data) == (back.state, back.step) == \
                (state, step)


def test_other_encodings_and_short_bytes_give_none():
    data = serialize_message(TestStatus(state=TestStatus.STATE_RUNNING, step=9))
    assert peek(data) == (1, 9)
    assert peek(b'\x00\x00' + data[2:]) is None  # big-endian CDR
    assert peek(b'\x00\x07' + data[2:]) is None  # XCDR2
    assert peek(data[:20]) is None
    assert peek(b'') is None
    assert peek(data[:12] + b'\x00\x00\x00\x00' + data[16:]) is None  # no NUL


def _big_endian_status(state: int, step: int) -> bytes:
    """A TestStatus in big-endian plain CDR (encapsulation 0x0000), built field by field."""
    import struct
    out = bytearray(struct.pack('>iI', 5, 6) + struct.pack('>I', 2) + b'f\0')
    out += bytes([state])
    out += bytes(-len(out) % 8) + struct.pack('>Q', step) + struct.pack('>ddd', 1.0, 2.0, 3.0)
    out += struct.pack('>QQ', 0, 0) + struct.pack('>I', 3) + b'ab\0'
    out += bytes(-len(out) % 8) + struct.pack('>dd', 0.0, 0.0)
    return b'\x00\x00\x00\x00' + bytes(out)


def test_a_status_that_cannot_be_peeked_is_deserialized():
    data = _big_endian_status(TestStatus.STATE_ABORTED, 2**40 + 7)
    back = deserialize_message(data, TestStatus)
    assert (back.state, back.step, back.reason, back.header.frame_id) == (4, 2**40 + 7, 'ab',
                                                                          'f')
    assert peek(data) is None
    assert state_and_step(data) == (4, 2**40 + 7)
