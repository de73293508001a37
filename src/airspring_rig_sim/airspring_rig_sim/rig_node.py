"""Simulated test machine node: actuator, LVDT and load cell around the specimen.

For each DisplacementCommand of step n the actuator moves to the stroke and holds it; the held
stroke goes to the specimen (`specimen/stroke`), whose restoring force comes back on
`specimen/force`; the LVDT and load-cell readings are published as the ReactionMeasurement of step
n. The stroke and the force carry the test's tag too, bound to their topics: a force from anyone
but the test's specimen is refused like a command, and never read by the load cell. A repeated
command for the step in progress is forwarded again (the specimen may have joined late); a
repeated command for the last answered step is answered again, never re-applied. Every command
is checked by the rig's own interlock (airspring_core.interlock: the test's limits, the step
sequence, the test's tag): a refused one never moves the actuator and is published as a
LimitEvent naming the rig. Callbacks never block: delays are one-shot timers. A lifecycle node
(airspring_rig_sim.lifecycle): commands are taken only while it is active.
"""

import math

import numpy as np
from airspring_core import interlock
from airspring_msgs.msg import DisplacementCommand, LimitEvent, ReactionMeasurement

from airspring_core import topology
from airspring_core.parameters import RIG_PARAMETERS, SAFETY_PARAMETERS
from airspring_core.rig.rig_model import Actuator, Sensor
from airspring_core.step_gate import IGNORED, REPEAT, StepGate
from airspring_ros import header_stamp, publish_refusal, run_node
from airspring_rig_sim.lifecycle import SimLifecycleNode


class RigNode(SimLifecycleNode):
    """The simulated test machine (a lifecycle node: airspring_rig_sim.lifecycle)."""

    def __init__(self, **node_args):
        super().__init__('rig', (*RIG_PARAMETERS, *SAFETY_PARAMETERS), **node_args)
        self.ignored = 0
        # Built once, as the hardware bridge's: a trip stays latched across cleanup/configure.
        self._interlock = interlock.for_node(
            self.get_name(), topology.DISPLACEMENT_COMMAND_TYPE, self.cfg,
            self.resolve_topic_name)
        if self._interlock.signer is None:
            self.get_logger().warn(interlock.UNAUTHENTICATED)
        # The stroke to the specimen and its force carry the test's tag as well, bound to these
        # topics: the specimen's force from a stranger never becomes the load cell's reading.
        self._specimen_topics = (self.resolve_topic_name(topology.SPECIMEN_STROKE),
                                 self.resolve_topic_name(topology.SPECIMEN_FORCE))
        self._gate = None  # made by the first configure, with the actuator: see configure
        self.autostart(self._interlock)

    def configure(self) -> None:
        cfg = self.cfg
        if self._gate is None:
            # The first configure makes the machine and the test's state; a cleanup and a new
            # configure keep them, as a real rig's actuator stays where it is when its software
            # is reconfigured: a repeated step is answered again, never re-applied, and the next
            # step moves from the stroke held.
            rng = np.random.default_rng(cfg['seed'])
            self._actuator = Actuator(cfg['rate_limit'], cfg['settle_time'], cfg['undershoot'])
            self._lvdt = Sensor('lvdt', 'm', cfg['lvdt_noise'], 0.0, cfg['lvdt_resolution'],
                                rng=rng)
            self._cell = Sensor('load_cell', 'N', cfg['load_cell_noise'],
                                cfg['load_cell_bias'], 0.0, cfg['load_cell_capacity'], rng=rng)
            self._time_scale = cfg['time_scale']
            self._delay = cfg['delay']
            self._pending = None   # (step, DisplacementCommand to the specimen, wall delay [s])
            self._answered = None  # (step, ReactionMeasurement)
            self._sent = None  # the step whose answer went out last (after its delay)
            self._gate = StepGate(topology.DISPLACEMENT_COMMAND)
        self._limit_pub = self.publisher(LimitEvent, topology.LIMIT_EVENT, topology.LATCHED_QOS)
        self._to_specimen = self.publisher(DisplacementCommand, topology.SPECIMEN_STROKE,
                                           topology.STEP_QOS)
        self._reaction = self.publisher(ReactionMeasurement, topology.REACTION, topology.STEP_QOS)
        self.subscription(ReactionMeasurement, topology.SPECIMEN_FORCE, self._on_force,
                          topology.STEP_QOS)

    def inputs(self) -> None:
        if self._answered is not None and self._sent != self._answered[0]:
            # a delayed answer that a deactivation cancelled: a repeat of its step now gets it
            self._answered[1].header.stamp = header_stamp(self.get_clock())
            self._sent = self._answered[0]
        self.command_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                  self._on_command, topology.STEP_QOS)

    def _on_command(self, msg: DisplacementCommand) -> None:
        verdict = self._interlock.check(msg)
        if verdict.kind == interlock.REFUSE:
            self.ignored += 1
            publish_refusal(self, self._limit_pub, verdict.refusal)
            return
        verdict = self._gate.admit(msg.step, stroke=msg.stroke)
        if verdict == REPEAT:  # answer again (or ask the specimen again), never re-apply
            if self._answered is not None and msg.step == self._answered[0]:
                if self._sent == msg.step:  # (else it goes out when its delay ends)
                    self._reaction.publish(self._answered[1])
            elif self._pending is not None and msg.step == self._pending[0]:
                self._to_specimen.publish(self._pending[1])
            return
        if verdict == IGNORED:
            self.ignored += 1
            self.get_logger().warn(f'ignored: {self._gate.reason} [m]')
            return
        hold = self._actuator.move(msg.stroke)
        out = self._interlock.sign(
            topology.DISPLACEMENT_COMMAND_TYPE, self._specimen_topics[0],
            DisplacementCommand(step=msg.step, time=msg.time, stroke=hold.stroke))
        out.header.stamp = header_stamp(self.get_clock())
        self._pending = (msg.step, out, hold.move_time * self._time_scale + self._delay)
        self._to_specimen.publish(out)

    def _on_force(self, msg: ReactionMeasurement) -> None:
        refusal = self._interlock.check_answer(topology.REACTION_TYPE, self._specimen_topics[1],
                                               msg)
        if refusal is not None:  # not the test's specimen: never read by the load cell
            publish_refusal(self, self._limit_pub, refusal)
            return
        if self._pending is None or msg.step != self._pending[0]:
            return  # an answer for a step already answered, or not asked
        if not math.isfinite(msg.force):
            self.ignored += 1
            self.get_logger().warn(f'specimen force {msg.force} N for step {msg.step} ignored')
            return
        step, held, delay = self._pending
        stroke, _ = self._lvdt.read(held.stroke)
        force, saturated = self._cell.read(msg.force)
        refusal = self._interlock.check_force(step, force)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
        if saturated:
            self.get_logger().error(f'load cell saturated at step {step}: {msg.force} N beyond '
                                    f'{self._cell.capacity} N')
        out = self._interlock.sign_answer(ReactionMeasurement(step=step, stroke=stroke,
                                                              force=force))
        self._pending = None
        self._answered = (step, out)
        if delay <= 0.0:
            self._publish(out)
        else:
            self.one_shot(delay, lambda: self._publish(out))

    def _publish(self, out) -> None:
        out.header.stamp = header_stamp(self.get_clock())
        self._sent = out.step
        self._reaction.publish(out)


def main(args=None):
    raise SystemExit(run_node(RigNode, args=args))


if __name__ == '__main__':
    main()
