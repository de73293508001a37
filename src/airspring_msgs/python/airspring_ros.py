"""The one rclpy helper of airspring: the core's graph and parameter specs as rclpy objects.

Installed by airspring_msgs, which every ROS package of the workspace already depends on, so no
package needs another for it; it imports rclpy and std_msgs only, never airspring_core (that
would point a dependency the wrong way): callers pass the spec in.

* :func:`qos` -- an rclpy ``QoSProfile`` from an ``airspring_core.topology.QosSpec``;
* :func:`declare` -- declare an ``airspring_core.parameters.Param`` table on a node;
* :func:`spin`, :func:`run_node`, :func:`run_nodes`, :class:`NodeExit` -- the standard node main
  (one node per process, or several in one process on one executor);
* :func:`load_component`, :class:`LocalDelivery` -- a node class named 'module:Class', and the
  in-process delivery of chosen topics between the nodes of one process;
* :func:`now_ns`, :func:`header_stamp` -- a node's clock now, as ns and as a header stamp, cheaply;
* :class:`MatchReport` -- what a node's endpoints have matched, published for the integrator's
  start condition.
"""
import functools
import importlib
import json
import sys
import time
import traceback
from collections import deque
from typing import Callable, Dict, Iterable, List, Optional, Sequence

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

# Process exit codes (the same numbers as airspring_core.topology.EXIT_*).
EXIT_OK = 0
EXIT_BAD_PARAMETER = 2
EXIT_CRASHED = 70  # an unexpected exception (its traceback on stderr); 1 is a test that aborted

# How long `spin` goes on for a recorder in the process once another node has finished [s].
FLUSH_TIMEOUT = 2.0
# ... and once it has what it waited for, how long it goes on for what came just before [s].
FLUSH_GRACE = 0.05

_HISTORY = {'keep_all': HistoryPolicy.KEEP_ALL, 'keep_last': HistoryPolicy.KEEP_LAST}
_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


@functools.lru_cache(maxsize=None)
def qos(spec) -> QoSProfile:
    """The rclpy QoSProfile of a QosSpec (history, reliability, durability, depth)."""
    extra = {'depth': spec.depth} if spec.history == 'keep_last' else {}
    return QoSProfile(history=_HISTORY[spec.history], reliability=_RELIABILITY[spec.reliability],
                      durability=_DURABILITY[spec.durability], **extra)


def descriptor(p) -> ParameterDescriptor:
    """The ParameterDescriptor of a Param: description with unit, range, read-only."""
    text = f'{p.description} [{p.unit}]' if p.unit else p.description
    if p.low is not None or p.high is not None:
        text += f'; range {p.low if p.low is not None else "-inf"}..' \
                f'{p.high if p.high is not None else "inf"}'
    if p.choices:
        text += f'; one of {", ".join(p.choices)}'
    desc = ParameterDescriptor(description=text, read_only=p.read_only)
    if isinstance(p.default, float) and (p.low is not None or p.high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(p.low if p.low is not None else -1e300),
            to_value=float(p.high if p.high is not None else 1e300), step=0.0)]
    elif (isinstance(p.default, int) and not isinstance(p.default, bool)
          and (p.low is not None or p.high is not None)):
        desc.integer_range = [IntegerRange(
            from_value=int(p.low if p.low is not None else -2**62),
            to_value=int(p.high if p.high is not None else 2**62), step=1)]
    return desc


def declare(node: Node, table: Sequence) -> dict:
    """Declare every parameter of `table` on `node`, validate them and return name -> value.

    Types and ranges are checked by `Param.check` (not by rclpy's descriptor check), so an
    integer given for a float parameter is accepted and the error names the unit. The declared
    descriptor still lists the range for `ros2 param describe`.
    """
    values = {}
    for p in table:
        desc = descriptor(p)
        desc.dynamic_typing = True
        desc.floating_point_range = []
        desc.integer_range = []
        param = node.declare_parameter(p.name, p.default, desc)
        values[p.name] = p.check(param.value)
    return values


class NodeExit(Exception):
    """Raised inside a node to end the process with an exit code (e.g. test DONE or ABORTED)."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def spin(*nodes: Node, local: Optional['LocalDelivery'] = None) -> None:
    """Spin one node, or several on one executor (a component container), until shutdown or
    until one of them sets its `finished` attribute; with `local` (LocalDelivery), its
    in-process deliveries after each executor callback. A node with a `flushed()` method (the
    recorder of a composed process) is then spun for until it returns True, at most
    `FLUSH_TIMEOUT` s, then `FLUSH_GRACE` s more, so that it records the last messages of the
    others before they are destroyed.

    Uses the events executor through `spin_once` (its `spin()` is broken in rclpy 7.1.6).
    """
    try:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        while rclpy.ok() and not any(getattr(n, 'finished', False) for n in nodes):
            executor.spin_once(timeout_sec=0.0 if local is not None and local.pending else 0.1)
            if local is not None:
                local.drain()
        flushing = [n for n in nodes if hasattr(n, 'flushed')]
        deadline = time.monotonic() + FLUSH_TIMEOUT
        grace = None  # then what the others published just before is taken too
        while flushing and rclpy.ok() and time.monotonic() < (deadline if grace is None
                                                              else grace):
            executor.spin_once(timeout_sec=0.0 if local is not None and local.pending else 0.01)
            if local is not None:
                local.drain()
            if grace is None and all(n.flushed() for n in flushing):
                grace = time.monotonic() + FLUSH_GRACE
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


def run_node(factory: Callable[[], Node], args=None) -> int:
    """Standard node main: init, build, spin, clean up; returns the process exit code.

    A bad parameter (ValueError while building the node) is one line on stderr and exit code 2.
    """
    return run_nodes((factory,), args=args)


def run_nodes(factories: Sequence[Callable[[], Node]], args=None,
              setup: Optional[Callable[[list], Optional['LocalDelivery']]] = None) -> int:
    """`run_node` for several nodes in one process on one executor, built in the given order;
    `setup(nodes)` runs once all are built (a LocalDelivery it returns is drained by `spin`).
    The exit code is the first non-zero one."""
    rclpy.init(args=args)
    nodes = []
    code = EXIT_OK
    built = False
    try:
        for factory in factories:
            nodes.append(factory())
        local = setup(nodes) if setup is not None else None
        built = True
        spin(*nodes, local=local)
    except ValueError as exc:
        if built:  # (a bug: parameters are checked while the nodes are built)
            code = _crashed()
        else:
            print(f'error: {exc}', file=sys.stderr)
            code = EXIT_BAD_PARAMETER
    except NodeExit as exc:
        code = exc.code
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:  # rclpy's RCLError is one
        if rclpy.ok():
            code = _crashed()
        # (else a SIGINT shut the context down while the nodes were being built: rcl refuses
        # the endpoints that come after; the process ends as on any SIGINT, without a traceback)
    except Exception:
        code = _crashed()
    finally:
        for node in nodes:
            if code == EXIT_OK:
                code = getattr(node, 'exit_code', code)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _crashed() -> int:
    """The traceback of the exception being handled, on stderr, and its exit code: not 1,
    which a node's test abort exits with, so that `airspring run` names the error."""
    traceback.print_exc()
    exc = sys.exc_info()[1]
    # (the line `airspring run` shows, which names the error even when its type does not)
    print(f'error: {type(exc).__name__}: {" ".join(str(exc).split())}', file=sys.stderr)
    return EXIT_CRASHED


def now_ns(clock) -> int:
    """The reading [ns] of `clock` (a node's ROS clock): `time.time_ns()` unless simulated time
    is on, the same clock (CLOCK_REALTIME) as rcl's system time without building an rclpy Time
    (a stamp per message, several messages a step); with simulated time, the clock's own."""
    # (the clock's flag read without rclpy's property and its handle context: 0.3 against 1 µs.
    # Clock.handle is rclpy's own (7.1 in Jazzy); tests/test_stamps.py pins simulated time.)
    if clock.handle.get_ros_time_override_is_enabled():
        return clock.now().nanoseconds
    return time.time_ns()


def header_stamp(clock):
    """`now_ns(clock)` as a builtin_interfaces/Time, for a message's header."""
    sec, nanosec = divmod(now_ns(clock), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def publish_refusal(node, publisher, refusal) -> None:
    """Publish an interlock refusal (airspring_core.interlock.Refusal) as a LimitEvent and log
    it; the integrator holds or aborts by its action."""
    from airspring_msgs.msg import LimitEvent

    msg = LimitEvent(**refusal.event_fields())
    msg.header.stamp = header_stamp(node.get_clock())
    publisher.publish(msg)
    log_refusal(node, refusal)


def log_refusal(node, refusal) -> None:
    """Log an interlock refusal with the node's count so far (what `publish_refusal` logs)."""
    node.get_logger().warn(f'{refusal.reason} ({refusal.rejected_messages} refused so far)')


class RefusesUnknownTransitions:
    """A lifecycle node's mixin (before LifecycleNode in its bases): a ChangeState request for a
    transition that the node's current state does not have (a configure while active, a
    deactivate while inactive) is answered success false and logged, as rclcpp answers it.
    rclpy 7.1's handler raises there, and the exception ended the node's process: anyone on
    the domain could end a rig-side node with one request (ros2/rclpy#1209, fixed upstream
    after this release)."""

    def _LifecycleNodeMixin__on_change_state(self, req, resp):
        # (rclpy.lifecycle.node.LifecycleNodeMixin's private handler, which its __init__ gives
        # the change_state service by name)
        from rclpy.lifecycle.node import LifecycleNodeMixin
        if not req.transition.label and req.transition.id not in {
                t[0] for t in self._state_machine.available_transitions}:
            self.get_logger().warn(f'ChangeState refused: no transition {req.transition.id} '
                                   f'from state {self._state_machine.current_state[1]}')
            resp.success = False
            return resp
        return LifecycleNodeMixin._LifecycleNodeMixin__on_change_state(self, req, resp)


class OperatorActivation:
    """The lifecycle 'activate' of a rig-side node, with the test's secret taken only from the
    node itself (its autostart: `own`) or from an operator's tagged request to its `~/activate`
    service (airspring_msgs/srv/OperatorRequest: the test's id, a fresh nonce and the tag for the
    service's fully qualified name, checked by airspring_core.interlock.OperatorRequests;
    `airspring operator activate NODE`). A lifecycle ChangeState 'activate' is then refused
    (`refused`, when the node's on_activate returns FAILURE): a machine held by
    deactivating its node is not released by whoever else is on the ROS domain. Deactivating
    stays open to anyone, as a stop does. Without the secret ChangeState activates as before.

    :param node: the lifecycle node (its `trigger_activate`, and `failure`: why a transition
        failed)
    :param service: the service's name (airspring_core.topology.ACTIVATE: node-private)
    :param refusals: its count of refused messages (an airspring_core.interlock Interlock or
        Tags: `operator_refusal`)
    :param requests: an airspring_core.interlock.OperatorRequests with the node's signer
    :param step: the node's last step, named in a refusal
    :param report: what the node does with a refused request (publish_refusal, when it can)
    """

    def __init__(self, node, service: str, refusals, requests, step: Callable[[], int],
                 report: Callable):
        from airspring_msgs.srv import OperatorRequest

        self._node = node
        self._refusals = refusals
        self._requests = requests
        self._step = step
        self._report = report
        self._own = False
        self._service = node.create_service(OperatorRequest, service, self._serve)

    @property
    def service(self) -> str:
        """The fully qualified name of the node's activate service ('/fl/rig/activate')."""
        return self._service.service_name

    def refused(self) -> bool:
        """False when the activation under way may go on; else True, and its refusal (counted)
        is reported."""
        if self._requests.signer is None or self._own:
            return False
        self._report(self._refusals.activation_refusal(self.service, self._step()))
        return True

    def own(self, transition: Callable):
        """`transition()` (the node's trigger_activate), as the node's own: allowed."""
        self._own = True
        try:
            return transition()
        finally:
            self._own = False

    def _serve(self, request, response):
        from rclpy.lifecycle import TransitionCallbackReturn

        refusal = self._refusals.operator_refusal(self._requests, self.service, request,
                                                  self._step(), time.time_ns())
        if refusal is not None:
            self._report(refusal)
            response.success, response.message = False, refusal.reason
            return response
        state = self._node._state_machine.current_state[1]
        if state != 'inactive':
            response.success = state == 'active'
            response.message = f'{self._node.get_name()} is {state}'
            return response
        done = self.own(self._node.trigger_activate) == TransitionCallbackReturn.SUCCESS
        response.success = done
        response.message = ('active' if done else
                            self._node.failure or f'{self._node.get_name()}: activate failed')
        return response


class MatchReport:
    """How many endpoints each of `node`'s endpoints on `spec.topics` (or `topics`: relative
    names, resolved in the node's namespace) has matched over DDS, and, with `active`, whether
    the node is active (a lifecycle node serves commands only then), as JSON on `spec.topic`
    (latched QoS `spec.qos`), published at once and whenever it changes, checked every
    `period` s (None: only when the caller calls `check`)::

        {"node": "fl/rig", "active": true, "publishes": {"/fl/reaction": [2]},
         "subscribes": {"/fl/displacement_command": [1]}}

    one count per endpoint (a publisher's `get_subscription_count`, a subscription's
    `get_publisher_count`: DDS's own, without what a LocalDelivery of the process adds for its
    in-process deliveries, which need no matching). DDS matches a writer to a reader and the
    reader to the writer separately: only the node itself knows its side. `spec` is an
    airspring_core.topology.MatchReportSpec; its `node_key(name, namespace)` names the node as
    `wait_for_nodes` does.
    """

    def __init__(self, node: Node, spec, topics: Optional[Iterable[str]] = None,
                 active: Optional[Callable[[], bool]] = None, period: Optional[float] = 0.1):
        self._node = node
        self._topics = {node.resolve_topic_name(t) for t in
                        (spec.topics if topics is None else topics)}
        self._key = spec.node_key(node.get_name(), node.get_namespace())
        self._active = active
        self._pub = node.create_publisher(String, spec.topic, qos(spec.qos))
        self._last = None
        self.check()
        if period is not None:  # (None: this first report only, or `check` when the caller asks)
            node.create_timer(period, self.check)

    def current(self) -> dict:
        """The node's endpoints on the reported topics and what each has matched, now."""
        publishes: Dict[str, List[int]] = {}
        subscribes: Dict[str, List[int]] = {}
        # (the class's methods: LocalDelivery patches an instance's counts)
        for pub in self._node.publishers:
            if pub.topic_name in self._topics:
                publishes.setdefault(pub.topic_name, []).append(
                    type(pub).get_subscription_count(pub))
        for sub in self._node.subscriptions:
            if sub.topic_name in self._topics:
                subscribes.setdefault(sub.topic_name, []).append(
                    type(sub).get_publisher_count(sub))
        report = {'node': self._key, 'publishes': publishes, 'subscribes': subscribes}
        if self._active is not None:
            report['active'] = bool(self._active())
        return report

    def check(self) -> None:
        """Publish the report if it changed since the last one."""
        now = self.current()
        if now != self._last:
            self._last = now
            self._pub.publish(String(data=json.dumps(now, sort_keys=True)))


def load_component(name: str) -> Callable[[], Node]:
    """The node class named 'package.module:Class' (a component, loaded by name)."""
    module, _, attr = name.partition(':')
    if not module or not attr:
        raise ValueError(f'component {name!r} is not of the form package.module:Class')
    return getattr(importlib.import_module(module), attr)


class LocalDelivery:
    """In-process delivery of `topics` between `nodes` of one process (one executor).

    A publication on one of these topics is handed straight to the subscription callbacks of
    the nodes in this process, whose DDS subscriptions to a topic published in the process are
    removed (they would otherwise get it twice). It is also written to DDS for every other
    process, unless nothing outside this process reads it: with a recorder in the process
    (`recorders`, nodes whose raw subscriptions stay on DDS, so that they still record what
    other processes publish, a stranger's commands included), a publication on one of `topics`
    or of `thin` is given to the recorder at once, in publication order
    (`recorder.local_callback(subscription)(msg, to_dds)`), and goes to DDS only if another
    process reads it (`to_dds`: the recorder then drops the copy DDS brings it back). Each
    publication is recorded once, and a process that starts reading a topic (a monitor,
    `ros2 topic echo`) gets every publication from then on. Without a recorder in the process
    every publication is written to DDS, for the recorder and every other process.

    A publication on one of `quiet` (of `topics`, not recorded: the recorder's commit reports,
    one a step) goes to DDS only while another process reads its topic; a reader that joins
    gets every one from then on (a latched topic's history holds the last one written to
    DDS, which may be older).

    `thin` maps a topic to a test of a publication, `due(msg)`: with a recorder in the process,
    a publication that `due` declines is recorded in-process only, even if another process
    reads the topic (the test's status for a progress monitor: on every change of state, and
    at most every so often in between; the bag still has every one).

    A publisher's `get_subscription_count` counts the local subscribers too, and a removed
    subscription's `get_publisher_count` the local publishers, so that the integrator's check
    of its own endpoints sees the same graph as with DDS delivery. (A MatchReport reports
    DDS's own counts: what it says each end has matched over DDS.)

    Delivery to the local subscribers is in publication order and after the publishing
    callback has returned, as DDS delivers: a publication queues the local callbacks, and
    `spin` runs them (`drain`) after each executor callback; what they publish is queued
    behind and delivered in the same drain, for up to `BUDGET` seconds, then the executor runs
    its other work (timers, services, DDS messages) before the next drain. (rclpy 7.1.6's
    events executor supports no guard condition that could wake it for this; and one
    `spin_once` costs about 60 us of CPU even with nothing to do, so a drain spans many steps
    of a lockstep loop that never leaves the queue empty.) A local subscriber
    receives the published object itself: it must not keep it past its callback, and a
    publisher must not change it after publishing until its local callbacks have run (a
    recorder has its bytes already).
    """

    BUDGET = 0.01  # [s] the longest a drain runs before the executor's other work

    def __init__(self, nodes: Sequence[Node], topics: Iterable[str],
                 recorders: Sequence[Node] = (), thin: Optional[Dict[str, Callable]] = None,
                 quiet: Iterable[str] = ()):
        self._queue = deque()
        self._draining = False
        self._epoch = 0  # drains begun (LocalDelivery._tee reads DDS match counts once per drain)
        self.callbacks: Dict[str, List[Callable]] = {}
        self.dds_writes = 0  # publications written to DDS (some other process reads them)
        self.local_records = 0  # publications given to a recorder in this process instead
        thin = dict(thin or {})
        quiet = set(quiet)
        wanted = set(topics)
        recorded = wanted | set(thin)

        # Topics are matched by their resolved names, so that nodes in namespaces (a vehicle's
        # corners: /fl/rig, ...) pair only with their own; `topics` then names each one as the
        # nodes of the root namespace do ('fl/displacement_command'), and a namespaced node's
        # relative name ('displacement_command') resolves to the same.
        published: Dict[str, list] = {}  # resolved topic -> its publishers in this process
        base: Dict[str, str] = {}  # resolved topic -> the name in `topics` or `thin`
        for node in nodes:
            names = {node.resolve_topic_name(t): t for t in recorded}
            base.update(names)
            for pub in node.publishers:
                if pub.topic_name in names:
                    published.setdefault(pub.topic_name, []).append(pub)
        removed = []
        records: Dict[str, List[Callable]] = {}
        kept: Dict[str, int] = {}  # topic -> DDS subscriptions of this process that stay
        for node in nodes:
            for sub in list(node.subscriptions):
                topic = sub.topic_name
                if topic not in published:
                    continue
                if base[topic] in wanted and not any(node is r for r in recorders):
                    self.callbacks.setdefault(topic, []).append(sub.callback)
                    removed.append((topic, sub))
                    node.destroy_subscription(sub)
                    continue
                kept[topic] = kept.get(topic, 0) + 1  # (a node here that reads it from DDS)
                if any(node is r for r in recorders):
                    records.setdefault(topic, []).append(node.local_callback(sub))
        self.publishers = 0
        for topic, pubs in published.items():
            callbacks = self.callbacks.get(topic, [])
            if not callbacks and not records.get(topic):
                continue
            for pub in pubs:
                pub.publish = self._tee(pub.publish, pub.get_subscription_count, callbacks,
                                        records.get(topic, ()), kept.get(topic, 0),
                                        thin.get(base[topic]), base[topic] in quiet)
                if callbacks:
                    pub.get_subscription_count = _plus(pub.get_subscription_count,
                                                       len(callbacks))
                self.publishers += 1
        for topic, sub in removed:
            sub.get_publisher_count = _plus(lambda: 0, len(published[topic]))

    def _tee(self, dds_publish: Callable, dds_readers: Callable[[], int],
             callbacks: List[Callable], records: Sequence[Callable], own: int,
             due: Optional[Callable], quiet: bool = False) -> Callable:
        """`own`: the DDS subscriptions of this process to the topic (a recorder's, a status
        watch): more readers than those are another process's."""

        cached = [-1, 0]  # [drain epoch, DDS readers then]

        def readers() -> int:
            # (DDS's match count, read once per drain: a reader matched since the last drain
            # gets what is published from the next one on, at most BUDGET s later)
            if cached[0] != self._epoch:
                cached[0], cached[1] = self._epoch, dds_readers()
            return cached[1]

        def publish(msg) -> None:
            if quiet:
                to_dds = readers() > own
            else:
                to_dds = not records or (readers() > own and (due is None or due(msg)))
            for record in records:  # recorded now, in publication order
                record(msg, to_dds)
            if to_dds:
                dds_publish(msg)  # another process reads it
                self.dds_writes += 1
            else:
                self.local_records += 1
            if callbacks:
                self._queue.extend((cb, msg) for cb in callbacks)
        return publish

    @property
    def pending(self) -> bool:
        """Deliveries are queued (the executor must not block before the next drain)."""
        return bool(self._queue)

    def drain(self) -> None:
        """Run the queued local callbacks, in publication order, for up to `BUDGET` s (`spin`
        calls it after each executor callback)."""
        if self._draining:
            return
        self._draining = True
        self._epoch += 1
        try:
            deadline = time.monotonic() + self.BUDGET
            while self._queue:
                cb, m = self._queue.popleft()
                cb(m)
                if time.monotonic() >= deadline:
                    break
        finally:
            self._draining = False


def _plus(count: Callable[[], int], extra: int) -> Callable[[], int]:
    return lambda: count() + extra
