"""The test graph as data (no ROS): topic names, QoS, who publishes and subscribes what.

Sim and hardware nodes expose identical topic names, types and QoS because both read them here;
the integrator cannot tell them apart. Names are relative, so namespaces and remapping
(``--ros-args -r __ns:=/cell2``) work. ``airspring_ros.qos`` turns a :class:`QosSpec` into an
rclpy ``QoSProfile``; ``airspring run``, the graph tests, the benchmark and the integrator's
readiness check all read :data:`NODES` and :data:`BACKENDS`.
"""
import json
import re
from dataclasses import dataclass
from typing import Callable, Dict, List, Mapping, Optional, Tuple

DISPLACEMENT_COMMAND = 'displacement_command'
REACTION = 'reaction'
PRESSURE_SETPOINT = 'pressure_setpoint'
PRESSURE = 'pressure'
# The ROS types of the step loop's messages (the commands, and the answers the rig side tags).
DISPLACEMENT_COMMAND_TYPE = 'airspring_msgs/msg/DisplacementCommand'
PRESSURE_SETPOINT_TYPE = 'airspring_msgs/msg/PressureSetpoint'
REACTION_TYPE = 'airspring_msgs/msg/ReactionMeasurement'
PRESSURE_TYPE = 'airspring_msgs/msg/PressureMeasurement'
# The integrator's operator services. start_test and resume_test let a test move: they take an
# OperatorRequest (the request's type name below), tagged under the test's secret; pause_test and
# abort_test only halt it (std_srvs/Trigger: anyone may stop a test).
START_TEST = 'start_test'
PAUSE_TEST = 'pause_test'
RESUME_TEST = 'resume_test'
ABORT_TEST = 'abort_test'
AUTHORIZED_SERVICES = (START_TEST, RESUME_TEST)
OPERATOR_REQUEST_TYPE = 'airspring_msgs/srv/OperatorRequest_Request'
# Each rig-side node's own service (node-private: '/fl/rig/activate') that activates it, with the
# test's secret the only way besides its autostart (airspring_ros.OperatorActivation): an
# OperatorRequest too. Its lifecycle ChangeState 'activate' is then refused.
ACTIVATE = '~/activate'


def node_service(node: str, service: str = ACTIVATE) -> str:
    """Node-private `service` ('~/activate') of node `node` ('rig', 'fl/rig') as a name relative
    to the caller's namespace: 'fl/rig/activate'."""
    return f'{node}/{service[2:]}'


def authorized(service: str) -> bool:
    """Whether an operator's request to `service` (a relative name: 'resume_test',
    'fl/rig/activate') is an OperatorRequest, tagged under the test's secret."""
    return service in AUTHORIZED_SERVICES or service.endswith(node_service(''))


STATUS = 'status'
LIMIT_EVENT = 'limit_event'
TEST_PARAMETERS = 'test_parameters'
# Each node of the test reports on this topic of its namespace, as JSON whenever it changes, how
# many endpoints each of its endpoints has matched over DDS, and whether it is active
# (airspring_ros.MatchReport; not recorded). DDS matches the two ends of a topic separately,
# and a command or answer sent while the writer has not matched a reader yet never reaches that
# reader (volatile), so the integrator starts only once both ends of every step topic of the
# reporting nodes have matched (:func:`unmatched`) and the recorder hears every publisher of
# the test.
MATCHED = 'matched'
# The last step whose messages the recorder has committed to the bag (std_msgs/Int64, not
# recorded): the integrator sends step n + 2 only once step n is committed, so a recorder that
# cannot write holds the test within one step.
RECORDER_COMMITTED = 'recorder/committed'
# An abort request of a node of the test other than the integrator (`airspring run`'s monitor, a
# recorder that cannot write): a TestStatus ABORTED with the reason, which the integrator follows
# ("aborted by another node: <reason>"). Latched (LATCHED_QOS), so an integrator that starts
# later still gets it; the same status also goes on STATUS, for the record. (The integrator does
# not watch STATUS itself: it would take each of its own statuses back, one delivery a step.
# A hardware bridge's device failure reaches it as the bridge's LimitEvent.)
ABORT_REQUEST = 'abort_request'
# The header stamp [ns] of each final status (DONE or ABORTED, whoever published it) once the
# recorder has committed it (std_msgs/Int64, not recorded): the integrator ends once its own last
# final status is in the bag. (Waiting for DDS acknowledgements instead costs about 3 s at the
# end of every test: Fast DDS's reliable readers acknowledge with its periodic heartbeat.)
RECORDER_FINAL = 'recorder/final'
# While the test holds, the header stamp [ns] of the last message the recorder recorded on each
# answer topic (std_msgs/String, airspring_core.receipts; not recorded): in a watchdog hold the
# integrator accepts an answer only once the recorder has that very message. Latched
# (PARAMETERS_QOS), so the last receipts reach an integrator that matches late.
RECORDER_RECEIPTS = 'recorder/receipts'
# Inside the simulated rig: the actuator's held stroke to the specimen, the specimen's force back.
SPECIMEN_STROKE = 'specimen/stroke'
SPECIMEN_FORCE = 'specimen/force'
# Inside the simulated rig, when the bellows' air is a state (specimen_gas=state): the pressure
# controller forwards each checked set-point to the bellows, whose valve acts on that air, and
# relays the bellows' measured pressure as its own PressureMeasurement.
SPECIMEN_PRESSURE_SETPOINT = 'specimen/pressure_setpoint'
SPECIMEN_PRESSURE = 'specimen/pressure'


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile as data: history 'keep_all' or 'keep_last' (with depth), reliability
    'reliable' or 'best_effort', durability 'volatile' or 'transient_local'."""

    history: str
    reliability: str
    durability: str
    depth: int = 0

    def __post_init__(self):
        for field, value, known in (('history', self.history, ('keep_all', 'keep_last')),
                                    ('reliability', self.reliability,
                                     ('reliable', 'best_effort')),
                                    ('durability', self.durability,
                                     ('volatile', 'transient_local'))):
            if value not in known:
                raise ValueError(f'QoS {field} must be one of {known}, got {value!r}')
        if (self.history == 'keep_last') != (self.depth > 0):
            raise ValueError(f'QoS depth must be > 0 exactly with keep_last, got {self.depth}')


# Commands, measurements and status: reliable and KEEP_ALL. Every one of them is part of the
# test's record: with KEEP_LAST a recorder that falls a few steps behind (a slow disk) would
# silently lose samples once the writer's history wrapped (seen with depth 10); KEEP_ALL keeps
# a sample until every reliable reader has acknowledged it, so memory only grows while a reader
# lags. Volatile, because a node that joins late must never act on an old command (stale steps
# are ignored and counted anyway); the status is re-published every step.
STEP_QOS = QosSpec('keep_all', 'reliable', 'volatile')
STATUS_QOS = STEP_QOS
# Limit events: reliable and transient-local (last 10), so a monitor or recorder that joins late
# still learns why a test stopped.
LATCHED_QOS = QosSpec('keep_last', 'reliable', 'transient_local', depth=10)
# A reader of limit events keeps every one it is sent: a reader that joins late is sent each
# writer's last 10 at once, which a history of 10 of its own would cut to the newest ten of all
# (a hardware bridge's device failure, on its writer of its own, behind ten refusals on the
# other one). KEEP_ALL here matches the writers' KEEP_LAST (history is not a compatibility rule).
LATCHED_READER_QOS = QosSpec('keep_all', 'reliable', 'transient_local')


def reader_qos(spec: QosSpec) -> QosSpec:
    """The QoS a reader of a topic whose writers offer `spec` subscribes with: the same, except
    that a reader of a latched topic (LATCHED_QOS) keeps all it is sent (LATCHED_READER_QOS)."""
    return LATCHED_READER_QOS if spec == LATCHED_QOS else spec


# The test's parameters are published once, latched, for recorders.
PARAMETERS_QOS = QosSpec('keep_last', 'reliable', 'transient_local', depth=1)

# Every topic of a test, as recorded to its bag: (name, type, QoS).
RECORDED_TOPICS = (
    (DISPLACEMENT_COMMAND, DISPLACEMENT_COMMAND_TYPE, STEP_QOS),
    (PRESSURE_SETPOINT, PRESSURE_SETPOINT_TYPE, STEP_QOS),
    (REACTION, REACTION_TYPE, STEP_QOS),
    (PRESSURE, PRESSURE_TYPE, STEP_QOS),
    (SPECIMEN_STROKE, DISPLACEMENT_COMMAND_TYPE, STEP_QOS),
    (SPECIMEN_FORCE, REACTION_TYPE, STEP_QOS),
    (SPECIMEN_PRESSURE_SETPOINT, PRESSURE_SETPOINT_TYPE, STEP_QOS),
    (SPECIMEN_PRESSURE, PRESSURE_TYPE, STEP_QOS),
    (STATUS, 'airspring_msgs/msg/TestStatus', STATUS_QOS),
    (LIMIT_EVENT, 'airspring_msgs/msg/LimitEvent', LATCHED_QOS),
    (TEST_PARAMETERS, 'std_msgs/msg/String', PARAMETERS_QOS),
)
TOPIC_TYPES: Mapping[str, str] = {name: type_name for name, type_name, _ in RECORDED_TOPICS}
TOPIC_QOS: Mapping[str, QosSpec] = {name: qos for name, _, qos in RECORDED_TOPICS}

# --- several specimens -----------------------------------------------------------------------
# A test of k physical substructures (a vehicle's corners) gives each specimen its own rig,
# bellows and pressure controller in a namespace named after it: `fl/rig` talks on
# /fl/displacement_command, /fl/reaction, ... The integrator, the recorder and the status are
# shared. The SDOF's one specimen is named '' and keeps the names above, un-namespaced.
SPECIMEN_TOPICS = (DISPLACEMENT_COMMAND, PRESSURE_SETPOINT, REACTION, PRESSURE, SPECIMEN_STROKE,
                   SPECIMEN_FORCE, SPECIMEN_PRESSURE_SETPOINT, SPECIMEN_PRESSURE, LIMIT_EVENT)
_SPECIMEN_NAME = re.compile(r'^[a-z][a-z0-9_]*$')


def specimen_namespace(specimen: str) -> str:
    """The relative namespace of a specimen's rig-side nodes ('' for the SDOF's one)."""
    if specimen and not _SPECIMEN_NAME.match(specimen):
        raise ValueError(f'specimen name must be lower_snake_case (a ROS namespace), got '
                         f'{specimen!r}')
    return specimen


def specimen_topic(specimen: str, name: str) -> str:
    """Relative name of topic `name` of `specimen` (e.g. 'fl/reaction'; 'reaction' for '')."""
    ns = specimen_namespace(specimen)
    return f'{ns}/{name}' if ns else name


def specimen_node(specimen: str, node: str) -> str:
    """A rig-side node's name as `wait_for_nodes` lists it: 'fl/rig', or 'rig' for ''."""
    return specimen_topic(specimen, node)


def node_key(name: str, namespace: str) -> str:
    """A node of the graph (its name and namespace) as `wait_for_nodes` lists it: 'fl/rig' for
    /fl's rig, 'rig' in the root namespace."""
    ns = namespace.strip('/')
    return f'{ns}/{name}' if ns else name


@dataclass(frozen=True)
class MatchReportSpec:
    """What airspring_ros.MatchReport publishes where: the topic, its writers' QoS (`qos`: a
    writer keeps its last report for a reader that joins later) and its readers' (`reader_qos`:
    every node's report is kept, though they share the topic), the topics whose endpoints it
    reports (relative names, in the node's namespace), how it names the node."""

    topic: str
    qos: QosSpec
    reader_qos: QosSpec
    topics: Tuple[str, ...]
    node_key: Callable[[str, str], str]


# (A reader with the writers' depth of 1 keeps one report of all the nodes' that arrive
# together: seen in a composed process, whose nodes report at once.)
MATCH_REPORT = MatchReportSpec(MATCHED, PARAMETERS_QOS,
                               QosSpec('keep_all', 'reliable', 'transient_local'),
                               tuple(name for name, _, _ in RECORDED_TOPICS), node_key)

# The topics of a step's commands and answers: a message on one of them that a reader misses
# stalls the step, so both ends of each must have matched before the test starts.
STEP_TOPICS = tuple(name for name in SPECIMEN_TOPICS if name != LIMIT_EVENT)


def _is_step_topic(topic: str) -> bool:
    return any(topic == name or topic.endswith('/' + name) for name in STEP_TOPICS)


def read_report(data: str) -> dict:
    """A MatchReport's JSON as a dict, checked: 'node' a string, 'publishes' and 'subscribes'
    each {topic: [count, ...]} with at least one count per topic, counts integers >= 0,
    'active' (when there) a bool. ValueError naming what is wrong otherwise."""
    try:
        report = json.loads(data)
    except (json.JSONDecodeError, TypeError) as exc:
        raise ValueError(f'not JSON ({exc})') from None
    if not isinstance(report, dict) or not isinstance(report.get('node'), str):
        raise ValueError('no "node" name')
    for kind in ('publishes', 'subscribes'):
        ends = report.setdefault(kind, {})
        if not isinstance(ends, dict) or not all(
                isinstance(t, str) and isinstance(c, list) and c
                and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in c)
                for t, c in ends.items()):
            raise ValueError(f'"{kind}" is not {{topic: [count >= 0, ...]}}')
    if not isinstance(report.get('active', True), bool):
        raise ValueError('"active" is not true or false')
    return report


def unmatched(reports: Mapping[str, Mapping], nodes=None) -> List[str]:
    """What is not matched yet among the step topics' endpoints of the nodes `nodes` (default:
    all) of `reports` (node -> its MatchReport, as :func:`read_report` returns it:
    {'publishes': {topic: [matched readers, ...]}, 'subscribes': {topic: [matched writers,
    ...]}, 'active': bool}, one count per endpoint, topics fully qualified): one line per
    endpoint that has matched fewer endpoints of the other end than all the reports name, and
    one per node that says it is not active. Empty once every writer of a step topic has
    matched every reader of it that a report names and the other way round.

    The counts are anonymous: an endpoint of a node that does not report (a stranger, `ros2
    topic echo`) that has matched counts as well as one that does, so it can stand in for a
    report's endpoint not matched yet.
    """
    ends = {'publishes': {}, 'subscribes': {}}
    for report in reports.values():
        for kind, of_kind in ends.items():
            for topic, counts in report.get(kind, {}).items():
                of_kind[topic] = of_kind.get(topic, 0) + len(counts)
    other = {'publishes': ('subscribes', 'readers'), 'subscribes': ('publishes', 'writers')}
    out = []
    for node in sorted(reports if nodes is None else nodes):
        report = reports[node]
        if report.get('active') is False:
            out.append(f'{node} is not active')
        for kind in ('publishes', 'subscribes'):
            opposite, noun = other[kind]
            for topic, counts in sorted(report.get(kind, {}).items()):
                need = ends[opposite].get(topic, 0)
                if not _is_step_topic(topic):
                    continue
                for have in counts:
                    if have < need:
                        verb = 'publishes' if kind == 'publishes' else 'subscribes to'
                        out.append(f'{node} {verb} {topic}: {have} of {need} {noun} matched')
    return out


def recorded_topics(specimens=('',)):
    """Every topic of a test of `specimens` as recorded to its bag: (name, type, QoS); each
    specimen's topics, then the shared ones once. For ('',) exactly :data:`RECORDED_TOPICS`."""
    if tuple(specimens) == ('',):
        return RECORDED_TOPICS
    out = [(specimen_topic(s, name), TOPIC_TYPES[name], TOPIC_QOS[name])
           for s in specimens for name in SPECIMEN_TOPICS]
    out += [(name, t, q) for name, t, q in RECORDED_TOPICS
            if name not in SPECIMEN_TOPICS or name == LIMIT_EVENT]
    return tuple(out)


@dataclass(frozen=True)
class NodeSpec:
    """A node of the test graph: the topics it publishes and subscribes (relative names)."""

    publishes: Tuple[str, ...]
    subscribes: Tuple[str, ...]


NODES: Dict[str, NodeSpec] = {
    'integrator': NodeSpec(
        publishes=(DISPLACEMENT_COMMAND, PRESSURE_SETPOINT, STATUS, LIMIT_EVENT, TEST_PARAMETERS,
                   MATCHED),
        subscribes=(REACTION, PRESSURE, MATCHED, RECORDER_COMMITTED, RECORDER_FINAL,
                    RECORDER_RECEIPTS, ABORT_REQUEST)),
    # The simulated rig holds the stroke and passes it to the specimen; the hardware rig reads
    # the load cell itself (it publishes no specimen topics).
    'rig': NodeSpec(publishes=(REACTION, SPECIMEN_STROKE, MATCHED),
                    subscribes=(DISPLACEMENT_COMMAND, SPECIMEN_FORCE)),
    'bellows': NodeSpec(publishes=(SPECIMEN_FORCE, SPECIMEN_PRESSURE, MATCHED),
                        subscribes=(SPECIMEN_STROKE, PRESSURE, SPECIMEN_PRESSURE_SETPOINT)),
    # The hardware controller has no specimen topics (it drives a real regulator).
    'pressure_controller': NodeSpec(publishes=(PRESSURE, SPECIMEN_PRESSURE_SETPOINT, MATCHED),
                                    subscribes=(PRESSURE_SETPOINT, SPECIMEN_PRESSURE)),
    # `airspring run --live`: the Foxglove live view of the step loop and its events
    'live': NodeSpec(publishes=(MATCHED,),
                     subscribes=(DISPLACEMENT_COMMAND, REACTION, PRESSURE_SETPOINT, PRESSURE,
                                 STATUS, LIMIT_EVENT)),
    # `airspring run`'s own node: the progress shown, the operator's abort (MONITOR)
    'airspring_run': NodeSpec(publishes=(ABORT_REQUEST, MATCHED), subscribes=(STATUS,)),
    # (its STATUS and ABORT_REQUEST only when it cannot write the bag)
    'recorder': NodeSpec(publishes=(MATCHED, RECORDER_COMMITTED, RECORDER_FINAL,
                                    RECORDER_RECEIPTS, STATUS, ABORT_REQUEST),
                         subscribes=tuple(name for name, _, _ in RECORDED_TOPICS)),
}

# The node of `airspring run` itself, which shows the test's progress: the integrator waits for
# it, so that even a short test's progress and end are shown.
MONITOR = 'airspring_run'


def node_spec(name: str) -> Optional[NodeSpec]:
    """The NodeSpec of a node named as `wait_for_nodes` names it ('fl/rig' is a rig), or None
    for a node that is not one of the graph's (it does not report its endpoints)."""
    return NODES.get(name.rpartition('/')[2])


def status_readers(nodes) -> int:
    """How many of the nodes named (as `wait_for_nodes` names them) read the test's status:
    the integrator's status writer must have matched them all before the test starts."""
    return sum(1 for n in nodes if (spec := node_spec(n)) is not None and STATUS in spec.subscribes)


# What the rig side of every backend (sim, replay, hw) publishes back to the integrator.
RIG_SIDE_PUBLISHES = (REACTION, PRESSURE)

# backend -> rig-side nodes started next to the integrator: (package, executable, node name)
BACKENDS = {
    'sim': (('airspring_rig_sim', 'rig', 'rig'), ('airspring_rig_sim', 'bellows', 'bellows'),
            ('airspring_rig_sim', 'pressure_controller', 'pressure_controller')),
    'replay': (('airspring_rig_sim', 'replay_rig', 'rig'),),
    'hw': (('airspring_hw_bridge', 'rig', 'rig'),
           ('airspring_hw_bridge', 'pressure_controller', 'pressure_controller')),
}

# backend -> the one executable that runs the integrator and the backend's nodes in one process
# on one executor (`airspring run --compose`).
COMPOSED = {'sim': ('airspring_integrator', 'integrator_sim_composed'),
            'hw': ('airspring_integrator', 'integrator_hw_composed')}
# backend -> the one executable that runs the recorder too, with the integrator and the
# backend's nodes (`airspring run --compose` of a simulated test: one specimen, or each
# specimen's nodes in its namespace).
COMPOSED_RECORDED = {'sim': ('airspring_integrator', 'integrator_sim_recorded')}
# ... whose recorder records every status in-process; on DDS the status goes out on every
# change of state and otherwise at most once per this period [s] (50 Hz for a monitor).
COMPOSED_STATUS_PERIOD = 0.02
# backend -> the one executable that runs the backend's rig-side nodes alone in one process (a
# simulated corner of a vehicle with another corner on hw, `airspring run --compose`; a rig
# host of its own).
RIG_SIDE_COMPOSED = {'sim': ('airspring_rig_sim', 'sim_composed')}
# backend -> its nodes as components, 'module:Class', loaded by name by a composed process (as a
# component container loads plugins), so that no package imports another's nodes.
COMPONENTS = {'sim': ('airspring_rig_sim.pressure_controller_node:PressureControllerNode',
                      'airspring_rig_sim.bellows_node:BellowsNode',
                      'airspring_rig_sim.rig_node:RigNode'),
              'hw': ('airspring_hw_bridge.rig_node:HwRigNode',
                     'airspring_hw_bridge.pressure_controller_node:HwPressureControllerNode')}
# The topics a composed process delivers in-process between its nodes (besides DDS, for the
# record): the specimen's stroke and force and the bellows' pressure (all STEP_QOS).
LOCAL_TOPICS = (SPECIMEN_STROKE, SPECIMEN_FORCE, PRESSURE)
# ... and those a process holding the integrator too delivers in-process between all its nodes.
COMPOSED_LOCAL_TOPICS = LOCAL_TOPICS + (DISPLACEMENT_COMMAND, PRESSURE_SETPOINT, REACTION)

# What a rig-side node started held (parameter autostart_held) logs once configured.
HELD_MESSAGE = ('{node}: held (autostart_held): configured and inactive until an operator '
                'activates it (airspring operator activate --node {node})')

# Process exit codes of every node.
EXIT_OK = 0
EXIT_ABORTED = 1
EXIT_BAD_PARAMETER = 2
EXIT_CRASHED = 70  # an unexpected exception (its traceback on stderr): a bug, not the test's end
EXIT_INTERRUPTED = 130  # Ctrl-C (SIGINT), as a shell reports a process it ended (128 + 2)
EXIT_BROKEN_PIPE = 141  # the CLI's output pipe closed by its reader (128 + SIGPIPE 13)


def final_log_line(state: str, reason: str, ignored: int) -> str:
    """The line the integrator logs as its test ends ('test ABORTED: <reason>; 0 ignored
    messages'), which :func:`logged_final_reason` reads back."""
    return f'test {state}: {reason}; {ignored} ignored messages'


def logged_final_reason(log_text: str, state: str = 'ABORTED') -> str:
    """The reason of the last :func:`final_log_line` in a node's log for `state` ('' if none):
    what ended a test whose final status neither a monitor nor the recorder received (an abort
    before discovery matched them)."""
    found = re.findall(rf'\]: test {state}: (.*); \d+ ignored messages', log_text)
    return found[-1] if found else ''


def recorded_publishers(nodes, specimens=('',)) -> Dict[str, int]:
    """Publishers the recorder must have matched per recorded topic before a test starts, when
    the integrator and the named rig-side ``nodes`` are up: topic -> count.

    Every backend answers with a reaction and a pressure (:data:`RIG_SIDE_PUBLISHES`); the
    specimen topics exist only when a simulated specimen (``bellows``; ``fl/bellows`` for
    specimen fl) is there.
    """
    out = {}
    for s in specimens:
        topics = set(NODES['integrator'].publishes) | set(RIG_SIDE_PUBLISHES)
        if specimen_node(s, 'bellows') in nodes:
            topics |= set(NODES['bellows'].publishes) | set(NODES['bellows'].subscribes)
        for name, _, _ in RECORDED_TOPICS:
            if name not in topics:
                continue
            if name in SPECIMEN_TOPICS and name != LIMIT_EVENT:
                out[specimen_topic(s, name)] = 1
            else:
                out[name] = 1
    return out
