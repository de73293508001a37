"""Helpers for tests that talk to node processes over DDS from the test process."""

import contextlib
import time

import rclpy
from rclpy.node import Node


@contextlib.contextmanager
def ros_node(name: str, domain_id=None):
    """An rclpy context and node in the test process (on ROS domain `domain_id`, else the
    environment's), shut down afterwards."""
    context = rclpy.Context()
    rclpy.init(context=context, **({} if domain_id is None else {'domain_id': int(domain_id)}))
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


def match_reports(node) -> dict:
    """The last endpoint report (topology.MATCHED) of each node of the graph, by its name
    ('rig', 'fl/rig'): a dict the probe `node` keeps up to date. Only a node itself knows what
    its writer has matched: the probe seeing a node's writer (`count_publishers`) does not mean
    that writer has matched the probe's reader, and a volatile writer's messages before that
    never reach it."""
    import json

    from std_msgs.msg import String

    from airspring_core import topology
    from airspring_ros import qos

    reports = {}

    def keep(msg):
        report = json.loads(msg.data)
        reports[report['node']] = report
    node.create_subscription(String, topology.MATCHED, keep,
                             qos(topology.MATCH_REPORT.reader_qos))
    return reports


def matched(reports: dict, node: str, topic: str, side: str = 'publishes') -> int:
    """The fewest readers that any of `node`'s writers on `topic` (fully qualified) has matched
    by its last report (`match_reports`), or with side 'subscribes' the fewest writers any of
    its readers has; 0 before it reports one."""
    counts = reports.get(node, {}).get(side, {}).get(topic)
    return min(counts) if counts else 0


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


def call(executor, client, request, timeout: float = 20.0, resend: float = None):
    """The response to `request` on `client`, spinning `executor` for at most `timeout` [s];
    AssertionError without one. With `resend` [s], an idempotent request is sent again each
    `resend` seconds until it is answered: a server takes a request as soon as it has matched
    the client's request writer, but answers it only if its response writer has matched the
    client's response reader within 100 ms (rmw_fastrtps), and that can lag under load, so
    the first response may be lost."""
    deadline = time.monotonic() + timeout
    futures = []
    while time.monotonic() < deadline:
        futures.append(client.call_async(request))
        until = deadline if resend is None else min(deadline, time.monotonic() + resend)
        if spin_until(executor, lambda: any(f.done() for f in futures),
                      until - time.monotonic()):
            return next(f for f in futures if f.done()).result()
    raise AssertionError(f'{client.srv_name}: no response in {timeout} s '
                         f'({len(futures)} requests sent)')


def lifecycle(node, executor, name: str):
    """(transition(id) -> success, state() -> id): lifecycle_msgs clients of node `name`, once
    both of its services answer. GetState is idempotent and is re-sent until answered; a
    transition is not, so the change_state path is proven first by a ChangeState with a label
    that names no transition (answered with success false, and nothing changes)."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    change = node.create_client(ChangeState, f'{name}/change_state')
    get = node.create_client(GetState, f'{name}/get_state')
    assert change.wait_for_service(timeout_sec=20.0) and get.wait_for_service(timeout_sec=5.0)
    probe = ChangeState.Request(transition=Transition(label='no such transition'))
    assert not call(executor, change, probe, resend=2.0).success

    def transition(tid: int) -> bool:
        return call(executor, change, ChangeState.Request(transition=Transition(id=tid))).success

    def state() -> int:
        return call(executor, get, GetState.Request(), resend=2.0).current_state.id
    return transition, state
