"""`airspring run --compose`: the integrator and the nodes of its backend in one process.

One executor, several nodes, as a component container runs them: the backend's nodes are
components named in `topology.COMPONENTS` and loaded by name (this package imports no other
package's nodes), built in that order from the same parameters file, then the integrator. Every
check stays where it was: the rig and the pressure controller verify the authentication tag of
each command and set-point and apply their interlocks and step gates, and the integrator keeps
its step gate and the recorder's commit gate. The recorder runs in a process of its own, or,
for the sim backend, in this one too (`integrator_sim_recorded`, what `airspring run --compose`
starts for one specimen).

With the sim backend every message between the nodes of this process is handed over
in-process (`topology.COMPOSED_LOCAL_TOPICS`: command, set-point, reaction, pressure, the
specimen's stroke and force) and still published to DDS for the record and every other process.
The rig and the pressure controller have no DDS subscription to the command and set-point
then: a stranger's commands reach nothing in this process (the recorder still records them,
under `<topic>_rejected`), and the rig's and controller's own checks (tag, interlock, step
gate) still apply to every command the integrator hands them. With the recorder in the
process, a publication that no other process reads is not written to DDS at all: the recorder
gets its CDR bytes in-process (`airspring_ros.LocalDelivery`), and its DDS subscriptions stay,
so that it still records every other process's publications. The hardware bridge nodes keep
their device worker threads; they create their endpoints on configure and activate, so all
their topics go through DDS.
"""

import time

from airspring_core import topology
from airspring_ros import LocalDelivery, load_component, run_nodes


def factories(backend: str = 'sim', record: bool = False) -> list:
    """The node classes of the composed process of `backend` (with `record`, the recorder
    first), in the order they are built."""
    from airspring_integrator.integrator_node import IntegratorNode
    from airspring_integrator.recorder_node import Recorder
    return [Recorder] * record + [load_component(name) for name in topology.COMPONENTS[backend]] \
        + [IntegratorNode]


class StatusThinning:
    """Which of the test's statuses go to DDS when the recorder is in the process: every
    change of state or reason, and otherwise one at most every `period` [s]. The recorder
    beside the integrator records every one; the other processes (`airspring run`'s progress
    monitor, a lab's dashboard) get the state changes and a status every `period`."""

    def __init__(self, period: float = topology.COMPOSED_STATUS_PERIOD, clock=time.monotonic):
        self.period = period
        self._clock = clock
        self._last = None  # (state, reason) of the last status that went to DDS
        self._at = -float('inf')

    def __call__(self, msg) -> bool:
        now = self._clock()
        key = (msg.state, msg.reason)
        if key != self._last or now - self._at >= self.period:
            self._last, self._at = key, now
            return True
        return False


def deliver_locally(nodes) -> LocalDelivery:
    """`topology.COMPOSED_LOCAL_TOPICS` in-process between all the nodes, the integrator's
    included; with the recorder among them, to it too, with the recorder's commit and final
    reports in process, the status thinned on DDS (`StatusThinning`) and, when every node the
    integrator waits for is in the process (no live view apart; `airspring run`'s monitor
    aside), the test started as soon as its peers are ready (no settling time for other
    processes' endpoints)."""
    from airspring_integrator.integrator_node import IntegratorNode
    from airspring_integrator.recorder_node import Recorder
    recorders = [n for n in nodes if isinstance(n, Recorder)]
    if not recorders:
        return LocalDelivery(nodes, topology.COMPOSED_LOCAL_TOPICS)
    # (`airspring run`'s monitor is elsewhere, but only reads the status, and the integrator
    # checks that its status writer has matched it)
    here = {node.get_name() for node in nodes} | {topology.MONITOR}
    for node in nodes:
        if isinstance(node, IntegratorNode) and all(n in here for n in node.wait_for):
            node.start_settle = 0.0  # every peer is here: nothing else has to match first
    return LocalDelivery(nodes, topology.COMPOSED_LOCAL_TOPICS + (topology.RECORDER_COMMITTED,
                                                                  topology.RECORDER_FINAL),
                         recorders=recorders, thin={topology.STATUS: StatusThinning()})


def main(args=None):
    """`integrator_sim_composed`: the integrator with the simulated rig, bellows and pressure
    controller."""
    raise SystemExit(run_nodes(factories('sim'), args=args, setup=deliver_locally))


def main_recorded(args=None):
    """`integrator_sim_recorded`: the recorder, the integrator and the simulated rig, bellows
    and pressure controller in one process (parameter `bag` as for `recorder`)."""
    raise SystemExit(run_nodes(factories('sim', record=True), args=args, setup=deliver_locally))


def main_hw(args=None):
    """`integrator_hw_composed`: the integrator with the hardware rig and pressure controller."""
    raise SystemExit(run_nodes(factories('hw'), args=args))


if __name__ == '__main__':
    main()
