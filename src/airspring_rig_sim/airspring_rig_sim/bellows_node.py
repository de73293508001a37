"""Simulated specimen node: the air spring at the held stroke and the regulated pressure.

specimen_gas=imposed: the restoring force at the stroke held for step n uses the pressure the
regulator reports for step n (the paper's procedure: the thermodynamics are imposed by the
pressure controller, the geometry is the specimen's): F = p_gauge * A(s) from the spring model
(`bellows_model.make_spring`).

specimen_gas=state: the air is a state of this node (`specimens.gas.GasSpecimen`: mass,
temperature, wall heat transfer), and so is the valve that acts on it (`rig.valve.ValveRegulator`,
regulator=valve; none with regulator=off). Step n, once its stroke (from the rig) and its
set-point (forwarded by the pressure controller on `specimen/pressure_setpoint`) are both in: the
actuator ramps to the stroke at `rate_limit`, the valve settles the pressure (or not, within
`max_settle_time`), the stroke and pressure are held `hold_time`, then the force p_gauge A(s) goes
to the rig and the measured pressure to the controller (`specimen/pressure`). Lab time is
virtual; with `time_scale` > 0 the settling and the hold take that fraction of it on the wall
clock (a one-shot timer) before the answers go out, as the ideal regulator's settling does.

With the test's secret (`auth_file`) what it takes and what it answers carry the test's tag,
bound to their topics, as the commands do (airspring_core.auth): a stroke, set-point or pressure
from anyone but the test's rig and pressure controller is refused (a LimitEvent, REPORT) and
never reaches the specimen, and its force and pressure are tagged for the rig and the controller,
which refuse anyone else's.

A lifecycle node (airspring_rig_sim.lifecycle): it answers only while it is active.
"""

from airspring_msgs.msg import (DisplacementCommand, LimitEvent, PressureMeasurement,
                                PressureSetpoint, ReactionMeasurement)

from airspring_core import auth, interlock, topology
from airspring_core.rig.valve import ValveRegulator
from airspring_core.specimens.bellows import make_spring
from airspring_core.specimens.gas import GasSpecimen
from airspring_core.parameters import (GAS_PARAMETERS, REGULATOR_PARAMETERS, RIG_PARAMETERS,
                                       SAFETY_PARAMETERS, SPRING_PARAMETERS, check_gas, pick,
                                       valve_arguments)
from airspring_core.step_gate import IGNORED, NEW, REPEAT, StepGate
from airspring_ros import header_stamp, publish_refusal, run_node
from airspring_rig_sim.lifecycle import SimLifecycleNode


class BellowsNode(SimLifecycleNode):
    """The simulated air spring (a lifecycle node: airspring_rig_sim.lifecycle)."""

    def __init__(self, **node_args):
        super().__init__('bellows', (*SPRING_PARAMETERS, *GAS_PARAMETERS,
                                     *pick(REGULATOR_PARAMETERS, *_GAS_REGULATOR),
                                     *pick(RIG_PARAMETERS, 'rate_limit', 'hold_time',
                                           'time_scale'),
                                     *pick(SAFETY_PARAMETERS, auth.PARAMETER)), **node_args)
        check_gas(self.cfg)
        self.ignored = 0
        self._tags = interlock.Tags(self.get_name(), auth.signer_from(self.cfg),
                                    self.resolve_topic_name, (
                                        topology.SPECIMEN_STROKE, topology.SPECIMEN_FORCE,
                                        topology.SPECIMEN_PRESSURE_SETPOINT,
                                        topology.SPECIMEN_PRESSURE, topology.PRESSURE))
        self._stroke_gate = None  # made by the first configure, with the specimen: see there
        self.autostart(self._tags)

    def configure(self) -> None:
        if self._stroke_gate is None:
            # The first configure makes the specimen (its air too) and the test's state; a
            # cleanup and a new configure keep them: a repeated stroke or set-point is answered
            # again, never re-applied.
            self._specimen()
        self._limit_pub = self.publisher(LimitEvent, topology.LIMIT_EVENT, topology.LATCHED_QOS)
        self._pub = self.publisher(ReactionMeasurement, topology.SPECIMEN_FORCE,
                                   topology.STEP_QOS)
        self._pressure_pub = self.publisher(PressureMeasurement, topology.SPECIMEN_PRESSURE,
                                            topology.STEP_QOS)
        self.subscription(DisplacementCommand, topology.SPECIMEN_STROKE, self._on_stroke,
                          topology.STEP_QOS)
        self.subscription(PressureMeasurement, topology.PRESSURE, self._on_pressure,
                          topology.STEP_QOS)
        self.subscription(PressureSetpoint, topology.SPECIMEN_PRESSURE_SETPOINT,
                          self._on_setpoint, topology.STEP_QOS)

    def _specimen(self) -> None:
        cfg = self.cfg
        self._spring = make_spring({p.name: cfg[p.name] for p in SPRING_PARAMETERS})
        self._stroke = {}    # step -> held stroke [m]
        self._pressure = {}  # step -> regulated pressure [Pa gauge] (imposed) or set-point (state)
        self._gas = None
        self._valve = None
        if cfg['specimen_gas'] == 'state':
            self._gas = GasSpecimen(self._spring, p0_gauge=cfg['p0_gauge'],
                                    p_ambient=cfg['p_ambient'],
                                    thermal_time_constant=cfg['thermal_time_constant'])
            if cfg['regulator'] == 'valve':
                self._valve = ValveRegulator(self._gas, **valve_arguments(cfg))
            self._rate_limit, self._hold_time = cfg['rate_limit'], cfg['hold_time']
            self._time_scale = cfg['time_scale']
            self._pressure_gate = StepGate(topology.SPECIMEN_PRESSURE_SETPOINT)
        else:
            self._pressure_gate = StepGate(topology.PRESSURE)
        self._last = None  # the last answered ReactionMeasurement
        self._last_pressure = None  # state: the last answered PressureMeasurement
        self._delayed = None  # state: the answer of a step that waits for its lab time
        self._stroke_gate = StepGate(topology.SPECIMEN_STROKE)  # (last: the specimen is made)

    def _untagged(self, type_name: str, topic: str, msg) -> bool:
        """True for a message without the test's id and a valid tag for `topic` (published as
        a LimitEvent, REPORT); never for one when there is no authentication."""
        refusal = self._tags.refusal(type_name, topic, msg)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
        return refusal is not None

    def _on_stroke(self, msg: DisplacementCommand) -> None:
        if self._untagged(topology.DISPLACEMENT_COMMAND_TYPE, topology.SPECIMEN_STROKE, msg):
            return
        if self._store(self._stroke_gate, self._stroke, msg.step, stroke=msg.stroke) == REPEAT:
            if self._last is not None and self._last.step == msg.step:
                self._pub.publish(self._last)  # the rig asks again: answer again, same force
            else:
                self._answer_cancelled(msg.step)

    def _answer_cancelled(self, step: int) -> None:
        """Asked again for a step whose delayed answer a deactivation cancelled: it goes out
        now (the step was applied once; it is not applied again)."""
        if self._delayed is not None and self._delayed[0] == step and not self._timers:
            self._publish_gas(*self._delayed)

    def _on_pressure(self, msg: PressureMeasurement) -> None:
        if self._gas is not None:
            return  # the air is this node's own: the controller's relay of it is not an input
        if self._untagged(topology.PRESSURE_TYPE, topology.PRESSURE, msg):
            return
        self._store(self._pressure_gate, self._pressure, msg.step,
                    pressure_gauge=msg.pressure_gauge)

    def _on_setpoint(self, msg: PressureSetpoint) -> None:
        if self._gas is None:
            self.ignored += 1
            self.get_logger().warn(f'ignored: set-point of step {msg.step} on '
                                   f'{topology.SPECIMEN_PRESSURE_SETPOINT} with specimen_gas='
                                   'imposed')
            return
        if self._untagged(topology.PRESSURE_SETPOINT_TYPE, topology.SPECIMEN_PRESSURE_SETPOINT,
                         msg):
            return
        verdict = self._store(self._pressure_gate, self._pressure, msg.step,
                              pressure_gauge=msg.pressure_gauge)
        if verdict == REPEAT and self._last_pressure is not None \
                and self._last_pressure.step == msg.step:
            self._pressure_pub.publish(self._last_pressure)
        elif verdict == REPEAT:
            self._answer_cancelled(msg.step)

    def _store(self, gate: StepGate, table: dict, step: int, **value: float) -> str:
        """Keep the first finite value per step (the step gate's rules); returns the verdict."""
        verdict = gate.admit(step, **value)
        if verdict == IGNORED:
            self.ignored += 1
            self.get_logger().warn(f'ignored: {gate.reason}')
        elif verdict == NEW:
            table[step] = next(iter(value.values()))
            self._answer(step)
        return verdict

    def _answer(self, step: int) -> None:
        if step not in self._stroke or step not in self._pressure:
            return
        stroke, p = self._stroke[step], self._pressure[step]
        # Keep only what a later step can still need (a repeated request for this one).
        self._stroke = {step: stroke}
        self._pressure = {step: p}
        if self._gas is not None:
            self._answer_gas(step, stroke, p)
            return
        try:
            force = float(self._spring.force_at_pressure(stroke, p))
        except ValueError as exc:
            self.get_logger().error(f'step {step}: no force: {exc}')
            return
        out = self._tags.sign(topology.REACTION_TYPE, topology.SPECIMEN_FORCE,
                              ReactionMeasurement(step=step, stroke=stroke, force=force))
        out.header.stamp = header_stamp(self.get_clock())
        self._last = out
        self._pub.publish(out)


    def _answer_gas(self, step: int, stroke: float, setpoint_gauge: float) -> None:
        """Step `step` on the bellows' own air: move, regulate (or not), hold, read."""
        gas = self._gas
        try:
            gas.move_to(stroke, abs(stroke - gas.stroke) / self._rate_limit)
            settled, lab_time = True, self._hold_time
            if self._valve is not None:
                result = self._valve.settle(setpoint_gauge)
                settled, lab_time = result.settled, lab_time + result.settle_time
                self._valve.hold(self._hold_time)
            else:
                gas.hold(self._hold_time)
        except ValueError as exc:
            self.get_logger().error(f'step {step}: no force: {exc}')
            return
        # The valve's settling and the hold take their lab time on the wall clock too (the rig
        # adds its actuator's move after the force comes back).
        answer = (step, gas.pressure_gauge, settled, gas.stroke, gas.force)
        delay = lab_time * self._time_scale
        if delay > 0.0:
            self._delayed = answer  # (until it goes out: a deactivation may cancel it)
            self.one_shot(delay, lambda: self._publish_gas(*answer))
        else:
            self._publish_gas(*answer)

    def _publish_gas(self, step: int, pressure_gauge: float, settled: bool, stroke: float,
                     force: float) -> None:
        stamp = header_stamp(self.get_clock())
        pressure = self._tags.sign(topology.PRESSURE_TYPE, topology.SPECIMEN_PRESSURE,
                                   PressureMeasurement(step=step, pressure_gauge=pressure_gauge,
                                                       settled=settled))
        pressure.header.stamp = stamp
        out = self._tags.sign(topology.REACTION_TYPE, topology.SPECIMEN_FORCE,
                              ReactionMeasurement(step=step, stroke=stroke, force=force))
        out.header.stamp = stamp
        self._last_pressure, self._last, self._delayed = pressure, out, None
        self._pressure_pub.publish(pressure)
        self._pub.publish(out)


# The regulator parameters the bellows needs when the valve acts on its air.
_GAS_REGULATOR = ('regulator', 'tolerance', 'max_settle_time', 'valve_sonic_conductance',
                  'valve_critical_pressure_ratio', 'valve_supply_pressure_gauge',
                  'valve_proportional_band', 'valve_integral_time', 'valve_deadband',
                  'valve_settle_window', 'valve_control_period')


def main(args=None):
    raise SystemExit(run_node(BellowsNode, args=args))


if __name__ == '__main__':
    main()
