"""Helpers for tests that talk to node processes over DDS from the test process."""

import contextlib
import time

import rclpy
from rclpy.node import Node


@contextlib.contextmanager
def ros_node(name: str):
    """An rclpy context and node in the test process, shut down afterwards."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node(name, context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def holds(status: list, reason: str) -> list:
    """The HOLDING statuses among `status` whose reason holds `reason` (a limit's name): a
    watchdog hold of a slow start ('no measurement for step 0') is another hold."""
    from airspring_msgs.msg import TestStatus
    return [m for m in status if m.state == TestStatus.STATE_HOLDING and reason in m.reason]


def spin_until(executor, predicate, timeout: float) -> bool:
    """Spin `executor` until `predicate()` is true or `timeout` [s] passes."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.05)
    return predicate()


@contextlib.contextmanager
def status_probe(name: str = 'probe'):
    """A `ros_node` that collects every TestStatus of the test: yields (node, executor, list)."""
    from airspring_msgs.msg import TestStatus

    from airspring_core import topology
    from airspring_ros import qos

    with ros_node(name) as (node, executor):
        status = []
        node.create_subscription(TestStatus, topology.STATUS, status.append, qos(topology.STATUS_QOS))
        yield node, executor, status
