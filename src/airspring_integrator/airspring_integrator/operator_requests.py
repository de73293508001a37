"""An operator's requests to the integrator: start, pause, resume and abort a test; and to a
rig-side node: activate it.

`start_test` and `resume_test` let a test move, so with the test's secret the integrator takes
them only as an airspring_msgs/srv/OperatorRequest with the test's id, a fresh nonce and a tag
(airspring_core.interlock.OperatorRequests). `pause_test` and `abort_test` only halt it: they are
std_srvs/Trigger, which anyone on the domain may call, as anyone in a lab may press a stop. A
rig-side node's `activate` (`<node>/activate`: topology.ACTIVATE) releases a machine that was
held by deactivating the node: an OperatorRequest too.

`request` makes every request to them, and `call` sends one: `airspring operator ACTION` calls
`call`; the live view's buttons send `request`'s through clients of their own (`service_type`).
"""

import time
from typing import Optional, Tuple

from airspring_core import topology

# What each action calls: the integrator's service. ('activate' calls a node's: `node_service`.)
SERVICES = {'start': topology.START_TEST, 'pause': topology.PAUSE_TEST,
            'resume': topology.RESUME_TEST, 'abort': topology.ABORT_TEST}
ACTIONS = (*SERVICES, 'activate')


node_service = topology.node_service  # a rig-side node's activate, relative: 'fl/rig/activate'


def service_type(name: str):
    """The service type of service `name` (a topology name, or `node_service`'s)."""
    if topology.authorized(name):
        from airspring_msgs.srv import OperatorRequest
        return OperatorRequest
    from std_srvs.srv import Trigger
    return Trigger


def request(name: str, resolved: str, signer=None, nonce: Optional[int] = None):
    """The request for service `name`, resolved as `resolved` ('/resume_test'): for an
    authorized one, with the test's id, a nonce (this host's clock [ns], unless given) and the
    tag under `signer`'s secret (none without a signer: only an integrator without the secret
    takes it)."""
    cls = service_type(name)
    req = cls.Request()
    if topology.authorized(name):
        req.nonce = time.time_ns() if nonce is None else nonce
        if signer is not None:
            signer.sign(topology.OPERATOR_REQUEST_TYPE, resolved, req)
    return req


def call(node, name: str, signer=None, timeout: float = 10.0) -> Tuple[bool, str]:
    """Call service `name` (the integrator's, or `node_service`'s) from `node`, spinning it:
    (success, its message). Raises TimeoutError naming the service when nothing answers within
    `timeout` [s]."""
    import rclpy

    client = node.create_client(service_type(name), name)
    try:
        resolved = client.service_name
        if not client.wait_for_service(timeout_sec=timeout):
            who = 'node' if name.endswith(node_service('')) else 'integrator'
            raise TimeoutError(f'no {who} answers {resolved} within {timeout:g} s')
        future = client.call_async(request(name, resolved, signer))
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        if not future.done():
            raise TimeoutError(f'{resolved}: no answer within {timeout:g} s')
        result = future.result()
        return bool(result.success), result.message
    finally:
        node.destroy_client(client)
