"""Replay rig node: answers each command with the force recorded at that stroke in an earlier test.

It stands in for the rig, the specimen and the pressure controller at once (`rig_model.
RecordedSpecimen`), so a recorded test can be re-run with another virtual mass or damper without
the specimen. `airspring run --backend replay --bag BAG` extracts the table from the bag.
"""

from airspring_msgs.msg import (DisplacementCommand, LimitEvent, PressureMeasurement,
                                PressureSetpoint, ReactionMeasurement)
from rclpy.node import Node

from airspring_core import auth, interlock, topology
from airspring_core.parameters import SAFETY_PARAMETERS, Param
from airspring_core.rig.rig_model import RecordedSpecimen
from airspring_core.step_gate import IGNORED, StepGate
from airspring_ros import MatchReport, declare, header_stamp, publish_refusal, qos, run_node

PARAMETERS = (
    Param('replay_table', '', '', 'CSV with columns stroke_m, force_N, pressure_gauge_Pa'),
    *(p for p in SAFETY_PARAMETERS if p.name == auth.PARAMETER),
)


class ReplayRigNode(Node):
    """Rig + specimen + regulator replayed from a table."""

    def __init__(self):
        super().__init__('rig')
        cfg = declare(self, PARAMETERS)
        if not cfg['replay_table']:
            raise ValueError('replay_table must name a CSV file (stroke_m, force_N, '
                             'pressure_gauge_Pa)')
        self._specimen = RecordedSpecimen.from_csv(cfg['replay_table'])
        # Its answers carry the test's id and tag, as a rig's do; it answers only the test's
        # commands and set-points (a stranger's would get a validly tagged answer otherwise).
        self._tags = interlock.Tags(self.get_name(), auth.signer_from(cfg),
                                    self.resolve_topic_name, (
                                        topology.DISPLACEMENT_COMMAND, topology.PRESSURE_SETPOINT,
                                        topology.REACTION, topology.PRESSURE))
        self.ignored = 0
        self._strokes = {}
        self._setpoint_step = None
        self._command_gate = StepGate(topology.DISPLACEMENT_COMMAND)
        self._setpoint_gate = StepGate(topology.PRESSURE_SETPOINT)
        self._reaction = self.create_publisher(ReactionMeasurement, topology.REACTION,
                                               qos(topology.STEP_QOS))
        self._pressure = self.create_publisher(PressureMeasurement, topology.PRESSURE,
                                               qos(topology.STEP_QOS))
        self.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                 self._on_command, qos(topology.STEP_QOS))
        self.create_subscription(PressureSetpoint, topology.PRESSURE_SETPOINT, self._on_setpoint,
                                 qos(topology.STEP_QOS))
        self._limit_pub = self.create_publisher(LimitEvent, topology.LIMIT_EVENT,
                                                qos(topology.LATCHED_QOS))
        # What its endpoints have matched, for the integrator's start (topology.MATCHED).
        self._match_report = MatchReport(self, topology.MATCH_REPORT)

    def _authentic(self, type_name: str, topic: str, msg) -> bool:
        """True for a command or set-point with this test's id and tag on `topic` (or without
        authentication); else it is refused, counted and published as a LimitEvent (REPORT:
        the test goes on, a stranger's message gets no answer)."""
        refusal = self._tags.refusal(type_name, topic, msg)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
        return refusal is None

    def _on_command(self, msg: DisplacementCommand) -> None:
        if not self._authentic(topology.DISPLACEMENT_COMMAND_TYPE,
                               topology.DISPLACEMENT_COMMAND, msg):
            return
        # A repeat is answered again: the table lookup gives the same answer.
        if self._command_gate.admit(msg.step, stroke=msg.stroke) == IGNORED:
            self.get_logger().warn(f'ignored: {self._command_gate.reason} [m]')
            return
        try:
            force = self._specimen.force(msg.stroke)
        except ValueError as exc:
            self.get_logger().warn(f'step {msg.step}: {exc}')
            return
        self._strokes = {msg.step: msg.stroke}
        out = self._tags.sign(topology.REACTION_TYPE, topology.REACTION,
                              ReactionMeasurement(step=msg.step, stroke=msg.stroke, force=force))
        out.header.stamp = header_stamp(self.get_clock())
        self._reaction.publish(out)
        if self._setpoint_step == msg.step:
            self._answer_pressure(msg.step)

    def _on_setpoint(self, msg: PressureSetpoint) -> None:
        # Answered with the recorded pressure at the commanded stroke, once that is known (the
        # set-point and the command of a step travel on different topics, in either order).
        if not self._authentic(topology.PRESSURE_SETPOINT_TYPE, topology.PRESSURE_SETPOINT,
                               msg):
            return
        if self._setpoint_gate.admit(msg.step, pressure_gauge=msg.pressure_gauge) == IGNORED:
            self.get_logger().warn(f'ignored: {self._setpoint_gate.reason} [Pa]')
            return
        self._setpoint_step = msg.step
        if msg.step in self._strokes:
            self._answer_pressure(msg.step)

    def _answer_pressure(self, step: int) -> None:
        p = self._specimen.pressure_gauge(self._strokes[step])
        out = self._tags.sign(topology.PRESSURE_TYPE, topology.PRESSURE,
                              PressureMeasurement(step=step, pressure_gauge=p, settled=True))
        out.header.stamp = header_stamp(self.get_clock())
        self._pressure.publish(out)


def main(args=None):
    raise SystemExit(run_node(ReplayRigNode, args=args))


if __name__ == '__main__':
    main()
