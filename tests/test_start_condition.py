"""The integrator starts only once both ends of every step topic have matched.

DDS matches a writer to a reader and the reader to the writer separately. The integrator sees
only its own side: a rig's reaction writer that has not yet matched the integrator's reader
would send step 0's answer to nobody, and the step would wait for the watchdog's re-send
(`step_timeout`). Each node therefore reports its own side (topology.MATCHED,
airspring_ros.MatchReport), and the integrator waits for it (topology.unmatched).

Here the test process is the rig: real endpoints, and a report of its own.
"""

import json

from airspring_msgs.msg import (DisplacementCommand, PressureMeasurement, ReactionMeasurement,
                                TestStatus)
from std_msgs.msg import String

from airspring_core import topology
from airspring_integrator import config
from airspring_integrator.integrator_node import START_SETTLE, WAIT_REPORT_AFTER
from airspring_integrator.processes import NodeProcess
from airspring_ros import MatchReport, qos
from rostest import ros_node, spin_until


def integrator(tmp_path, log):
    case = tmp_path / 'case.yaml'
    config.write_case(config.test_parameters('paper-step-10kN',
                                             extra={'wait_for_nodes': 'rig'}), case)
    return NodeProcess('airspring_integrator', 'integrator',
                       ros_args=['--params-file', str(case)], log=log)


def wait_for_line(path, text: str, executor, timeout: float) -> bool:
    """Spin `executor` until the file at `path` holds `text`."""
    return spin_until(executor, lambda: text in path.read_text(), timeout)


def test_a_rig_that_reports_its_reaction_writer_unmatched_holds_the_start(tmp_path):
    log_path = tmp_path / 'integrator.log'
    with ros_node('rig') as (node, executor), open(log_path, 'w') as log:
        step_qos = qos(topology.STEP_QOS)
        commands, statuses = [], []
        node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                 commands.append, step_qos)
        node.create_subscription(TestStatus, topology.STATUS, statuses.append,
                                 qos(topology.STATUS_QOS))
        node.create_publisher(ReactionMeasurement, topology.REACTION, step_qos)
        node.create_publisher(PressureMeasurement, topology.PRESSURE, step_qos)
        # The report of a rig whose reaction writer has not matched the integrator's reader.
        lagging = node.create_publisher(String, topology.MATCHED,
                                        qos(topology.MATCH_REPORT.qos))
        lagging.publish(String(data=json.dumps(
            {'node': 'rig', 'publishes': {'/reaction': [0], '/pressure': [1]},
             'subscribes': {'/displacement_command': [1]}})))
        proc = integrator(tmp_path, log)
        try:
            # Every other condition holds: the integrator's own endpoints have matched ours, so
            # the reason it logs (once WAIT_REPORT_AFTER has passed, and on every change) is
            # this one alone. Meanwhile nothing is sent and the status says IDLE.
            assert wait_for_line(log_path, 'waiting for: rig publishes /reaction: 0 of 1 '
                                 'readers matched\n', executor, 60.0), log_path.read_text()
            assert f'not started after {WAIT_REPORT_AFTER:g} s' in log_path.read_text()
            assert commands == []
            assert statuses and {m.state for m in statuses} == {TestStatus.STATE_IDLE}
            # The rig's true report: every end matched. The test starts, with step 0.
            MatchReport(node, topology.MATCH_REPORT)
            assert spin_until(executor, lambda: commands, 10.0 + START_SETTLE), \
                log_path.read_text()[-2000:]
            assert commands[0].step == 0
        finally:
            proc.stop()


def test_a_rig_that_reports_itself_inactive_holds_the_start(tmp_path):
    log_path = tmp_path / 'integrator.log'
    with ros_node('rig') as (node, executor), open(log_path, 'w') as log:
        step_qos = qos(topology.STEP_QOS)
        commands = []
        node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                 commands.append, step_qos)
        node.create_publisher(ReactionMeasurement, topology.REACTION, step_qos)
        node.create_publisher(PressureMeasurement, topology.PRESSURE, step_qos)
        active = []
        MatchReport(node, topology.MATCH_REPORT, active=lambda: bool(active))
        proc = integrator(tmp_path, log)
        try:
            assert wait_for_line(log_path, 'waiting for: rig is not active\n', executor, 60.0), \
                log_path.read_text()
            assert commands == []
            active.append(True)  # the report says so within its 0.1 s check
            assert spin_until(executor, lambda: commands, 10.0 + START_SETTLE), \
                log_path.read_text()[-2000:]
            assert commands[0].step == 0
        finally:
            proc.stop()


def test_a_match_report_counts_each_end_as_dds_has_matched_it():
    # Two participants (two contexts): the reports of fl/rig before and after two readers of
    # its reaction and a writer of its command exist in the other.
    import rclpy
    from rclpy.node import Node
    with ros_node('rig_ns_probe') as (other, other_ex):
        context = rclpy.Context()
        rclpy.init(context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        rig = None
        try:
            rig = Node('rig', namespace='fl', context=context)
            executor.add_node(rig)
            step_qos = qos(topology.STEP_QOS)
            rig.create_publisher(ReactionMeasurement, topology.REACTION, step_qos)
            rig.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                    lambda m: None, step_qos)
            rig.create_publisher(String, 'not_reported', step_qos)
            report = MatchReport(rig, topology.MATCH_REPORT)
            first = {'node': 'fl/rig', 'publishes': {'/fl/reaction': [0]},
                     'subscribes': {'/fl/displacement_command': [0]}}
            assert report.current() == first
            # The first report, latched, before anything else matches (the rig's timer does not
            # run until its executor spins).
            seen = []
            other.create_subscription(String, '/fl/matched', lambda m: seen.append(
                json.loads(m.data)), qos(topology.MATCH_REPORT.reader_qos))
            assert spin_until(other_ex, lambda: seen, 30.0)
            assert seen == [first]
            other.create_subscription(ReactionMeasurement, '/fl/reaction', lambda m: None,
                                      step_qos)
            other.create_subscription(ReactionMeasurement, '/fl/reaction', lambda m: None,
                                      step_qos)
            other.create_publisher(DisplacementCommand, '/fl/displacement_command', step_qos)
            want = {'node': 'fl/rig', 'publishes': {'/fl/reaction': [2]},
                    'subscribes': {'/fl/displacement_command': [1]}}

            def published():
                executor.spin_once(timeout_sec=0.05)
                return seen[-1] == want
            assert spin_until(other_ex, published, 30.0), (report.current(), seen)
            # One report per change: (0, 0) to (2, 1) is three increments, so 2 to 4 reports.
            assert 2 <= len(seen) <= 4
        finally:
            executor.shutdown()
            if rig is not None:
                rig.destroy_node()
            rclpy.try_shutdown(context=context)


def test_a_match_report_in_a_process_with_local_delivery_counts_dds_only():
    # LocalDelivery hands the command to the rig in-process and adds that delivery to the
    # publisher's count; what has matched over DDS is none of it.
    import rclpy
    from rclpy.node import Node

    import airspring_ros
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        integrator_node = Node('integrator', namespace='local_probe', context=context)
        rig = Node('rig', namespace='local_probe', context=context)
        step_qos = qos(topology.STEP_QOS)
        pub = integrator_node.create_publisher(DisplacementCommand,
                                               topology.DISPLACEMENT_COMMAND, step_qos)
        rig.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                lambda m: None, step_qos)
        airspring_ros.LocalDelivery([integrator_node, rig], (topology.DISPLACEMENT_COMMAND,))
        assert pub.get_subscription_count() == 1  # the local rig, as the integrator counts it
        report = MatchReport(integrator_node, topology.MATCH_REPORT)
        assert report.current()['publishes'] == {'/local_probe/displacement_command': [0]}
        assert MatchReport(rig, topology.MATCH_REPORT).current()['subscribes'] == {}
    finally:
        rclpy.try_shutdown(context=context)
