"""The simulated rig, pressure controller and bellows are lifecycle nodes, driven through their
real lifecycle_msgs services in a real process: unconfigured or inactive they answer nothing and
move nothing, active they answer, deactivated they stop, cleaned up they release their topics.

Each node runs with autostart_lifecycle:=false, as a lifecycle manager would want it. Where a
message is sent while the node is not active, a later exchange with a *different* value for the
same step proves that the first one was never applied (a step applied once is never re-applied
with another value: the step gate, the interlock).
"""

import pytest
from airspring_msgs.msg import (DisplacementCommand, PressureMeasurement, PressureSetpoint,
                                ReactionMeasurement)
from lifecycle_msgs.msg import State, Transition

from airspring_core import topology
from airspring_core.parameters import SPRING_PARAMETERS
from airspring_core.specimens.bellows import make_spring
from airspring_integrator.processes import NodeProcess
from airspring_ros import qos
from rostest import lifecycle, ros_node, spin_until  # lifecycle: the client both backends answer

QUIET = 1.0  # [s] spun while a node that is not active must stay silent


@pytest.fixture
def start():
    procs = []

    def run(exe, *params):
        args = ['-p', 'autostart_lifecycle:=false']
        for p in params:
            args += ['-p', p]
        procs.append(NodeProcess('airspring_rig_sim', exe, ros_args=args))
        return procs[-1]
    yield run
    for p in procs:
        assert p.stop() in (0, -2)


def rig_probe(node):
    """What a probe of the rig needs: the strokes it sends the specimen and the reactions it
    publishes (lists), and publishers of its commands and of the specimen's force."""
    strokes, reactions = [], []
    node.create_subscription(DisplacementCommand, topology.SPECIMEN_STROKE, strokes.append,
                             qos(topology.STEP_QOS))
    node.create_subscription(ReactionMeasurement, topology.REACTION, reactions.append,
                             qos(topology.STEP_QOS))
    cmd = node.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                qos(topology.STEP_QOS))
    force = node.create_publisher(ReactionMeasurement, topology.SPECIMEN_FORCE,
                                  qos(topology.STEP_QOS))
    return strokes, reactions, cmd, force


def test_rig_takes_commands_only_while_active(start):
    proc = start('rig')
    with ros_node('rig_probe') as (node, executor):
        strokes, reactions, cmd, force = rig_probe(node)
        transition, state = lifecycle(node, executor, 'rig')

        def quiet():
            spin_until(executor, lambda: False, QUIET)
            return not strokes[n_strokes:] and not reactions[n_reactions:]
        n_strokes = n_reactions = 0

        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        cmd.publish(DisplacementCommand(step=0, stroke=0.004))
        assert quiet() and cmd.get_subscription_count() == 0
        assert node.count_publishers(topology.SPECIMEN_STROKE) == 0

        assert transition(Transition.TRANSITION_CONFIGURE)
        assert state() == State.PRIMARY_STATE_INACTIVE
        # Its sim-side subscription exists, its command subscription not yet.
        assert spin_until(executor, lambda: force.get_subscription_count() == 1, 20.0)
        cmd.publish(DisplacementCommand(step=0, stroke=0.004))
        force.publish(ReactionMeasurement(step=0, stroke=0.004, force=999.0))
        assert quiet() and cmd.get_subscription_count() == 0

        assert transition(Transition.TRANSITION_ACTIVATE)
        assert state() == State.PRIMARY_STATE_ACTIVE
        assert spin_until(executor, lambda: cmd.get_subscription_count() == 1, 20.0)
        cmd.publish(DisplacementCommand(step=0, stroke=0.002))
        assert spin_until(executor, lambda: len(strokes) == 1, 20.0)
        force.publish(ReactionMeasurement(step=0, stroke=0.002, force=1234.5))
        assert spin_until(executor, lambda: len(reactions) == 1, 20.0)
        cmd.publish(DisplacementCommand(step=1, stroke=0.003))  # in progress at deactivation
        assert spin_until(executor, lambda: len(strokes) == 2, 20.0)

        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert state() == State.PRIMARY_STATE_INACTIVE
        assert spin_until(executor, lambda: cmd.get_subscription_count() == 0, 20.0)
        n_strokes, n_reactions = len(strokes), len(reactions)
        force.publish(ReactionMeasurement(step=1, stroke=0.003, force=777.0))  # dropped
        cmd.publish(DisplacementCommand(step=2, stroke=0.005))  # nobody takes it
        assert quiet()

        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: cmd.get_subscription_count() == 1, 20.0)
        force.publish(ReactionMeasurement(step=1, stroke=0.003, force=2000.0))
        assert spin_until(executor, lambda: len(reactions) == 2, 20.0)

        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert transition(Transition.TRANSITION_CLEANUP)
        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        assert spin_until(executor, lambda: node.count_publishers(topology.REACTION) == 0
                          and force.get_subscription_count() == 0, 20.0)
    assert [(m.step, m.stroke) for m in strokes] == [(0, 0.002), (1, 0.003)]
    assert [(m.step, m.stroke, m.force) for m in reactions] == [(0, 0.002, 1234.5),
                                                                  (1, 0.003, 2000.0)]
    assert proc.poll() is None


def test_a_reconfigured_rig_keeps_its_actuators_stroke_and_never_re_applies_a_step(start):
    """A cleanup and a new configure do not move a real rig's actuator back to zero, nor make
    it forget the steps it applied: a re-sent step is answered again with the same reaction,
    not applied again, and the next step moves from the stroke held. With `undershoot` 0.5 the
    actuator covers half of each move, so the held stroke shows where it started from (the rig
    built a fresh actuator at 0 and a fresh step gate on every configure: the re-sent step 1
    was applied again, from 0 to 4 mm)."""
    proc = start('rig', 'undershoot:=0.5')
    with ros_node('rig_probe') as (node, executor):
        strokes, reactions, cmd, force = rig_probe(node)
        transition, state = lifecycle(node, executor, 'rig')

        def up():
            assert transition(Transition.TRANSITION_CONFIGURE)
            assert transition(Transition.TRANSITION_ACTIVATE)
            assert spin_until(executor, lambda: cmd.get_subscription_count() == 1 and
                              force.get_subscription_count() == 1, 20.0)

        def step(n, stroke, f):
            s0, r0 = len(strokes), len(reactions)
            cmd.publish(DisplacementCommand(step=n, stroke=stroke))
            assert spin_until(executor, lambda: len(strokes) == s0 + 1, 20.0), strokes
            force.publish(ReactionMeasurement(step=n, stroke=strokes[-1].stroke, force=f))
            assert spin_until(executor, lambda: len(reactions) == r0 + 1, 20.0), reactions

        up()
        step(0, 0.004, 100.0)  # 0 -> 2 mm
        step(1, 0.008, 200.0)  # 2 -> 5 mm
        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert transition(Transition.TRANSITION_CLEANUP)
        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        up()
        cmd.publish(DisplacementCommand(step=1, stroke=0.008))  # the watchdog's re-send
        assert spin_until(executor, lambda: len(reactions) == 3, 20.0), reactions
        spin_until(executor, lambda: False, QUIET)
        assert len(strokes) == 2  # answered again, not moved again
        step(2, 0.010, 300.0)  # 5 -> 7.5 mm: from the stroke held
    assert [m.step for m in strokes] == [0, 1, 2]
    assert [m.stroke for m in strokes] == pytest.approx([0.002, 0.005, 0.0075], abs=1e-15)
    assert [(m.step, m.force) for m in reactions] == [(0, 100.0), (1, 200.0), (1, 200.0),
                                                      (2, 300.0)]
    assert reactions[2].header.stamp == reactions[1].header.stamp  # the very answer
    assert proc.poll() is None


def test_an_answer_a_deactivation_cancelled_goes_out_when_the_step_is_asked_again(start):
    """The rig's answer waits for its `delay`; a deactivation in that time cancels it. Asked
    again once active, the rig answers the step it applied (stamped now), and does not move
    again (it answered nothing: the test held until its abort_timeout)."""
    proc = start('rig', 'delay:=1.0')
    with ros_node('rig_probe') as (node, executor):
        strokes, reactions, cmd, force = rig_probe(node)
        transition, state = lifecycle(node, executor, 'rig')
        assert transition(Transition.TRANSITION_CONFIGURE)
        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: cmd.get_subscription_count() == 1 and
                          force.get_subscription_count() == 1, 20.0)
        cmd.publish(DisplacementCommand(step=0, stroke=0.004))
        assert spin_until(executor, lambda: len(strokes) == 1, 20.0)
        force.publish(ReactionMeasurement(step=0, stroke=0.004, force=150.0))
        spin_until(executor, lambda: False, 0.2)  # the force is in, its answer waits 1 s
        assert transition(Transition.TRANSITION_DEACTIVATE)
        spin_until(executor, lambda: False, QUIET + 0.5)
        assert not reactions  # cancelled
        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: cmd.get_subscription_count() == 1, 20.0)
        cmd.publish(DisplacementCommand(step=0, stroke=0.004))  # the watchdog's re-send
        assert spin_until(executor, lambda: len(reactions) == 1, 20.0)
        spin_until(executor, lambda: False, QUIET)
    assert [(m.step, m.force) for m in reactions] == [(0, 150.0)]
    assert reactions[0].header.stamp.sec > 0
    assert len(strokes) == 1  # applied once
    assert proc.poll() is None


def test_pressure_controller_takes_setpoints_only_while_active(start):
    proc = start('pressure_controller', 'tolerance:=0.5', 'p0_gauge:=200000.0')
    with ros_node('pc_probe') as (node, executor):
        got = []
        node.create_subscription(PressureMeasurement, topology.PRESSURE, got.append,
                                 qos(topology.STEP_QOS))
        sp = node.create_publisher(PressureSetpoint, topology.PRESSURE_SETPOINT,
                                   qos(topology.STEP_QOS))
        transition, state = lifecycle(node, executor, 'pressure_controller')
        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        sp.publish(PressureSetpoint(step=1, pressure_gauge=260000.0))
        spin_until(executor, lambda: False, QUIET)
        assert not got and node.count_publishers(topology.PRESSURE) == 0

        assert transition(Transition.TRANSITION_CONFIGURE)
        assert state() == State.PRIMARY_STATE_INACTIVE
        assert spin_until(executor, lambda: node.count_publishers(topology.PRESSURE) == 1, 20.0)
        sp.publish(PressureSetpoint(step=1, pressure_gauge=260000.0))
        spin_until(executor, lambda: False, QUIET)
        assert not got and sp.get_subscription_count() == 0

        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: sp.get_subscription_count() == 1, 20.0)
        sp.publish(PressureSetpoint(step=1, pressure_gauge=250000.0))
        assert spin_until(executor, lambda: len(got) == 1, 20.0)

        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert spin_until(executor, lambda: sp.get_subscription_count() == 0, 20.0)
        sp.publish(PressureSetpoint(step=2, pressure_gauge=330000.0))
        spin_until(executor, lambda: False, QUIET)
        assert len(got) == 1

        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: sp.get_subscription_count() == 1, 20.0)
        sp.publish(PressureSetpoint(step=2, pressure_gauge=310000.0))
        assert spin_until(executor, lambda: len(got) == 2, 20.0)

        assert transition(Transition.TRANSITION_DEACTIVATE)
        assert transition(Transition.TRANSITION_INACTIVE_SHUTDOWN)
        assert state() == State.PRIMARY_STATE_FINALIZED
        assert spin_until(executor, lambda: node.count_publishers(topology.PRESSURE) == 0, 20.0)
    assert [m.step for m in got] == [1, 2]
    for m, p in zip(got, (250000.0, 310000.0)):
        assert m.settled and abs(m.pressure_gauge - p) <= 0.5
    assert proc.poll() is None


def test_bellows_answers_only_while_active(start):
    proc = start('bellows')
    spring = make_spring({p.name: p.default for p in SPRING_PARAMETERS})
    with ros_node('bellows_probe') as (node, executor):
        forces = []
        node.create_subscription(ReactionMeasurement, topology.SPECIMEN_FORCE, forces.append,
                                 qos(topology.STEP_QOS))
        stroke = node.create_publisher(DisplacementCommand, topology.SPECIMEN_STROKE,
                                       qos(topology.STEP_QOS))
        pressure = node.create_publisher(PressureMeasurement, topology.PRESSURE,
                                         qos(topology.STEP_QOS))
        transition, state = lifecycle(node, executor, 'bellows')

        def send(step, s, p):
            stroke.publish(DisplacementCommand(step=step, stroke=s))
            pressure.publish(PressureMeasurement(step=step, pressure_gauge=p, settled=True))

        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        assert stroke.get_subscription_count() == 0
        assert transition(Transition.TRANSITION_CONFIGURE)
        # Inactive, it hears the stroke and the pressure, and applies neither.
        assert spin_until(executor, lambda: stroke.get_subscription_count() == 1
                          and pressure.get_subscription_count() == 1, 20.0)
        send(0, 0.010, 300000.0)
        spin_until(executor, lambda: False, QUIET)
        assert not forces

        assert transition(Transition.TRANSITION_ACTIVATE)
        send(0, 0.005, 250000.0)
        assert spin_until(executor, lambda: len(forces) == 1, 20.0)
        assert transition(Transition.TRANSITION_DEACTIVATE)
        send(1, 0.020, 400000.0)
        spin_until(executor, lambda: False, QUIET)
        assert len(forces) == 1
        assert transition(Transition.TRANSITION_ACTIVATE)
        send(1, 0.015, 280000.0)
        assert spin_until(executor, lambda: len(forces) == 2, 20.0)
    assert [(m.step, m.stroke) for m in forces] == [(0, 0.005), (1, 0.015)]
    # F = p_gauge A(s) of the spring model at the values sent while active.
    assert forces[0].force == pytest.approx(spring.force_at_pressure(0.005, 250000.0), rel=1e-12)
    assert forces[1].force == pytest.approx(spring.force_at_pressure(0.015, 280000.0), rel=1e-12)
    assert forces[1].force > forces[0].force > 0.0
    assert proc.poll() is None


def test_a_bellows_answer_a_deactivation_cancelled_goes_out_when_the_step_is_asked_again(start):
    """With its own air (specimen_gas=state) the bellows holds each step for `hold_time` of lab
    time before it answers; a deactivation in that time cancels the answer. Asked again once
    active (the rig's re-send of the stroke), it answers the step it applied, stamped now, and
    does not apply it again: the answer is the step's gas at the first stroke (before, nothing
    went out and the test held until its abort_timeout)."""
    proc = start('bellows', 'specimen_gas:=state', "regulator:='off'",
                  'hold_time:=1.0', 'time_scale:=1.0')
    with ros_node('bellows_probe') as (node, executor):
        forces, pressures = [], []
        node.create_subscription(ReactionMeasurement, topology.SPECIMEN_FORCE, forces.append,
                                 qos(topology.STEP_QOS))
        node.create_subscription(PressureMeasurement, topology.SPECIMEN_PRESSURE,
                                 pressures.append, qos(topology.STEP_QOS))
        stroke = node.create_publisher(DisplacementCommand, topology.SPECIMEN_STROKE,
                                       qos(topology.STEP_QOS))
        setpoint = node.create_publisher(PressureSetpoint, topology.SPECIMEN_PRESSURE_SETPOINT,
                                         qos(topology.STEP_QOS))
        transition, state = lifecycle(node, executor, 'bellows')
        assert transition(Transition.TRANSITION_CONFIGURE)
        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: stroke.get_subscription_count() == 1
                          and setpoint.get_subscription_count() == 1, 20.0)
        setpoint.publish(PressureSetpoint(step=0, pressure_gauge=200000.0))
        stroke.publish(DisplacementCommand(step=0, stroke=0.004))
        spin_until(executor, lambda: False, 0.2)  # applied; its answer waits 1 s of hold
        assert transition(Transition.TRANSITION_DEACTIVATE)
        spin_until(executor, lambda: False, QUIET + 0.5)
        assert not forces and not pressures  # cancelled
        assert transition(Transition.TRANSITION_ACTIVATE)
        assert spin_until(executor, lambda: stroke.get_subscription_count() == 1, 20.0)
        # Two re-sends, the first with another stroke: a step applied is never re-applied, and
        # each repeat gets the applied step's answer (the cancelled one, then that again).
        stroke.publish(DisplacementCommand(step=0, stroke=0.009))
        stroke.publish(DisplacementCommand(step=0, stroke=0.004))
        assert spin_until(executor, lambda: len(forces) == 2 and pressures, 20.0)
        spin_until(executor, lambda: False, QUIET)
    assert [(m.step, m.stroke) for m in forces] == [(0, 0.004), (0, 0.004)]
    assert forces[0] == forces[1]  # the same answer, stamp and all
    assert [m.step for m in pressures] == [0]
    assert forces[0].header.stamp.sec > 0 and pressures[0].header.stamp.sec > 0
    assert forces[0].force > 0.0 and pressures[0].pressure_gauge > 0.0
    assert proc.poll() is None
