"""Hardware test machine node: the `rig` of the graph, backed by a test-machine driver.

Same topics, types and QoS as the simulated rig (airspring_core.topology): it subscribes to the
integrator's DisplacementCommand and publishes the ReactionMeasurement of the same step. For each
new step the worker commands the move with its step index (the device's sequence register) and
reads the machine's state back in the same exchange, polls until the machine echoes the step in
position, and (with `hw.wait_for_pressure`) makes sure stroke and force were read once the
pressure of that step had been measured, because the load cell reads the force at the regulated
pressure. A machine that takes time to move is moved at once (the move overlaps the regulator's
settling) and read again when the pressure came in after the move went out; a machine whose last
move was finished within its own exchange is moved once the pressure is in, the move and the read
in one exchange. It checks stroke and force (finite, within the device's range, stroke within
`hw.stroke_tolerance` of the command) and publishes them. A repeated command for the last
answered step is answered again, never re-applied; one for the step in progress is ignored.
"""

import threading

from airspring_msgs.msg import DisplacementCommand, PressureMeasurement, ReactionMeasurement

from airspring_hw_bridge.bridge_node import BridgeNode
from airspring_hw_bridge.drivers import DeviceError
from airspring_core import topology
from airspring_ros import publish_refusal, qos, run_node


class HwRigNode(BridgeNode):
    """The test machine behind the rig interface."""

    role = 'test_machine'
    command_type = topology.DISPLACEMENT_COMMAND_TYPE
    device_name = 'test machine'

    def __init__(self):
        self._pressure_step = -1
        self._pressure_seen = threading.Condition()
        self._moves_at_once = False  # the last move was finished within its own exchange
        super().__init__('rig')

    def make_output(self):
        return self.create_publisher(ReactionMeasurement, topology.REACTION, qos(topology.STEP_QOS))

    def make_inputs(self) -> list:
        self._pressure_topic = self.resolve_topic_name(topology.PRESSURE)
        return [
            self.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                     lambda m: self.take(m.step, m.stroke, 'stroke command', m),
                                     qos(topology.STEP_QOS)),
            self.create_subscription(PressureMeasurement, topology.PRESSURE, self._on_pressure,
                                     qos(topology.STEP_QOS)),
        ]

    def _on_pressure(self, msg: PressureMeasurement) -> None:
        # (only the test's pressure controller's: a stranger's would release hw.wait_for_pressure)
        refusal = self.interlock.check_answer(topology.PRESSURE_TYPE,
                                              self._pressure_topic, msg)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
            return
        with self._pressure_seen:
            self._pressure_step = max(self._pressure_step, msg.step)
            self._pressure_seen.notify_all()

    def on_device_active(self) -> None:
        if self.interlock.last is None:
            # Before its first command: should that be a step after 0 (a restarted bridge, a
            # --resume), its increment is the move from where the actuator is, as every later
            # one is (interlock.Interlock.reference).
            stroke = self.driver.read_stroke()
            with self._lock:
                self.interlock.reference = stroke
            first = 'a first command' if self.interlock.restarted else \
                'a first command after step 0'
            self.get_logger().info(f'actuator at {stroke:.6g} m: {first} has its increment '
                                   'checked from there')
        self.driver.hold(False)

    def on_device_inactive(self) -> None:
        self.driver.hold(True)

    def run_step(self, step: int, stroke: float):
        # The move and the machine's state in one exchange (one Modbus request with function 23).
        # If the pressure of this step was already measured when the move went out, that state
        # was read at the regulated pressure and is the measurement; otherwise wait for the
        # pressure and read the state once more. A machine whose last move was finished within
        # the exchange that commanded it gains nothing from moving before the pressure is in
        # (that state would be read again): its move waits for the pressure and goes out with
        # the read, one exchange per step. A machine that takes time to move is moved at once,
        # its move overlapping the regulator's settling.
        wait = self.cfg['hw.wait_for_pressure']
        with self._pressure_seen:
            pressure_in = self._pressure_step >= step
        if wait and not pressure_in and self._moves_at_once:
            if not self._await_pressure(step):
                return None
            pressure_in = True
        first = self.driver.move_and_sample(step, stroke)
        self._moves_at_once = first.status.step == step and not first.status.fault
        got = self.poll_done(step, first, self.driver.sample)
        if got is None:
            return None
        if wait and not pressure_in:
            if not self._await_pressure(step):
                return None
            got = self.poll_done(step, None, self.driver.sample)
            if got is None:
                return None
        measured, force = got.stroke, got.force
        refusal = self.interlock.check_force(step, force)
        if refusal is not None:
            publish_refusal(self, self._limit_pub, refusal)
        tol = self.cfg['hw.stroke_tolerance']
        if abs(measured - stroke) > tol:
            raise DeviceError(f'following error at step {step}: measured stroke {measured:.6g} m'
                              f', commanded {stroke:.6g} m (hw.stroke_tolerance {tol:g} m)')
        return ReactionMeasurement(step=step, stroke=measured, force=force)

    def _await_pressure(self, step: int) -> bool:
        """Wait until the pressure of `step` has been measured; False if the node is stopping."""
        with self._pressure_seen:
            while self._pressure_step < step:
                if self._stop.is_set():
                    return False
                self._pressure_seen.wait(0.05)
        return True


def main(args=None):
    raise SystemExit(run_node(HwRigNode, args=args))


if __name__ == '__main__':
    main()
