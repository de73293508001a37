"""With the test's secret, a rig-side node is activated only by itself (its autostart) or by an
operator's tagged request to its `~/activate` service (`airspring operator activate --node`):
a lifecycle ChangeState 'activate' from anyone else on the ROS domain is refused, so a machine
held by deactivating its node stays held. Deactivating stays open to anyone, as a stop does.

The sim rig and the hardware bridge's rig (against the Modbus device simulator) run in their
own processes with the test's secret; the probe drives their real lifecycle_msgs services.
"""

import subprocess

import pytest
from airspring_msgs.msg import LimitEvent
from lifecycle_msgs.msg import State, Transition

from airspring_core import topology
from airspring_integrator import operator_requests as ops
from airspring_integrator import run
from airspring_integrator.processes import executable
from airspring_ros import qos
from rostest import call, lifecycle, ros_node, spin_until
from test_hw_bridge import DeviceSim
from test_rig_interlock import (command, command_publishers, secret, setpoint,  # noqa: F401
                                start_bridges, start_nodes, stop_nodes)


def operator(*args, cwd):
    return subprocess.run([str(executable('airspring_integrator', 'airspring')), 'operator',
                           *args], capture_output=True, text=True, timeout=60, cwd=cwd)


def held_until_the_operator_activates(node, ex, tmp_path, signer, path, log, name='rig',
                                      hold=lambda: None):
    """Deactivate `name` (anyone may), refuse a ChangeState activate and the stranger's
    requests, activate it with `airspring operator activate`, refuse a replayed request.

    :param log: the node's log file
    :param hold: the machine's hold coil as last written (None: no machine)
    """
    transition, state = lifecycle(node, ex, name)
    # its own autostart, with the secret (the bridge's, once it has connected to the device)
    assert spin_until(ex, lambda: state() == State.PRIMARY_STATE_ACTIVE, 30.0)
    assert hold() in (None, False)
    assert transition(Transition.TRANSITION_DEACTIVATE)
    assert state() == State.PRIMARY_STATE_INACTIVE
    assert hold() in (None, True)
    # A lifecycle manager's (or a stranger's) activate: refused, the machine stays held.
    assert not transition(Transition.TRANSITION_ACTIVATE)
    assert state() == State.PRIMARY_STATE_INACTIVE
    client = node.create_client(ops.service_type(f'{name}/activate'), f'{name}/activate')
    assert client.wait_for_service(timeout_sec=20.0)
    resolved = client.service_name
    assert resolved == f'/{name}/activate'
    for request, why, resend in ((ops.request(f'{name}/activate', resolved),
                                  'no test id (unauthenticated)', 2.0),
                                 (ops.request(f'{name}/activate', '/resume_test', signer),
                                  'bad tag', None)):
        # (the first is re-sent until answered: it changes nothing, and proves the response
        # path before the requests that do: rostest.call)
        answer = call(ex, client, request, resend=resend)
        assert (answer.success, answer.message) == (False, f'{name}: activate refused: {why}')
        assert state() == State.PRIMARY_STATE_INACTIVE
    assert hold() in (None, True)  # still held
    early = ops.request(f'{name}/activate', resolved, signer)  # (signed, kept back)
    spin_until(ex, lambda: False, 0.1)
    out = operator('activate', '--node', name, '--auth-file', str(path), cwd=tmp_path)
    assert (out.returncode, out.stdout, out.stderr) == (0, f'{name}/activate: active\n', '')
    assert state() == State.PRIMARY_STATE_ACTIVE
    assert hold() in (None, False)  # released
    assert transition(Transition.TRANSITION_DEACTIVATE)
    answer = call(ex, client, early)
    assert not answer.success and answer.message.endswith('(a replayed request)'), answer
    assert state() == State.PRIMARY_STATE_INACTIVE
    text = log.read_text()
    assert f'{name}: activate refused: with the test\'s secret only the node itself or an ' \
        f'operator\'s tagged request to /{name}/activate activates it' in text, text


def test_a_held_sim_rig_is_released_only_by_the_operators_tagged_request(tmp_path, secret):
    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),))
    try:
        with ros_node('lifecycle_manager') as (node, ex):
            held_until_the_operator_activates(node, ex, tmp_path, signer, path,
                                              tmp_path / 'airspring_rig_sim-rig.log')
        captured = ops.request('rig/activate', '/rig/activate', signer)  # (a stranger's copy)
    finally:
        stop_nodes(procs)
    # The rig started again (as `airspring run` restarts a crashed node) and held: the copy,
    # fresh by the clock but signed before this process started, does not release it.
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),))
    try:
        with ros_node('lifecycle_manager') as (node, ex):
            transition, state = lifecycle(node, ex, 'rig')
            assert spin_until(ex, lambda: state() == State.PRIMARY_STATE_ACTIVE, 30.0)
            assert transition(Transition.TRANSITION_DEACTIVATE)
            client = node.create_client(ops.service_type('rig/activate'), 'rig/activate')
            assert client.wait_for_service(timeout_sec=20.0)
            answer = call(ex, client, captured, resend=2.0)
            assert not answer.success and answer.message.startswith(
                f'rig: activate refused: nonce {captured.nonce} was signed ') and \
                answer.message.endswith(' before this node started (a request to an earlier '
                                        "process, replayed; or the sender's clock is behind "
                                        "this node's)"), answer.message
            assert state() == State.PRIMARY_STATE_INACTIVE
    finally:
        stop_nodes(procs)


def test_a_held_hw_rig_is_released_only_by_the_operators_tagged_request(tmp_path, secret):
    signer, path = secret
    with DeviceSim(tmp_path) as dev:
        procs = start_bridges(tmp_path, path, dev)
        try:
            with ros_node('lifecycle_manager') as (node, ex):
                events = []
                node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                         qos(topology.LATCHED_QOS))
                held_until_the_operator_activates(
                    node, ex, tmp_path, signer, path, tmp_path / 'airspring_hw_bridge-rig.log',
                    hold=lambda: [e['value'] for e in dev.events('hold')][-1])
                assert spin_until(ex, lambda: any('replayed' in e.reason for e in events),
                                  10.0), [e.reason for e in events]
        finally:
            stop_nodes(procs)
    # Each refusal is the bridge's LimitEvent (REPORT), counted: the ChangeState activate
    # first, then the requests (the first re-sent until answered, each refused and counted).
    mine = [e for e in events if e.node == 'rig']
    assert {(e.limit, e.action) for e in mine} == {('authentication', LimitEvent.ACTION_REPORT)}
    assert mine[0].reason.startswith('rig: activate refused: with the test\'s secret only the '
                                     'node itself'), mine[0].reason
    assert [e.rejected_messages for e in mine] == list(range(1, len(mine) + 1))
    assert [e.reason for e in mine[-2:]] == ['rig: activate refused: bad tag', mine[-1].reason]
    assert mine[-1].reason.endswith('(a replayed request)')


def test_a_flood_of_refusals_does_not_hide_the_bridges_device_failure_from_a_late_reader(
        tmp_path, secret):
    """The hardware bridge publishes a device failure (an ABORT) on a latched LimitEvent writer
    of its own. A stranger's requests, each refused and published as a LimitEvent, then fill
    the history of the other writer (10 deep) but cannot push the failure out of what a reader
    that comes later gets (before, one writer held both: the failure was gone), as long as the
    reader keeps all it is sent (topology.LATCHED_READER_QOS, the integrator's: a history of
    10 keeps the newest ten of both writers' histories, refusals only)."""
    signer, path = secret
    with DeviceSim(tmp_path, 'nan:register=force,at_step=0') as dev:
        procs = start_bridges(tmp_path, path, dev)
        try:
            with ros_node('integrator') as (node, ex):
                transition, state = lifecycle(node, ex, 'rig')
                assert spin_until(ex, lambda: state() == State.PRIMARY_STATE_ACTIVE, 30.0)
                cmd, sp = command_publishers(node, ex)
                for _ in range(30):  # re-sent as the watchdog does, until the rig fails
                    sp.publish(setpoint(signer, 0, 2.0e5))
                    cmd.publish(command(signer, 0, 0.0))
                    if spin_until(ex, lambda: state() == State.PRIMARY_STATE_INACTIVE, 2.0):
                        break
                assert state() == State.PRIMARY_STATE_INACTIVE  # (it deactivated itself)
            with ros_node('stranger') as (node, ex):
                client = node.create_client(ops.service_type('rig/activate'), 'rig/activate')
                assert client.wait_for_service(timeout_sec=20.0)
                for n in range(12):
                    answer = call(ex, client, ops.request('rig/activate', client.service_name),
                                  resend=2.0 if n == 0 else None)
                    assert (answer.success, answer.message) == (
                        False, 'rig: activate refused: no test id (unauthenticated)')
            with ros_node('late_reader') as (node, ex):
                events = []
                node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                         qos(topology.LATCHED_READER_QOS))

                def rigs(limit):
                    return [e for e in events if e.node == 'rig' and e.limit == limit]
                assert spin_until(ex, lambda: rigs('device') and len(rigs('authentication'))
                                  >= 10, 20.0), [(e.node, e.limit) for e in events]
        finally:
            stop_nodes(procs)
    failure = rigs('device')
    assert len(failure) == 1 and failure[0].action == LimitEvent.ACTION_ABORT
    assert 'register force' in failure[0].reason and 'is not finite' in failure[0].reason
    refused = rigs('authentication')
    assert len(refused) == 10  # the other writer's whole history: refusals only
    assert all(e.reason == 'rig: activate refused: no test id (unauthenticated)'
               for e in refused)


@pytest.mark.parametrize('backend', ['sim', 'hw'])
def test_a_node_started_held_configures_and_waits_for_the_operator(tmp_path, secret, backend):
    """`autostart_held` (what `airspring run` gives a node that had been deactivated before it
    crashed, run.HELD): the node configures, says it is held, and stays inactive (on the
    bridge the machine's hold coil set) until `airspring operator activate` releases it."""
    signer, path = secret
    held = ('-p', run.HELD)

    def check(log, hold=lambda: None):
        # hold(): the hold coil as last written, None if never (a machine never released)
        with ros_node('held_probe') as (node, ex):
            transition, state = lifecycle(node, ex, 'rig')
            assert spin_until(ex, lambda: 'rig: held (autostart_held): configured and '
                              'inactive until an operator activates it (airspring operator '
                              'activate --node rig)' in log.read_text(), 30.0), log.read_text()
            spin_until(ex, lambda: False, 1.0)
            assert state() == State.PRIMARY_STATE_INACTIVE and hold() in (None, True)
            assert not transition(Transition.TRANSITION_ACTIVATE)  # (a stranger's: refused)
            out = operator('activate', '--node', 'rig', '--auth-file', str(path), cwd=tmp_path)
            assert (out.returncode, out.stdout, out.stderr) == (0, 'rig/activate: active\n', '')
            assert state() == State.PRIMARY_STATE_ACTIVE and hold() in (None, False)
    if backend == 'sim':
        procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),), extra=held)
        try:
            check(tmp_path / 'airspring_rig_sim-rig.log')
        finally:
            stop_nodes(procs)
        return
    with DeviceSim(tmp_path) as dev:
        procs = start_bridges(tmp_path, path, dev, extra=held)
        try:
            check(tmp_path / 'airspring_hw_bridge-rig.log',
                  hold=lambda: ([None] + [e['value'] for e in dev.events('hold')])[-1])
            assert [e['value'] for e in dev.events('hold')][-1] is False  # released once
        finally:
            stop_nodes(procs)


@pytest.mark.parametrize('backend', ['sim', 'hw'])
def test_a_transition_the_state_does_not_have_is_refused_and_the_node_lives_on(tmp_path, secret,
                                                                              backend):
    """Anyone's ChangeState for a transition the node's current state does not have (a
    configure while active, a deactivate while inactive) is answered false, and the node goes
    on (airspring_ros.RefusesUnknownTransitions). rclpy 7.1's own handler raised there, and
    the node's process ended with exit code 70: one request from a stranger ended a rig."""
    signer, path = secret
    with DeviceSim(tmp_path) as dev:
        procs = (start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),)) if backend == 'sim'
                 else start_bridges(tmp_path, path, dev))
        try:
            with ros_node('stranger') as (node, ex):
                transition, state = lifecycle(node, ex, 'rig')
                assert spin_until(ex, lambda: state() == State.PRIMARY_STATE_ACTIVE, 30.0)
                assert not transition(Transition.TRANSITION_CONFIGURE)
                assert not transition(Transition.TRANSITION_CLEANUP)
                assert state() == State.PRIMARY_STATE_ACTIVE
                assert transition(Transition.TRANSITION_DEACTIVATE)  # (anyone may: a stop)
                assert not transition(Transition.TRANSITION_DEACTIVATE)
                assert state() == State.PRIMARY_STATE_INACTIVE
            assert procs[0][0].poll() is None
        finally:
            stop_nodes(procs)
    log = (tmp_path / f'airspring_{"rig_sim" if backend == "sim" else "hw_bridge"}-rig.log')
    assert log.read_text().count('ChangeState refused: no transition') == 3
