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


def test_a_rig_that_reports_its_reaction_writer_unmatched_holds_the_start(tmp_path):
    with ros_node('rig') as (node, executor), open(tmp_path / 'integrator.log', 'w') as log:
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
            # Every other condition holds: the integrator's own endpoints have matched ours.
            assert spin_until(executor, lambda: statuses, 60.0)
            assert not spin_until(executor, lambda: commands, WAIT_REPORT_AFTER + 1.0)
            assert {m.state for m in statuses} == {TestStatus.STATE_IDLE}
            text = (tmp_path / 'integrator.log').read_text()
            assert f'not started after {WAIT_REPORT_AFTER:g} s; waiting for: rig publishes ' \
                   f'/reaction: 0 of 1 readers matched' in text, text[-2000:]
            # The rig's true report: every end matched. The test starts, with step 0.
            MatchReport(node, topology.MATCH_REPORT)
            assert spin_until(executor, lambda: commands, 10.0 + START_SETTLE), \
                (tmp_path / 'integrator.log').read_text()[-2000:]
            assert commands[0].step == 0
        finally:
            proc.stop()


def test_a_match_report_counts_each_end_as_dds_has_matched_it(tmp_path):
    # Two participants (two contexts): the reports of fl/rig before and after a reader of its
    # reaction and a writer of its command exist in the other.
    with ros_node('rig_ns_probe') as (other, other_ex):
        import rclpy
        from rclpy.node import Node
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            rig = Node('rig', namespace='fl', context=context)
            executor = rclpy.executors.SingleThreadedExecutor(context=context)
            executor.add_node(rig)
            step_qos = qos(topology.STEP_QOS)
            rig.create_publisher(ReactionMeasurement, topology.REACTION, step_qos)
            rig.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                    lambda m: None, step_qos)
            rig.create_publisher(String, 'not_reported', step_qos)
            report = MatchReport(rig, topology.MATCH_REPORT)
            assert report.current() == {'node': 'fl/rig',
                                        'publishes': {'/fl/reaction': [0]},
                                        'subscribes': {'/fl/displacement_command': [0]}}
            other.create_subscription(ReactionMeasurement, '/fl/reaction', lambda m: None,
                                      step_qos)
            other.create_subscription(ReactionMeasurement, '/fl/reaction', lambda m: None,
                                      step_qos)
            other.create_publisher(DisplacementCommand, '/fl/displacement_command', step_qos)
            seen = []
            other.create_subscription(String, '/fl/matched', lambda m: seen.append(
                json.loads(m.data)), qos(topology.MATCH_REPORT.reader_qos))
            want = {'node': 'fl/rig', 'publishes': {'/fl/reaction': [2]},
                    'subscribes': {'/fl/displacement_command': [1]}}

            def published():
                executor.spin_once(timeout_sec=0.05)
                return seen and seen[-1] == want
            assert spin_until(other_ex, published, 30.0), (report.current(), seen)
            # The first report went out at once, with nothing matched (latched, so the late
            # reader got it first); then one per change.
            assert seen[0]['publishes']['/fl/reaction'] == [0]
            assert 2 <= len(seen) <= 4
        finally:
            rig.destroy_node()
            rclpy.try_shutdown(context=context)
