"""Hardware pressure-controller node: the `pressure_controller` of the graph, on a regulator.

Same topics, types and QoS as the simulated pressure controller (airspring_core.topology): it
subscribes to PressureSetpoint and publishes the PressureMeasurement of the same step. For each
new step the worker writes the set-point with its step index and reads the regulator's state back
in the same exchange, polls until the regulator echoes the step (settled, or given up: `settled`
false), and publishes the checked pressure of that last read. A
repeated set-point for the last answered step is answered again, never re-applied.
"""

from airspring_msgs.msg import PressureMeasurement, PressureSetpoint

from airspring_hw_bridge.bridge_node import BridgeNode
from airspring_core import topology
from airspring_ros import qos, run_node


class HwPressureControllerNode(BridgeNode):
    """The pressure regulator behind the pressure-controller interface."""

    role = 'pressure_regulator'
    command_type = topology.PRESSURE_SETPOINT_TYPE
    device_name = 'pressure regulator'

    def __init__(self):
        super().__init__('pressure_controller')

    def make_output(self):
        return self.create_publisher(PressureMeasurement, topology.PRESSURE, qos(topology.STEP_QOS))

    def make_inputs(self) -> list:
        return [self.create_subscription(
            PressureSetpoint, topology.PRESSURE_SETPOINT,
            lambda m: self.take(m.step, m.pressure_gauge, 'pressure set-point', m),
            qos(topology.STEP_QOS))]

    def run_step(self, step: int, pressure_gauge: float):
        # The set-point and the regulator's state in one exchange (function 23 when the map has
        # the registers contiguous); poll only while it has not settled.
        got = self.poll_done(step, self.driver.set_and_sample(step, pressure_gauge),
                             self.driver.sample)
        if got is None:
            return None
        return PressureMeasurement(step=step, pressure_gauge=got.pressure_gauge,
                                   settled=got.status.done)


def main(args=None):
    raise SystemExit(run_node(HwPressureControllerNode, args=args))


if __name__ == '__main__':
    main()
