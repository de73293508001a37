"""time_scale applies with specimen_gas=state too: the bellows node holds its answer for the lab
time of the valve's settling and of hold_time, times time_scale, on the wall clock.

A lower bound only (a busy machine can only make the answer later): with hold_time = 4 s and
time_scale = 0.5 the force of a step cannot come back sooner than 2 s after its inputs.
"""

import time

import pytest
from airspring_msgs.msg import DisplacementCommand, PressureSetpoint, ReactionMeasurement

from airspring_core import topology
from airspring_core.parameters import GAS_PARAMETERS, SPRING_PARAMETERS
from airspring_core.specimens.bellows import make_spring
from airspring_core.specimens.gas import GasSpecimen
from airspring_integrator.processes import NodeProcess
from airspring_ros import qos
from rostest import match_reports, matched, ros_node, spin_until

HOLD, SCALE, STROKE, RATE = 4.0, 0.5, 0.01, 0.05


def test_the_bellows_answers_after_its_lab_time_times_time_scale(tmp_path):
    log = open(tmp_path / 'bellows.log', 'w')
    proc = NodeProcess('airspring_rig_sim', 'bellows', ros_args=[
        '-p', 'specimen_gas:=state', '-p', "regulator:='off'", '-p', f'hold_time:={HOLD}',
        '-p', f'time_scale:={SCALE}', '-p', f'rate_limit:={RATE}'], log=log)
    try:
        with ros_node('gas_probe') as (node, executor):
            forces = []
            node.create_subscription(ReactionMeasurement, topology.SPECIMEN_FORCE,
                                     lambda m: forces.append((time.monotonic(), m)),
                                     qos(topology.STEP_QOS))
            stroke = node.create_publisher(DisplacementCommand, topology.SPECIMEN_STROKE,
                                           qos(topology.STEP_QOS))
            setpoint = node.create_publisher(PressureSetpoint,
                                             topology.SPECIMEN_PRESSURE_SETPOINT,
                                             qos(topology.STEP_QOS))
            reports = match_reports(node)
            # the one answer goes out once: the bellows' writer must have matched this probe
            assert spin_until(executor, lambda: stroke.get_subscription_count() == 1
                              and setpoint.get_subscription_count() == 1
                              and matched(reports, 'bellows', '/specimen/force') == 1,
                              60.0), reports
            setpoint.publish(PressureSetpoint(step=0, pressure_gauge=2.0e5))
            stroke.publish(DisplacementCommand(step=0, stroke=STROKE))
            sent = time.monotonic()
            assert spin_until(executor, lambda: forces, 60.0)
    finally:
        proc.stop()
        log.close()
    arrived, msg = forces[0]
    assert arrived - sent >= HOLD * SCALE
    # The answer is the one of the air moved to the stroke and held hold_time (no valve).
    spring = {p.name: p.default for p in SPRING_PARAMETERS}
    gas = GasSpecimen(make_spring(spring), p0_gauge=spring['p0_gauge'],
                      p_ambient=spring['p_ambient'],
                      thermal_time_constant={p.name: p.default for p in GAS_PARAMETERS}[
                          'thermal_time_constant'])
    gas.move_to(STROKE, STROKE / RATE)
    gas.hold(HOLD)
    assert (msg.step, msg.stroke) == (0, STROKE)
    assert msg.force == pytest.approx(gas.force, rel=1e-12)
