"""The integrator ends once the recorder has committed its own last final status: another
node's final status (an abort from `airspring run` with no stamp, a hardware bridge's) does not
count, nor does an earlier one of its own."""

from airspring_integrator.integrator_node import FinalStatuses
from airspring_integrator.status_bytes import stamp_ns, status_stamp_ns


def test_only_the_nodes_own_last_final_status_counts():
    finals = FinalStatuses()
    finals.committed(0)  # airspring run's abort, committed before the integrator's own
    assert not finals.in_bag  # nothing of its own published yet
    finals.published(stamp_ns(1_797_000_000, 5))
    assert not finals.in_bag  # another node's final status is not this one
    finals.committed(stamp_ns(1_797_000_000, 6))  # a bridge's abort, a nanosecond later
    assert not finals.in_bag
    finals.committed(1_797_000_000_000_000_005)
    assert finals.in_bag
    finals.published(stamp_ns(1_797_000_001, 0))  # a second DONE: wait for that one too
    assert not finals.in_bag
    finals.committed(1_797_000_001_000_000_000)
    assert finals.in_bag


def test_the_stamp_read_from_the_bytes_is_the_deserialized_one():
    from airspring_msgs.msg import TestStatus
    from rclpy.serialization import serialize_message

    msg = TestStatus(state=TestStatus.STATE_DONE, step=200, reason='x' * 13)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_797_455_328, 999_999_999
    msg.header.frame_id = 'odd'
    data = serialize_message(msg)
    assert status_stamp_ns(data) == 1_797_455_328_999_999_999
