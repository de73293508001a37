"""`airspring run --compose`: the integrator and the nodes of its backend in one process.

One executor, several nodes, as a component container runs them: the backend's nodes are
components named in `topology.COMPONENTS` and loaded by name (this package imports no other
package's nodes), built in that order from the same parameters file, then the integrator. Every
check stays where it was: the rig and the pressure controller verify the authentication tag of
each command and set-point and apply their interlocks and step gates, and the integrator keeps
its step gate and the recorder's commit gate. The recorder runs in a process of its own, or,
for the sim backend, in this one too (`integrator_sim_recorded`, what `airspring run --compose`
starts for a simulated test). A structure of several specimens (a vehicle's corners) gets each
specimen's rig, bellows and pressure controller in its namespace (`--specimens`, below), so the
whole test is one process: every corner's messages are handed over in-process between the
nodes of its own namespace and the integrator.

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

import json
import sys
import time

from airspring_core import topology
from airspring_ros import LocalDelivery, load_component, run_nodes

# The process's own argument (before --ros-args): the specimens it holds, as a JSON object of
# specimen name -> that specimen's ROS arguments (its namespace, its spring's p0_gauge, ...), in
# the order they are built (run.specimen_nodes makes them).
SPECIMENS_OPTION = '--specimens'


def factories(backend: str = 'sim', record: bool = False, specimens=None) -> list:
    """The node classes of the composed process of `backend` (with `record`, the recorder
    first), in the order they are built; with `specimens` ({name: ROS args}), the backend's
    nodes once per specimen, each with its own arguments (its namespace among them)."""
    from airspring_integrator.integrator_node import IntegratorNode
    from airspring_integrator.recorder_node import Recorder
    classes = [load_component(name) for name in topology.COMPONENTS[backend]]
    if specimens:
        classes = [_corner_node(cls, name, args)
                   for name, args in specimens.items() for cls in classes]
    return [Recorder] * record + classes + [IntegratorNode]


def _corner_node(cls, specimen: str, args):
    """The factory of `cls` in specimen's namespace with its ROS arguments; a bad parameter of
    it is a ValueError that names the specimen ('specimen fl: ...')."""
    def build():
        try:
            return cls(cli_args=['--ros-args', *args])
        except ValueError as exc:
            raise ValueError(f'specimen {specimen}: {exc}') from None
    return build


def specimens_argument(argv) -> dict:
    """The `--specimens JSON` of a command line (before --ros-args), {} if absent; a bad one is
    a ValueError naming the option."""
    argv = list(argv)
    ros = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    if SPECIMENS_OPTION not in argv[:ros]:
        return {}
    i = argv.index(SPECIMENS_OPTION)
    try:
        value = json.loads(argv[i + 1])
    except (IndexError, json.JSONDecodeError) as exc:
        raise ValueError(f'{SPECIMENS_OPTION} takes a JSON object of specimen -> ROS arguments '
                         f'({exc})') from None
    if not isinstance(value, dict) or not all(
            isinstance(v, list) and all(isinstance(a, str) for a in v) for v in value.values()):
        raise ValueError(f'{SPECIMENS_OPTION} takes a JSON object of specimen -> list of ROS '
                         f'arguments, not {argv[i + 1]!r}')
    if not value:
        raise ValueError(f'{SPECIMENS_OPTION} names no specimen')
    for name in value:
        if not name:
            raise ValueError(f'{SPECIMENS_OPTION}: a specimen needs a name (a namespace)')
        topology.specimen_namespace(name)  # lower_snake_case, or a ValueError naming it
    return value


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
    reports in process (the commit reports on DDS only while another process reads them), the
    status thinned on DDS (`StatusThinning`) and, when every node the
    integrator waits for is in the process (no live view apart; `airspring run`'s monitor
    aside), the test started as soon as its peers are ready (no settling time for other
    processes' endpoints)."""
    from airspring_integrator.integrator_node import IntegratorNode
    from airspring_integrator.recorder_node import Recorder
    recorders = [n for n in nodes if isinstance(n, Recorder)]
    _check_specimens(nodes)
    if not recorders:
        return LocalDelivery(nodes, topology.COMPOSED_LOCAL_TOPICS)
    # (`airspring run`'s monitor is elsewhere, but only reads the status, and the integrator
    # checks that its status writer has matched it)
    here = {topology.node_key(node.get_name(), node.get_namespace()) for node in nodes} | \
        {topology.MONITOR}
    for node in nodes:
        if isinstance(node, IntegratorNode) and all(n in here for n in node.wait_for):
            node.start_settle = 0.0  # every peer is here: nothing else has to match first
    return LocalDelivery(nodes, specimens_topics(nodes, topology.COMPOSED_LOCAL_TOPICS)
                         + (topology.RECORDER_COMMITTED, topology.RECORDER_FINAL),
                         recorders=recorders, thin={topology.STATUS: StatusThinning()},
                         quiet=(topology.RECORDER_COMMITTED,))


def _check_specimens(nodes) -> None:
    """The specimens whose nodes are in the process are the integrator's, or a ValueError
    names both (a corner it does not command, or one it commands that is missing)."""
    from airspring_integrator.integrator_node import IntegratorNode
    here = tuple(dict.fromkeys(n.get_namespace().strip('/') for n in nodes
                               if not isinstance(n, IntegratorNode) and n.get_namespace() != '/'))
    for node in nodes:
        if isinstance(node, IntegratorNode):
            wanted = tuple(s for s in node.specimens if s)
            if here and here != wanted:
                raise ValueError(f'{SPECIMENS_OPTION} names the specimens {", ".join(here)}, '
                                 f'the test has {", ".join(wanted) or "one, un-namespaced"}')


def specimens_topics(nodes, topics) -> tuple:
    """`topics` as the nodes of the root namespace name them for every specimen whose nodes
    are among `nodes` ('fl/reaction' for the namespace /fl; 'reaction' for the SDOF's)."""
    specimens = dict.fromkeys(node.get_namespace().strip('/') for node in nodes)
    return tuple(topology.specimen_topic(s, t) for s in specimens for t in topics)


def main(args=None):
    """`integrator_sim_composed`: the integrator with the simulated rig, bellows and pressure
    controller."""
    raise SystemExit(run_nodes(factories('sim'), args=args, setup=deliver_locally))


def main_recorded(args=None):
    """`integrator_sim_recorded`: the recorder, the integrator and the simulated rig, bellows
    and pressure controller in one process (parameter `bag` as for `recorder`)."""
    argv = sys.argv if args is None else args
    try:
        specimens = specimens_argument(argv)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        raise SystemExit(topology.EXIT_BAD_PARAMETER) from None
    raise SystemExit(run_nodes(factories('sim', record=True, specimens=specimens), args=args,
                               setup=deliver_locally))


def main_hw(args=None):
    """`integrator_hw_composed`: the integrator with the hardware rig and pressure controller."""
    raise SystemExit(run_nodes(factories('hw'), args=args))


if __name__ == '__main__':
    main()
