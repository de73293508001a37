"""The simulated actuator is never driven back to zero: not when the test aborts on a limit, not
when the watchdog aborts it, not when the operator aborts it, and not when the rig process is
stopped afterwards (SIGINT: the node's lifecycle shutdown).

The moves the sim rig makes are its `specimen/stroke` messages (what the actuator holds, sent to
the specimen). A probe in the test process subscribes to them before the graph starts (the
integrator waits for it) and keeps listening until the rig process has ended. Every move it saw
must be a commanded stroke of the integrator (the bag's /displacement_command), in step order,
and the last one must be the last commanded stroke, far from zero. The hardware backend's
counterpart is tests/test_hw_bridge.py (the device simulator's command log after an abort).
"""

import numpy as np
import pytest
from airspring_msgs.msg import DisplacementCommand, TestStatus
from std_srvs.srv import Trigger

from airspring_core import topology
from airspring_integrator.bag import read_bag
from airspring_ros import qos
from graphs import graph
from rostest import ros_node, spin_until

CASE = 'paper-step-10kN'
ABORT_STEP = 60  # the operator's abort: the test pauses after this step (stroke ~40 mm)

SCENARIOS = {
    # limit: the stroke passes 30 mm near step 10; the over-limit command is never sent.
    'limit': {'max_stroke': 0.03},
    # watchdog: the bellows is killed mid-run, so the awaited step is never answered; held
    # after step_timeout (the command re-sent), aborted after abort_timeout (long enough for a
    # loaded machine's start, which the watchdog also times).
    'watchdog': {'delay': 0.01, 'step_timeout': 2.0, 'abort_timeout': 10.0},
    # operator: abort_test, once the test has paused at ABORT_STEP (a running test could end
    # before the service call lands, and the integrator's process with it).
    'operator': {'pause_at_step': ABORT_STEP},
}


def _drive(scenario, procs, node, executor, status):
    running = lambda: status and status[-1].state == TestStatus.STATE_RUNNING  # noqa: E731
    if scenario == 'watchdog':
        assert spin_until(executor, lambda: running() and status[-1].step >= 50, 120.0)
        procs['bellows'].kill()
    elif scenario == 'operator':
        assert spin_until(executor, lambda: status and status[-1].state
                          == TestStatus.STATE_PAUSED, 120.0)
        assert status[-1].step == ABORT_STEP
        client = node.create_client(Trigger, 'abort_test')
        assert client.wait_for_service(timeout_sec=20.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 20.0) and future.result().success
    assert spin_until(executor, lambda: status and status[-1].state == TestStatus.STATE_ABORTED,
                      120.0)
    return status[-1]


@pytest.mark.parametrize('scenario', sorted(SCENARIOS))
def test_sim_actuator_is_never_driven_back_to_zero(tmp_path, scenario):
    with ros_node('probe') as (node, executor):
        moves, status = [], []
        strokes = node.create_subscription(DisplacementCommand, topology.SPECIMEN_STROKE,
                                           moves.append, qos(topology.STEP_QOS))
        node.create_subscription(TestStatus, topology.STATUS, status.append,
                                 qos(topology.STATUS_QOS))

        def matched(procs):  # the limit's test is over in ~11 steps: see every move from step 0
            assert spin_until(executor, lambda: strokes.get_publisher_count() >= 1, 120.0)
        with graph(tmp_path, CASE, SCENARIOS[scenario], before_integrator=matched) as procs:
            final = _drive(scenario, procs, node, executor, status)
            # The rig stays up after the abort: it must not move by itself.
            spin_until(executor, lambda: False, 2.0)
            n_after_abort = len(moves)
            rig = procs['rig']
        # graph() has stopped every process: the rig with SIGINT (its lifecycle shutdown).
        assert rig.popen.returncode is not None
        assert spin_until(executor, lambda: node.count_publishers(topology.SPECIMEN_STROKE) == 0,
                          20.0)
        spin_until(executor, lambda: False, 1.0)  # anything still in flight
    assert 'abort' in final.reason or scenario != 'operator', final.reason
    assert len(moves) == n_after_abort  # nothing moved after the abort, nor at shutdown

    commanded = {int(m.step): m.stroke for _, m in read_bag(tmp_path / 'bag').topic(
        topology.DISPLACEMENT_COMMAND)}
    last = max(commanded)
    steps = [int(m.step) for m in moves]
    assert len(moves) >= 10 and steps[-1] == last
    # In step order, one step after another: a step is re-forwarded (a watchdog repeat) only
    # with its own stroke.
    assert all(b - a in (0, 1) for a, b in zip(steps, steps[1:])), steps
    assert set(steps) == set(range(steps[0], last + 1))
    # Every move is the integrator's stroke for that step (the noise-free sim actuator holds
    # it exactly), and the last one, where the actuator stays, is far from zero.
    np.testing.assert_array_equal([m.stroke for m in moves], [commanded[s] for s in steps])
    assert moves[-1].stroke >= 0.02, moves[-1].stroke
    assert min(m.stroke for m in moves if m.step > 0) > 0.0
    if scenario == 'limit':
        assert max(m.stroke for m in moves) <= 0.03 and 'max_stroke' in final.reason
    if scenario == 'watchdog':
        assert 'watchdog' in final.reason or 'no measurement' in final.reason, final.reason
    if scenario == 'operator':
        assert ABORT_STEP <= last <= ABORT_STEP + 1  # paused: nothing further commanded
