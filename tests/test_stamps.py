"""The nodes' header stamps (airspring_ros.header_stamp, now_ns): the node's ROS clock, read
through time.time_ns() when that clock is the system clock, and the simulated clock's own reading
when simulated time is on (use_sim_time and /clock)."""

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock

import airspring_ros
from rostest import ros_node, spin_until


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_a_stamp_is_the_nodes_system_clock_between_two_of_its_own_readings():
    with ros_node('stamps') as (node, _):
        clock = node.get_clock()
        for _ in range(100):
            before = clock.now().nanoseconds
            stamp = airspring_ros.header_stamp(clock)
            after = clock.now().nanoseconds
            assert before <= ns(stamp) <= after
            assert 0 <= stamp.nanosec < 1_000_000_000
        assert before > 1_600_000_000 * 10**9  # wall-clock time, not a monotonic count


def test_with_simulated_time_a_stamp_is_the_simulated_clock():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('stamps_sim', context=context,
                parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, True)])
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10))
        simulated = Clock()
        simulated.clock.sec, simulated.clock.nanosec = 12, 345_000_000

        def seen() -> bool:
            pub.publish(simulated)
            return node.get_clock().now().nanoseconds == 12_345_000_000
        assert spin_until(executor, seen, 10.0)
        assert airspring_ros.now_ns(node.get_clock()) == 12_345_000_000
        stamp = airspring_ros.header_stamp(node.get_clock())
        assert (stamp.sec, stamp.nanosec) == (12, 345_000_000)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
