"""Simulated electro-pneumatic pressure regulator node.

Subscribes to the integrator's pressure set-points, drives the bellows pressure with first-order
dynamics (`regulator.FirstOrderRegulator`) and publishes the measured gauge pressure for the same
step once settled. With `time_scale` > 0 the settling takes that fraction of its simulated time on
the wall clock (a one-shot timer; the callback never blocks). A repeated set-point is answered
again, never re-applied; every other one is checked by the node's own interlock
(airspring_core.interlock: max_pressure, the step sequence, the test's tag), and a refused one
never changes the pressure and is published as a LimitEvent naming the node.

regulator=valve or off (specimen_gas=state): the valve acts on the bellows' own air, so it lives
in the bellows node; this node keeps its interface (PressureSetpoint in, PressureMeasurement out,
same topics and QoS), its interlock and its step gate, forwards each admitted set-point on
`specimen/pressure_setpoint` and relays the bellows' measured pressure of the same step (both
tagged, bound to their topics: a pressure from anyone but the test's bellows is refused).

A lifecycle node (airspring_rig_sim.lifecycle): set-points are taken only while it is active.
"""

from airspring_core import interlock
from airspring_msgs.msg import LimitEvent, PressureMeasurement, PressureSetpoint

from airspring_core import topology
from airspring_core.parameters import (GAS_PARAMETERS, REGULATOR_PARAMETERS, RIG_PARAMETERS,
                                       SAFETY_PARAMETERS, SPRING_PARAMETERS, check_gas, pick)
from airspring_core.rig.regulator import FirstOrderRegulator
from airspring_core.step_gate import IGNORED, REPEAT, StepGate
from airspring_ros import header_stamp, publish_refusal, run_node
from airspring_rig_sim.lifecycle import SimLifecycleNode


class PressureControllerNode(SimLifecycleNode):
    """The simulated regulator: one PressureMeasurement per PressureSetpoint, same step (a
    lifecycle node: airspring_rig_sim.lifecycle)."""

    def __init__(self, **node_args):
        super().__init__('pressure_controller', (
            *REGULATOR_PARAMETERS, *pick(SPRING_PARAMETERS, 'p0_gauge'),
            *pick(GAS_PARAMETERS, 'specimen_gas'), *pick(RIG_PARAMETERS, 'time_scale'),
            *SAFETY_PARAMETERS), **node_args)
        check_gas(self.cfg)
        # Built once, as the hardware bridge's: a trip stays latched across cleanup/configure.
        self._interlock = interlock.for_node(
            self.get_name(), topology.PRESSURE_SETPOINT_TYPE, self.cfg,
            self.resolve_topic_name)
        # With regulator=off the bellows is sealed on its own air: nothing acts on the
        # set-point, which may fall below ambient as the gas expands (loop._below_ambient).
        self._interlock.below_ambient = self.cfg['regulator'] == 'off'
        if self._interlock.signer is None:
            self.get_logger().warn(interlock.UNAUTHENTICATED)
        # The set-point forwarded to the bellows and its pressure carry the test's tag as well,
        # bound to these topics (regulator=valve or off).
        self._specimen_topics = (self.resolve_topic_name(topology.SPECIMEN_PRESSURE_SETPOINT),
                                 self.resolve_topic_name(topology.SPECIMEN_PRESSURE))
        self._gate = None  # made by the first configure, with the regulator: see configure
        self.autostart(self._interlock)

    def configure(self) -> None:
        cfg = self.cfg
        if self._gate is None:
            # The first configure makes the regulator and the test's state; a cleanup and a new
            # configure keep them (the bellows keeps its pressure): a repeated set-point is
            # answered again, never re-applied.
            self._forward = cfg['regulator'] != 'ideal'  # the bellows' valve (or none) acts
            self._regulator = FirstOrderRegulator(
                time_constant=cfg['time_constant'], tolerance=cfg['tolerance'],
                max_settle_time=cfg['max_settle_time'],
                initial_pressure_gauge=(cfg['p0_gauge'] if cfg['start_pressure_gauge'] == -1.0
                                        else cfg['start_pressure_gauge']),
                max_pressure_gauge=cfg['max_pressure_gauge'])
            self._time_scale = cfg['time_scale']
            self._last = None  # (step, PressureMeasurement) of the last answered set-point
            self._sent = None  # the step whose answer went out last (after its settling)
            self._gate = StepGate(topology.PRESSURE_SETPOINT)
            self._forwarded = None  # step of the last set-point forwarded to the bellows
        self._limit_pub = self.publisher(LimitEvent, topology.LIMIT_EVENT, topology.LATCHED_QOS)
        self._pub = self.publisher(PressureMeasurement, topology.PRESSURE, topology.STEP_QOS)
        self._to_specimen = self.publisher(PressureSetpoint, topology.SPECIMEN_PRESSURE_SETPOINT,
                                           topology.STEP_QOS)
        self.subscription(PressureMeasurement, topology.SPECIMEN_PRESSURE,
                          self._on_specimen_pressure, topology.STEP_QOS)

    def inputs(self) -> None:
        if self._last is not None and self._sent != self._last[0]:
            # an answer that a deactivation cancelled: a repeat of its step now gets it
            self._last[1].header.stamp = header_stamp(self.get_clock())
            self._sent = self._last[0]
        self.command_subscription(PressureSetpoint, topology.PRESSURE_SETPOINT,
                                  self._on_setpoint, topology.STEP_QOS)

    def _on_setpoint(self, msg: PressureSetpoint) -> None:
        verdict = self._interlock.check(msg)
        if verdict.kind == interlock.REFUSE:
            publish_refusal(self, self._limit_pub, verdict.refusal)
            return
        verdict = self._gate.check(msg.step, pressure_gauge=msg.pressure_gauge)
        if verdict == REPEAT:
            # A repeated set-point (e.g. after an integrator restart): answer again, do not re-apply.
            if self._last is not None and self._last[0] == msg.step and \
                    self._sent == msg.step:  # (else it goes out when its settling ends)
                self._pub.publish(self._last[1])
            return
        if verdict == IGNORED:
            self.get_logger().warn(f'ignored: {self._gate.reason} [Pa]')
            return
        if self._forward:
            self._gate.applied(msg.step)
            self._forwarded = msg.step
            out = PressureSetpoint(header=msg.header, step=msg.step,
                                   pressure_gauge=msg.pressure_gauge)
            self._to_specimen.publish(self._interlock.sign(
                topology.PRESSURE_SETPOINT_TYPE, self._specimen_topics[0], out))
            return
        try:
            result = self._regulator.settle(msg.pressure_gauge)
        except ValueError as exc:
            self.get_logger().warn(f'set-point for step {msg.step} rejected: {exc}')
            return
        self._gate.applied(msg.step)
        out = PressureMeasurement()
        out.step = msg.step
        out.pressure_gauge = result.pressure_gauge
        out.settled = result.settled
        self._interlock.sign_answer(out)
        self._last = (msg.step, out)
        delay = result.settle_time * self._time_scale
        if delay <= 0.0:
            self._publish(out)
        else:
            self.one_shot(delay, lambda: self._publish(out))

    def _on_specimen_pressure(self, msg: PressureMeasurement) -> None:
        """The bellows' pressure of the forwarded step: relayed once, kept for a repeat (with
        the test's tag: anyone else's is refused)."""
        refusal = self._interlock.check_answer(topology.PRESSURE_TYPE, self._specimen_topics[1],
                                               msg)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
            return
        if not self._forward or msg.step != self._forwarded or (
                self._last is not None and self._last[0] == msg.step):
            return
        out = self._interlock.sign_answer(PressureMeasurement(
            step=msg.step, pressure_gauge=msg.pressure_gauge, settled=msg.settled))
        self._last = (msg.step, out)
        self._publish(out)

    def _publish(self, out: PressureMeasurement) -> None:
        out.header.stamp = header_stamp(self.get_clock())
        self._sent = out.step
        self._pub.publish(out)


def main(args=None):
    raise SystemExit(run_node(PressureControllerNode, args=args))


if __name__ == '__main__':
    main()
