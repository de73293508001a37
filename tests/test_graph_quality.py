"""How good the test was, online, through the real graph: the integrator publishes each step's
energy balance error and tracking error in its TestStatus, the bag holds them, and they are the
core loop's figures of the same measurements; `--set max_energy_error` holds the test at the
first committed step over it, with the reason, and the operator aborts it cleanly."""

import json

import numpy as np
import pytest
from airspring_msgs.msg import LimitEvent, TestStatus
from std_srvs.srv import Trigger

from airspring_core import loop, topology
from airspring_integrator import config
from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.report import report_bag
from graphs import graph
from airspring_ros import qos
from rostest import holds, spin_until, status_probe
from test_graph import CASE, STEPS, airspring


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """One `airspring run` of the paper case on the noise-free sim rig: (summary, series)."""
    cwd = tmp_path_factory.mktemp('run')
    out = airspring('run', '--case', CASE, '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    run = json.loads(out.stdout)
    return run, bag_series(cwd / run['bag'])


def core_figures(s):
    """The core loop fed the recorded measurements of every step: its energy and tracking
    errors per committed step (its commands must be the recorded ones)."""
    params = config.resolve(config.PARAMETERS, {k: v for k, v in s.parameters.items()
                                                if k in config.PARAMETERS})
    lp = loop.PseudoDynamicLoop(params)
    cmd, energy, tracking = lp.start(), [], []
    for i, n in enumerate(s.step):
        assert cmd.step == n and cmd.stroke == s.stroke_command[i]
        assert lp.on_pressure(int(n), float(s.pressure[i]), True) is None
        cmd = lp.on_reaction(int(n), float(s.stroke[i]), float(s.force[i]))
        energy.append(lp.last.energy_error)
        tracking.append(lp.last.tracking_error)
    return np.array(energy), np.array(tracking)


def test_recorded_energy_and_tracking_errors_are_the_core_loop_s(recorded):
    run, s = recorded
    assert list(s.step) == list(range(STEPS + 1))
    energy, tracking = core_figures(s)
    # the integrator's figures, through DDS and the bag, are the core's bit for bit
    np.testing.assert_array_equal(s.energy_error, energy)
    np.testing.assert_array_equal(s.tracking_error, tracking)
    np.testing.assert_array_equal(s.tracking_error, np.abs(s.stroke_command - s.stroke))
    assert s.energy_error[0] == 0.0 and 1e-6 < np.max(np.abs(s.energy_error)) < 1e-4
    # the summary of the run (and of `airspring report`) gives them as NRMS and peak
    assert run['energy_error_peak'] == float(np.max(np.abs(energy)))
    assert run['energy_error_nrms'] == pytest.approx(float(np.sqrt(np.mean(energy ** 2))),
                                                     rel=1e-12)
    assert run['tracking_error_peak'] == {'spring': float(np.max(tracking))}
    assert set(run['tracking_error_nrms']) == {'spring'}


def test_the_run_s_energy_error_is_the_simulation_s_to_what_the_regulator_explains(recorded,
                                                                                     tmp_path):
    # `airspring simulate` of the case: the same figure after the fact, on the spring model;
    # the run differs by the regulator's 1 Pa settling band (measured: peak 2.2037e-5 against
    # 2.1936e-5, NRMS 1.3059e-5 against 1.2994e-5: 0.5 %)
    run, _ = recorded
    out = airspring('simulate', '--case', CASE, '--json', cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    sim = json.loads(out.stdout)
    assert run['energy_error_peak'] == pytest.approx(sim['energy_error_peak'], rel=0.02)
    assert run['energy_error_nrms'] == pytest.approx(sim['energy_error_nrms'], rel=0.02)
    assert sim['tracking_error_peak'] == {'spring': 0.0}


def test_a_tiny_max_energy_error_holds_the_test_and_an_abort_ends_it(recorded, tmp_path):
    _, s = recorded
    threshold = 0.5 * float(np.max(np.abs(s.energy_error)))
    first = int(np.flatnonzero(np.abs(s.energy_error) > threshold)[0])
    assert 1 < first < STEPS
    expected = (f'max_energy_error exceeded at step {first}: {abs(s.energy_error[first]):.6g} 1'
                f' > {threshold:.6g} 1')
    with graph(tmp_path, CASE, {'max_energy_error': threshold}) as procs:
        with status_probe() as (node, executor, status):
            events = []
            node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                     qos(topology.LATCHED_QOS))
            assert spin_until(executor, lambda: holds(status, 'max_energy_error'), 60.0), \
                [m.reason for m in status[-3:]]
            held = holds(status, 'max_energy_error')[-1]
            assert held.step == first and held.reason.startswith(expected), held.reason
            assert held.energy_error == s.energy_error[first]
            # holding means holding: nothing further is committed for 1 s
            n = len(status)
            spin_until(executor, lambda: False, 1.0)
            assert all(m.step == first for m in status[n:])
            client = node.create_client(Trigger, 'abort_test')
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(Trigger.Request())
            assert spin_until(executor, future.done, 10.0) and future.result().success
            assert spin_until(executor, lambda: status[-1].state == TestStatus.STATE_ABORTED,
                              30.0)
            assert spin_until(executor, lambda: any(e.limit == 'max_energy_error'
                                                    for e in events), 5.0)
        assert procs['integrator'].wait(timeout=30) == topology.EXIT_ABORTED
    event = next(e for e in events if e.limit == 'max_energy_error')
    assert (event.limit, event.step, event.action) == ('max_energy_error', first,
                                                       LimitEvent.ACTION_HOLD)
    assert event.threshold == threshold
    # the bag: the steps up to the hold, as in the uninterrupted run, and the abort
    held = bag_series(tmp_path / 'bag')
    np.testing.assert_array_equal(held.step, np.arange(first + 1))
    np.testing.assert_array_equal(held.energy_error, s.energy_error[:first + 1])
    assert any(m.limit == 'max_energy_error'
               for _, m in read_bag(tmp_path / 'bag').topic(topology.LIMIT_EVENT))
    rep = report_bag(tmp_path / 'bag')
    assert rep['final_state'] == 'ABORTED' and rep['complete'] is True
    assert rep['energy_error_peak'] == float(np.max(np.abs(s.energy_error[:first + 1])))


def test_a_second_hold_after_a_resume_is_published_too(recorded, tmp_path):
    """Each trip of the integrator is a LimitEvent: the hold at the first step over a tiny
    max_energy_error and, once the operator resumes, the hold at the next step over it (only
    the test's first trip was published: the second held the test without an event)."""
    from airspring_integrator import operator_requests as ops

    _, s = recorded
    threshold = 0.5 * float(np.max(np.abs(s.energy_error)))
    over = np.flatnonzero(np.abs(s.energy_error) > threshold)
    first, second = int(over[0]), int(over[1])
    with graph(tmp_path, CASE, {'max_energy_error': threshold}) as procs:
        with status_probe() as (node, executor, status):
            events = []
            node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                     qos(topology.LATCHED_READER_QOS))
            assert spin_until(executor, lambda: holds(status, 'max_energy_error'), 60.0)
            resume = node.create_client(ops.service_type('resume_test'), 'resume_test')
            assert resume.wait_for_service(timeout_sec=10.0)
            future = resume.call_async(ops.request('resume_test', '/resume_test'))
            assert spin_until(executor, future.done, 10.0) and future.result().success
            assert spin_until(executor, lambda: len([e for e in events
                                                     if e.limit == 'max_energy_error']) >= 2,
                              30.0), [(e.limit, e.step) for e in events]
            client = node.create_client(Trigger, 'abort_test')
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(Trigger.Request())
            assert spin_until(executor, future.done, 10.0) and future.result().success
        assert procs['integrator'].wait(timeout=30) == topology.EXIT_ABORTED
    mine = [e for e in events if e.node == 'integrator']
    assert [(e.limit, e.step, e.action) for e in mine] == [
        ('max_energy_error', first, LimitEvent.ACTION_HOLD),
        ('max_energy_error', second, LimitEvent.ACTION_HOLD)]
    assert mine[1].value == pytest.approx(abs(s.energy_error[second]))
