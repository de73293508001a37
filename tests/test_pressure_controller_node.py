"""An airspring_msgs message exchanged with a node executable running in its own process."""

import pytest
from airspring_msgs.msg import LimitEvent, PressureMeasurement, PressureSetpoint

from airspring_integrator.processes import NodeProcess
from airspring_core import topology
from airspring_ros import qos
from rostest import match_reports, matched, ros_node, spin_until


@pytest.fixture
def controller():
    proc = NodeProcess('airspring_rig_sim', 'pressure_controller', ros_args=[
        '-p', 'tolerance:=0.5', '-p', 'p0_gauge:=200000.0'])
    yield proc
    proc.stop()


def test_setpoints_answered_for_the_same_step_over_dds(controller):
    with ros_node('pc_probe') as (node, executor):
        got, events = [], []
        node.create_subscription(PressureMeasurement, topology.PRESSURE, got.append,
                                 qos(topology.STEP_QOS))
        node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                 qos(topology.LATCHED_QOS))
        reports = match_reports(node)
        pub = node.create_publisher(PressureSetpoint, topology.PRESSURE_SETPOINT,
                                    qos(topology.STEP_QOS))
        # Each set-point is answered once: the controller's writer must have matched this
        # probe, by its own count (this probe seeing the writer would not show it).
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                          and matched(reports, 'pressure_controller', '/pressure') >= 1,
                          20.0), reports
        setpoints = {1: 250000.0, 2: 310000.5, 3: 180000.0}
        for step, p in setpoints.items():
            pub.publish(PressureSetpoint(step=step, pressure_gauge=p))
            assert spin_until(executor, lambda: len(got) >= step, 10.0)
        # Another value for the applied step is refused (the node's interlock), never applied;
        # a repeated set-point is answered again with the same value, never re-applied.
        pub.publish(PressureSetpoint(step=3, pressure_gauge=999999.0))
        pub.publish(PressureSetpoint(step=3, pressure_gauge=180000.0))
        assert spin_until(executor, lambda: len(got) >= 4 and events, 10.0)
    assert [m.step for m in got] == [1, 2, 3, 3]
    assert [(e.node, e.limit, e.step, e.value) for e in events] == [
        ('pressure_controller', 'sequence', 3, 999999.0)]
    for m in got[:3]:
        assert m.settled
        assert abs(m.pressure_gauge - setpoints[m.step]) <= 0.5
    assert got[3].pressure_gauge == got[2].pressure_gauge
