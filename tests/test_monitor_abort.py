"""`airspring run`'s monitor aborts the test for a cause of its own (a node that died, the
recorder lost) even when it fires before the integrator is up: the integrator, once it starts,
follows the abort, names the cause and exits with code 1. Abort requests travel on their own
latched topic (topology.ABORT_REQUEST), not on the status topic the integrator publishes."""

from airspring_msgs.msg import TestStatus

from airspring_core import topology
from airspring_core.states import TestState
from airspring_integrator import config
from airspring_integrator.processes import NodeProcess
from airspring_integrator.run import _Monitor
from airspring_ros import qos
from rostest import ros_node, spin_until


def waiting_case(tmp_path):
    """A case whose integrator waits for a rig that never comes: only an abort ends it."""
    case = tmp_path / 'case.yaml'
    config.write_case(config.test_parameters('paper-step-10kN',
                                             extra={'wait_for_nodes': 'rig'}), case)
    return case


def test_an_abort_fired_before_the_integrator_starts_still_ends_the_test(tmp_path):
    case = waiting_case(tmp_path)
    seen = []
    monitor = _Monitor(seen.append)
    integrator = None
    try:
        monitor.abort_with('pressure_controller: exit code 2')  # nobody is listening yet
        with open(tmp_path / 'integrator.log', 'w') as log:
            integrator = NodeProcess('airspring_integrator', 'integrator',
                                     ros_args=['--params-file', str(case)], log=log)
            for _ in range(1200):  # at most 120 s of spinning, then the assertion below fails
                monitor.spin(0.1)
                if integrator.poll() is not None:
                    break
            code = integrator.wait(timeout=30)
        for _ in range(10):
            monitor.spin(0.05)
    finally:
        if integrator is not None and integrator.poll() is None:
            integrator.stop()
        monitor.close()
    assert code == 1, (tmp_path / 'integrator.log').read_text()[-2000:]
    final = [m for m in seen if TestState(m.state).final]
    assert final and final[-1].state == TestState.ABORTED
    assert final[-1].reason == ('aborted by another node: airspring run: pressure_controller: '
                                'exit code 2')


def test_the_integrator_follows_abort_requests_and_does_not_take_its_own_statuses(tmp_path):
    # topology.ABORT_REQUEST: the integrator subscribes to it, not to the status topic (where
    # each of its own statuses would come back every step); an ABORTED on the status topic is
    # only a status, a request on ABORT_REQUEST ends the test.
    case = waiting_case(tmp_path)
    with ros_node('abort_probe') as (node, executor), \
            open(tmp_path / 'integrator.log', 'w') as log:
        statuses = []
        node.create_subscription(TestStatus, topology.STATUS, statuses.append,
                                 qos(topology.STATUS_QOS))
        status_pub = node.create_publisher(TestStatus, topology.STATUS, qos(topology.STATUS_QOS))
        request_pub = node.create_publisher(TestStatus, topology.ABORT_REQUEST,
                                            qos(topology.LATCHED_QOS))
        integrator = NodeProcess('airspring_integrator', 'integrator',
                                 ros_args=['--params-file', str(case)], log=log)
        try:
            def readers(topic):
                return sorted(i.node_name for i in node.get_subscriptions_info_by_topic(topic))
            assert spin_until(executor, lambda: 'integrator' in readers('/abort_request'), 30)
            assert spin_until(executor, lambda: statuses, 30)  # its IDLE heartbeat
            assert 'integrator' not in readers('/status'), readers('/status')
            assert readers('/status') == ['abort_probe']
            status_pub.publish(TestStatus(state=TestStatus.STATE_ABORTED, reason='a status'))
            n = len(statuses)
            # the probe's ABORTED and two heartbeats (one a second) later it is still IDLE
            assert spin_until(executor, lambda: len(statuses) >= n + 3, 10)
            assert integrator.poll() is None
            assert [s.state for s in statuses if s.header.stamp.sec != 0][-1] == \
                TestStatus.STATE_IDLE
            request_pub.publish(TestStatus(state=TestStatus.STATE_ABORTED, reason='a request'))
            assert spin_until(executor, lambda: integrator.poll() is not None, 30)
            assert integrator.wait(timeout=10) == 1
        finally:
            if integrator.poll() is None:
                integrator.stop()
    own = [s for s in statuses if s.header.stamp.sec != 0]
    assert own[-1].state == TestStatus.STATE_ABORTED
    assert own[-1].reason == 'aborted by another node: a request'


def test_one_abort_request_published_before_the_integrator_starts_ends_its_test(tmp_path):
    # The request is latched: published once, before the integrator exists, and never again,
    # it still reaches the integrator when it starts (the monitor's re-sending is not needed).
    case = waiting_case(tmp_path)
    with ros_node('early_abort') as (node, executor), \
            open(tmp_path / 'integrator.log', 'w') as log:
        node.create_publisher(TestStatus, topology.ABORT_REQUEST, qos(topology.LATCHED_QOS)) \
            .publish(TestStatus(state=TestStatus.STATE_ABORTED, reason='early'))
        integrator = NodeProcess('airspring_integrator', 'integrator',
                                 ros_args=['--params-file', str(case)], log=log)
        try:
            assert spin_until(executor, lambda: integrator.poll() is not None, 60)
            code = integrator.wait(timeout=10)
        finally:
            if integrator.poll() is None:
                integrator.stop()
    assert code == 1, (tmp_path / 'integrator.log').read_text()[-2000:]
    assert 'aborted by another node: early' in (tmp_path / 'integrator.log').read_text()


def test_the_monitor_reports_itself_only_once_its_lifecycle_watches_have_matched(tmp_path):
    """The integrator starts the test only once `airspring run`'s monitor has reported itself;
    the monitor reports only once its watch of each rig-side node's lifecycle transitions has
    matched the node's writer. Before, it reported at once, so a rig deactivated in the test's
    first second or so was not seen, and after a crash it came back active."""
    import json

    from std_msgs.msg import String

    case = waiting_case(tmp_path)
    monitor = _Monitor(lambda msg: None)
    rig = None
    try:
        monitor.watch_lifecycle({'rig': ['rig']})
        with ros_node('report_probe') as (node, executor):
            reports = []
            node.create_subscription(String, topology.MATCH_REPORT.topic,
                                     lambda m: reports.append(json.loads(m.data)['node']),
                                     qos(topology.MATCH_REPORT.reader_qos))

            def spin(seconds):
                for _ in range(int(seconds / 0.05)):
                    monitor.spin(0.025)
                    executor.spin_once(timeout_sec=0.025)
            spin(2.0)  # no rig yet: nothing to watch, no report
            assert topology.MONITOR not in reports, reports
            # A stranger's writer of the rig's transition events (this probe node) is matched,
            # but it is not the rig's: still no report.
            from lifecycle_msgs.msg import TransitionEvent
            node.create_publisher(TransitionEvent, '/rig/transition_event', 10)
            for _ in range(200):  # at most 10 s for the match
                spin(0.05)
                if monitor._watches[0][0].get_publisher_count():
                    break
            spin(1.0)  # (time for a report, had the match been enough)
            assert topology.MONITOR not in reports, reports
            assert monitor._watches[0][0].get_publisher_count() == 1
            with open(tmp_path / 'rig.log', 'w') as log:
                rig = NodeProcess('airspring_rig_sim', 'rig',
                                  ros_args=['--params-file', str(case)], log=log)
                for _ in range(600):  # at most 30 s
                    spin(0.05)
                    if topology.MONITOR in reports:
                        break
            assert reports.count(topology.MONITOR) == 1, (reports, (tmp_path / 'rig.log').read_text())
    finally:
        if rig is not None:
            rig.stop()
        monitor.close()
