"""`airspring run`: one pseudo-dynamic test as a graph of separate processes, recorded to a bag.

Starts the recorder, the rig-side nodes of the chosen backend and the integrator on a private ROS
domain (localhost discovery), shows progress from the status topic, waits for the integrator to
end, stops every process it started (SIGINT -> SIGTERM -> SIGKILL) and builds the summary and the
plot from the bag alone. Ctrl-C aborts the test through the integrator's abort service.

A vehicle case has one specimen per physical substructure (a corner): each gets its own rig,
bellows and pressure controller in a namespace named after it (`fl/rig`, ...), with its own
spring parameters (the levelled p0_gauge of its corner); the SDOF's one specimen keeps the
un-namespaced names.
"""

import datetime
import fcntl
import json
import os
import pathlib
import re
import shutil
import socket
import sys
import time
from typing import Callable, Optional

from airspring_core import auth, topology
from airspring_core.states import TestState
from airspring_integrator import config
from airspring_integrator.isolation import PROFILE_VARIABLE, claim_domain
from airspring_integrator.processes import NodeProcess, clean_fastdds_shm, stop_all
from airspring_integrator.status_bytes import state_and_step, status_stamp_ns

# backend -> nodes started next to the integrator: (package, executable, node name)
BACKENDS = topology.BACKENDS


def specimen_backends(backend: str, specimens) -> dict:
    """specimen -> backend from `--backend`: one backend for all ('sim'), or one per
    specimen ('fl=hw,fr=sim,rl=sim,rr=sim', every specimen named once)."""
    if '=' not in backend:
        if backend not in BACKENDS:
            raise PreflightError(f'unknown backend {backend!r} (known: {", ".join(BACKENDS)})')
        return {s: backend for s in specimens}
    out = {}
    for item in backend.split(','):
        name, _, kind = (x.strip() for x in item.partition('='))
        if name not in specimens:
            raise PreflightError(f'--backend {backend}: {name!r} is not a specimen of this test '
                                 f'(specimens: {", ".join(s or repr(s) for s in specimens)})')
        if kind not in ('sim', 'hw') or name in out:
            raise PreflightError(f'--backend {backend}: {item!r} must name a specimen once '
                                 'with backend sim or hw')
        out[name] = kind
    missing = [s for s in specimens if s not in out]
    if missing:
        raise PreflightError(f'--backend {backend} names no backend for specimen '
                             f'{", ".join(missing)}')
    return out


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return value if isinstance(value, str) else repr(value)


def specimen_nodes(params: dict, backend: str, resume_pressures=None) -> list:
    """The rig-side nodes of a test: [(package, executable, label, ros args)], label the node
    as `wait_for_nodes` lists it ('rig'; 'fl/rig' for specimen fl). Each specimen of a
    structure of n DOFs gets its namespace, its spring's p0_gauge (and, resuming, the pressure
    it was left at), its backend (`specimen_backends`) and its own parameters
    (`specimen_parameters`, e.g. its hw.host and hw.port)."""
    from airspring_core.loop import specimen_names
    names = specimen_names(params)
    backends = specimen_backends(backend, names)
    own = config.specimen_parameters(params)
    unknown = sorted(set(own) - set(names))
    if unknown:
        raise PreflightError(f'--set {unknown[0]}.{next(iter(own[unknown[0]]))}: '
                             f'{unknown[0]!r} is not a specimen of this test (specimens: '
                             f'{", ".join(n for n in names if n) or "none namespaced"})')
    if names == ('',):
        return [(pkg, exe, node, []) for pkg, exe, node in BACKENDS[backends['']]]
    from airspring_core.experiment import StructureExperiment
    exp = StructureExperiment(dict(params))
    out = []
    for j, name in enumerate(names):
        args = ['-r', f'__ns:=/{topology.specimen_namespace(name)}',
                '-p', f'p0_gauge:={float(exp.spring_params[j]["p0_gauge"])!r}']
        if resume_pressures is not None:
            args += ['-p', f'start_pressure_gauge:={float(resume_pressures[j])!r}']
        for key, value in sorted(own.get(name, {}).items()):
            args += ['-p', f'{key}:={_ros_value(value)}']
        out += [(pkg, exe, topology.specimen_node(name, node), args)
                for pkg, exe, node in BACKENDS[backends[name]]]
    return out


def _corners(nodes: list) -> dict:
    """The rig-side nodes of a test of several specimens by corner: {corner: [node, ...]}, in
    order ('' for the SDOF's un-namespaced nodes)."""
    out = {}
    for node in nodes:
        out.setdefault(node[2].rpartition('/')[0], []).append(node)
    return out


def _simulated(members: list) -> bool:
    """A corner's nodes are exactly the simulated backend's."""
    return {(p, e) for p, e, _, _ in members} == {(p, e) for p, e, _ in topology.BACKENDS['sim']}


def composed_specimen_nodes(nodes: list) -> list:
    """`specimen_nodes` of a test of several specimens with `--compose` and a corner on another
    backend: the simulated rig, bellows and pressure controller of each simulated corner in one
    process (`topology.RIG_SIDE_COMPOSED`, labelled 'fl/rig_side'), in the corner's namespace
    with its parameters; the corners' processes run side by side, so the n rigs' steps are in
    flight at once; a corner of another backend keeps its separate processes."""
    pkg, exe = topology.RIG_SIDE_COMPOSED['sim']
    out = []
    for corner, members in _corners(nodes).items():
        if _simulated(members):
            out.append((pkg, exe, topology.specimen_node(corner, 'rig_side'), members[0][3]))
        else:
            out += members
    return out


# The rig-side executables whose node is a lifecycle node (the sim and hardware backends'; the
# replay backend's rig is a plain node, which moves nothing).
LIFECYCLE_EXECUTABLES = frozenset((pkg, exe) for backend in ('sim', 'hw')
                                  for pkg, exe, _ in topology.BACKENDS[backend])


def lifecycle_nodes(package: str, executable: str, label: str) -> list:
    """The lifecycle nodes of a rig-side process labelled `label`, as their names go on the
    graph: the process's own node ('rig', 'fl/rig'); for a corner's composed sim process
    ('fl/rig_side', topology.RIG_SIDE_COMPOSED), each of the corner's sim nodes; none for a
    process whose node is not a lifecycle node (the replay rig)."""
    if (package, executable) == topology.RIG_SIDE_COMPOSED['sim']:
        corner = label.rpartition('/')[0]
        return [topology.specimen_node(corner, node) for _, _, node in topology.BACKENDS['sim']]
    return [label] if (package, executable) in LIFECYCLE_EXECUTABLES else []


def whole_test_specimens(nodes: list):
    """With `--compose`, the specimens of a test of several whose every node is simulated, as
    the whole test's one process (`topology.COMPOSED_RECORDED`) takes them: {corner: its ROS
    arguments} (`composed.SPECIMENS_OPTION`); None if a corner runs another backend (then each
    simulated corner gets a process of its own: `composed_specimen_nodes`) or for the SDOF."""
    corners = _corners(nodes)
    if not corners or '' in corners or not all(_simulated(m) for m in corners.values()):
        return None
    return {corner: list(members[0][3]) for corner, members in corners.items()}


def replay_table(rec, path: pathlib.Path) -> pathlib.Path:
    """Write the force and pressure recorded at each commanded stroke of `rec` (the replayed
    bag's bag.series.BagSeries)."""
    import csv

    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['stroke_m', 'force_N', 'pressure_gauge_Pa'])
        for row in zip(rec.stroke_command, rec.force, rec.pressure):
            w.writerow([repr(float(v)) for v in row])
    return path


# What a hardware bridge started again after a crash is told (parameters.HW_PARAMETERS), once
# the test has committed step 1 (the highest step any status named: a stranger's status can
# only make that sooner, which checks more).
RESTARTED = 'restarted:=true'
# What a rig-side node started again after a crash is told when it had left the active state
# during the test (deactivated: a trip, a stop, anyone's ChangeState): it configures and stays
# inactive until the operator activates it (parameters.LIFECYCLE_PARAMETERS), as it was.
HELD = 'autostart_held:=true'
# The packages whose nodes are lifecycle nodes that move something (their restarts may be held).
RIG_SIDE_PACKAGES = ('airspring_rig_sim', 'airspring_hw_bridge')
# How often `run` restarts a crashed rig-side node before it gives up.
MAX_RESTARTS = 3


class RunError(Exception):
    """The run could not be carried out (a process died, the bag is missing, ...)."""


class PreflightError(ValueError):
    """Bad input found before anything started (exit code 2)."""


# Bag size of the sim backend, measured: `airspring run --case paper-step-10kN --set duration=2`
# wrote 1,905,824 bytes for 2001 steps (952 bytes/step, with the commands' and the answers' test
# id and 32-byte tag; 782 with the commands' only, 604 before them; tests/test_failures.py
# measures it). The WAL and
# its index add up to SQLite's autocheckpoint (1000 pages of 4 KiB) while the bag is written.
BAG_BYTES_PER_STEP = 952
BAG_OVERHEAD_BYTES = 64 * 1024 + 1000 * 4096 + 32 * 1024


def expected_bag_bytes(n_steps: int) -> int:
    """Free space a bag of `n_steps` steps needs while it is written [bytes]."""
    return BAG_BYTES_PER_STEP * (n_steps + 1) + BAG_OVERHEAD_BYTES


class BagLock:
    """An exclusive flock on `<parent>/.<bag name>.lock`, held while any process of the run lives
    (its fd is passed to the nodes), so a second run on the same bag is refused before it touches
    anything. Creating the lock file is also the proof that the bag directory is writable. The
    file stays after the run (removing a lock file races with a run that has it open)."""

    def __init__(self, bag_path: pathlib.Path):
        self.path = bag_path.parent / f'.{bag_path.name}.lock'
        try:
            bag_path.parent.mkdir(parents=True, exist_ok=True)
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise PreflightError(f'bag directory {bag_path.parent} is not writable: '
                                 f'{exc.strerror}') from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise PreflightError(f'bag {bag_path} is in use by another run (lock {self.path} '
                                 'is held)') from None
        os.set_inheritable(self.fd, False)

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def _default_dir(case: str) -> pathlib.Path:
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    return pathlib.Path('runs') / f'{case or "custom"}-{stamp}'


# `--bag` words that ask for no bag, which a test cannot do without.
NO_BAG = ('off', 'none', 'no', 'false', 'null')


def prepare(params: dict, bag: Optional[str], backend: str, run_dir: Optional[str] = None):
    """Validate what can be validated before anything starts; returns (run dir, bag path).

    With the replay backend `bag` is the recorded test to replay and the new bag goes to the
    default place; otherwise `bag` names the bag to create. The test itself is checked as
    `airspring simulate` checks it (parameters, profile file, Eq. 28 bound). `run_dir` is the
    run directory to create instead of runs/<case>-<timestamp> (refused if it exists).
    """
    if '=' not in backend and backend not in BACKENDS:
        raise PreflightError(f'unknown backend {backend!r} (known: {", ".join(BACKENDS)})')
    if bag is not None and not bag.strip():
        raise PreflightError(f'--bag {bag!r} names no directory; leave --bag out for '
                             'runs/<case>-<timestamp>/bag, or give a directory')
    if bag is not None and bag.strip().lower() in NO_BAG:
        raise PreflightError(f'--bag {bag}: a test cannot run without a bag (its report, replay '
                             'and --resume are read from it); leave --bag out for '
                             'runs/<case>-<timestamp>/bag, or give a directory (a directory '
                             f'named {bag}: --bag ./{bag})')
    try:
        config.validate_experiment(params)
    except (ValueError, OSError) as exc:
        raise PreflightError(' '.join(str(exc).split())) from None
    specimen_nodes(params, backend)  # the backend of every specimen, its own parameters
    _refuse_simulated_gas_on_hw(params, backend)
    _refuse_missing_register_maps(params, backend)
    if backend == 'replay':
        if not bag:
            raise ValueError('--backend replay needs --bag BAG, the recorded test to replay')
        if not pathlib.Path(bag).is_dir():
            raise FileNotFoundError(no_bag_directory(bag))
        bag = None
    if run_dir is not None:
        out = pathlib.Path(run_dir)
        if out.exists():
            raise PreflightError(f'run directory {out} already exists (refusing to overwrite)')
        bag_path = pathlib.Path(bag) if bag else out / 'bag'
        return out, bag_path
    out = _default_dir(params['case'])
    n = 1
    while out.exists():
        out = out.with_name(f'{out.name}-{n}')
        n += 1
    bag_path = pathlib.Path(bag) if bag else out / 'bag'
    return out, bag_path  # whether bag_path exists is decided under its lock (see run)


def no_bag_directory(bag) -> str:
    """Why `bag`, given as a recorded test, is none: it does not exist, or is not a
    directory."""
    if pathlib.Path(bag).exists():
        return f'bag {bag} is a file, not a bag directory'
    return f'bag {bag} does not exist'


def _refuse_taken_port(live: Optional[tuple]) -> None:
    """PreflightError when the live view's (host, port) cannot be bound now (taken by another
    server, or an address not of this host): its node would fail after the run directory was
    made."""
    if live is None:
        return
    host, port = live
    why = None
    try:
        addresses = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as exc:
        addresses, why = [], exc
    for family, kind, proto, _, address in addresses:  # (the server takes the first that binds)
        try:
            with socket.socket(family, kind, proto) as probe:
                probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                probe.bind(address)
            return
        except OSError as exc:
            why = why or exc
    raise PreflightError(f'--live {port}: the live view cannot listen on {host}:{port}: '
                         f'{why.strerror or why}')


def _refuse_missing_register_maps(params: dict, backend: str) -> None:
    """PreflightError for a register map (`hw.map`, the test's or a specimen's own) of a
    specimen on the hw backend that is not a readable file: its bridge would fail at start,
    after the run directory was made. (What is in the map is the bridge's to check.)"""
    from airspring_core.loop import specimen_names
    names = specimen_names(params)
    own = config.specimen_parameters(params)
    for name, kind in specimen_backends(backend, names).items():
        path = own.get(name, {}).get('hw.map', params.get('hw.map', ''))
        if kind != 'hw' or not path:
            continue
        key = f'{name}.hw.map' if 'hw.map' in own.get(name, {}) else 'hw.map'
        if not os.path.isfile(path):
            why = 'is a directory' if os.path.isdir(path) else 'does not exist'
            raise PreflightError(f'{key} {path}: the register map {why}')
        if not os.access(path, os.R_OK):
            raise PreflightError(f'{key} {path}: the register map is not readable')


def _refuse_simulated_gas_on_hw(params: dict, backend: str) -> None:
    """PreflightError for specimen_gas=state on a specimen the hw backend serves: only the sim
    bellows simulates the air; a real specimen's is its own."""
    from airspring_core.loop import specimen_names
    names = specimen_names(params)
    for name, kind in specimen_backends(backend, names).items():
        if kind == 'hw' and params.get('specimen_gas') == 'state':
            where = f'specimen {name} on the hw backend' if name else 'the hw backend'
            raise PreflightError(f'specimen_gas=state simulates the bellows\' air, which only the '
                                 f'sim backend can; {where} drives a real specimen: use '
                                 'specimen_gas=imposed there')


def free_space(directory: pathlib.Path) -> int:
    """Free bytes on the file system of `directory`, or of its nearest existing ancestor when it
    is still to be made (nothing is made before every check has passed)."""
    return shutil.disk_usage(_nearest_existing(directory)).free


def _nearest_existing(directory) -> pathlib.Path:
    """`directory`, or its nearest ancestor that exists (the rest is made only once every check
    has passed)."""
    where = pathlib.Path(directory)
    while not where.exists() and where != where.parent:
        where = where.parent
    return where


def check_space(bag_path: pathlib.Path, n_steps: int) -> None:
    """PreflightError when the bag's file system has less free space than the bag needs."""
    need = expected_bag_bytes(n_steps)
    free = free_space(bag_path.parent)
    if free < need:
        raise PreflightError(f'not enough free space for the bag in {bag_path.parent}: '
                             f'{free} bytes free, {need} needed ({n_steps} steps x '
                             f'{BAG_BYTES_PER_STEP} bytes/step + {BAG_OVERHEAD_BYTES} bytes)')


def _events_executor(context):
    """rclpy's events executor on `context` (the single-threaded one on an rclpy without it)."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        import rclpy.executors
        return rclpy.executors.SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


# [s] `airspring run`'s monitor hands a status to its progress line at most this often (and on
# every change of state); the line itself shows one at most every 0.5 s.
PROGRESS_PERIOD = 0.1
# [s] how often `airspring run` looks for a node process that has exited while a test runs
PROCESS_CHECK_PERIOD = 0.05
# [s] how often it looks for the integrator's exit once the test's final status is in (no
# status wakes it any more; up to 0.1 s of every test's end went to a longer wait)
FINAL_POLL = 0.01


class _Monitor:
    """An rclpy node in this process: watches status, calls abort on Ctrl-C."""

    def __init__(self, progress: Callable[[object], None]):
        import rclpy
        from airspring_msgs.msg import TestStatus
        from rclpy.serialization import deserialize_message
        from std_srvs.srv import Trigger

        from airspring_core import topology
        from airspring_ros import MatchReport, qos

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(topology.MONITOR, context=self.context)
        # The events executor: a status every step wakes this process, and the single-threaded
        # executor rebuilt its wait set for each one (most of this process's CPU per step).
        self.executor = _events_executor(self.context)
        self.executor.add_node(self.node)
        self._last = None  # the integrator's last status, as it came (CDR bytes)...
        self._last_msg = None  # ...and deserialized, once asked for
        self._shown = (None, -float('inf'))  # (state, time) of the last status shown
        self._progress = progress
        # Raw: a status comes every step; its state and stamp are read from the bytes, and it
        # is deserialized only to be shown (a change of state, at most every PROGRESS_PERIOD)
        # or when asked for (`last`).
        self.node.create_subscription(TestStatus, topology.STATUS, self._on_status,
                                      qos(topology.STATUS_QOS), raw=True)
        # The integrator waits for this node's report and for its status reader to be matched
        # (which its own writer's count shows). One report, made by `spin` once the lifecycle
        # watches have matched their nodes (watch_lifecycle): a node deactivated after the
        # test's start is then seen. (A timer here would be one more callback for the
        # operator's Ctrl-C to land in: run's SIGINT handler raises there.)
        self._match_report = None
        self._report = lambda: MatchReport(self.node, topology.MATCH_REPORT, period=None)
        # the lifecycle transition-event subscriptions, each with the (namespace, name) of the
        # node whose events it watches (watch_lifecycle)
        self._watches = []
        self._abort = self.node.create_client(Trigger, 'abort_test')
        self._status_pub = None
        self._request_pub = None
        self.abort_sent_at = None
        self.committed = -1  # the highest step a status has named (RESTARTED)
        self.held = set()  # rig-side processes (labels) a node of which left the active state
        self._abort_reason = None  # the cause of abort_with, re-sent until followed
        self._abort_published_at = 0.0
        self._trigger = Trigger
        self._status_type = TestStatus
        self._deserialize = deserialize_message

    def watch_lifecycle(self, processes) -> None:
        """Mark held (`self.held`) each rig-side process of `processes` ({label: its lifecycle
        nodes}, `lifecycle_nodes`: {'rig': ['rig'], 'fl/rig_side': ['fl/rig', 'fl/bellows',
        'fl/pressure_controller']}) one of whose nodes leaves the active state during the test, from the nodes'
        lifecycle transition events. A stranger's event can only mark a process held: its
        restart then waits for the operator. This monitor reports itself to the integrator (which
        starts the test only then) once each of these subscriptions has matched a writer and
        the graph has a writer of that node on its topic (a stranger's writer alone is not
        enough; a stranger's beside the node's not yet matched, for the moment between the
        graph's news of the node and the match, is)."""
        from lifecycle_msgs.msg import State, TransitionEvent

        def watch(label):
            def on_event(msg) -> None:
                if msg.start_state.id == State.PRIMARY_STATE_ACTIVE and \
                        msg.goal_state.id != State.PRIMARY_STATE_ACTIVE:
                    self.held.add(label)
            return on_event
        for label, nodes in processes.items():
            for node in nodes:  # (rcl_lifecycle's writer: reliable, volatile, depth 10)
                namespace, _, name = node.rpartition('/')
                self._watches.append((self.node.create_subscription(
                    TransitionEvent, f'{node}/transition_event', watch(label), 10),
                    ('/' + namespace.strip('/'), name)))

    def _watches_matched(self) -> bool:
        for subscription, writer in self._watches:
            if not subscription.get_publisher_count() or writer not in {
                    (info.node_namespace, info.node_name) for info in
                    self.node.get_publishers_info_by_topic(subscription.topic_name)}:
                return False
        return True

    def _on_status(self, data: bytes) -> None:
        if status_stamp_ns(data) == 0:
            return  # not the integrator's (a recorder's or this monitor's abort request)
        self._last, self._last_msg = data, None
        state, step = state_and_step(data)
        if state != TestState.IDLE:  # (a stranger's status can only raise it: see RESTARTED)
            self.committed = max(self.committed, step)
        now = time.monotonic()
        if state != self._shown[0] or now - self._shown[1] >= PROGRESS_PERIOD:
            self._shown = (state, now)
            self._progress(self.last)

    @property
    def final(self) -> bool:
        """Whether the integrator's last status is a final one (DONE or ABORTED)."""
        return self._last is not None and TestState(state_and_step(self._last)[0]).final

    @property
    def last(self):
        """The integrator's last status (a TestStatus), or None before the first."""
        if self._last_msg is None and self._last is not None:
            self._last_msg = self._deserialize(self._last, self._status_type)
        return self._last_msg

    def abort_with(self, reason: str) -> None:
        """Abort the test for a cause that is not the operator's: an abort request naming it
        (topology.ABORT_REQUEST), which the integrator follows ("aborted by another node:
        airspring run: ..."), and the same ABORTED status on the status topic, for the record.

        The request is latched, so an integrator that is not up yet gets it once it starts; the
        status topic keeps no history: until the integrator reports ABORTED, `spin` publishes
        both again every 0.5 s (the first cause is the one kept)."""
        from airspring_msgs.msg import TestStatus
        if self._status_pub is None:
            from airspring_ros import qos
            self._status_pub = self.node.create_publisher(TestStatus, topology.STATUS,
                                                          qos(topology.STATUS_QOS))
            self._request_pub = self.node.create_publisher(TestStatus, topology.ABORT_REQUEST,
                                                           qos(topology.LATCHED_QOS))
        if self._abort_reason is None:
            self._abort_reason = f'airspring run: {reason}'
        self._publish_abort()
        if self.abort_sent_at is None:
            self.abort_sent_at = time.monotonic()
        for _ in range(10):
            self.spin(0.02)

    def _publish_abort(self) -> None:
        from airspring_msgs.msg import TestStatus
        msg = TestStatus(state=TestStatus.STATE_ABORTED, reason=self._abort_reason)
        self._request_pub.publish(msg)
        self._status_pub.publish(msg)
        self._abort_published_at = time.monotonic()

    def spin(self, seconds: float) -> None:
        if self._match_report is None and self._watches_matched():
            self._match_report = self._report()  # (published at once)
        self.executor.spin_once(timeout_sec=seconds)
        if self._abort_reason is not None and (
                self.last is None or not TestState(self.last.state).final) and \
                time.monotonic() - self._abort_published_at >= 0.5:
            self._publish_abort()  # the integrator has not followed (or was not up) yet

    def abort(self, timeout: float = 5.0) -> bool:
        if not self._abort.wait_for_service(timeout_sec=timeout):
            return False
        future = self._abort.call_async(self._trigger.Request())
        # spin_once, not spin_until_future_complete: the events executor's never returns in
        # rclpy 7.1.6 (as its spin(); airspring_ros.spin)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
        return future.done() and future.result().success

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


_STATUS_CALLBACK = _Monitor._on_status.__code__  # (see _in_status_callback)


def _printer(total_steps: int, stream=sys.stderr):
    state = {'t': 0.0}

    def show(msg) -> None:
        now = time.monotonic()
        final = TestState(msg.state).final
        if not final and now - state['t'] < 0.5:
            return
        if state.get('last') == (msg.state, msg.step, msg.reason):
            return  # the same status again (a heartbeat or the final one re-sent)
        state['t'] = now
        state['last'] = (msg.state, msg.step, msg.reason)
        line = (f'{TestState(msg.state).name:8s} step {msg.step:6d}/{total_steps}  '
                f't = {msg.time:8.4f} s  stroke = {msg.stroke * 1e3:9.4f} mm  '
                f'load-cell force = {msg.force:11.2f} N')
        if msg.reason and msg.state != TestState.RUNNING:
            line += f'  ({msg.reason})'
        print(line, file=stream, flush=True)
    return show


# What a bag records of the test's specimen and virtual structure: a resumed test must run on
# the same ones (the replay backend's specimen is the one recorded in its source bag).
STRUCTURE_KEYS = ('mass', 'damping', 'dt', 'load', 'force', 'u0')


def _specimen_keys() -> tuple:
    from airspring_core.experiment import SPRING_KEYS
    return SPRING_KEYS


def resume_parameters(source_bag, backend: str = 'sim', replay_bag=None) -> tuple:
    """(parameters, last committed step) of an interrupted test's bag, for `run(resume=...)`.

    Refuses a bag whose test finished ("nothing to resume") and, with the replay backend, a
    replayed specimen or structure other than the recorded one. A bag that lacks a committed
    step's command or reaction (a recorder killed between a step's status and its reaction) is
    resumed after the last step before the first one it lacks.
    """
    from airspring_integrator.bag import STATUS_DONE, as_record, bag_series
    from airspring_integrator.bag import specimen_series
    from airspring_integrator.bag.specimens import before_missing, missing_steps

    record = as_record(source_bag)
    rec = specimen_series(record)
    rec = before_missing(rec, missing_steps(record, rec.specimens))
    if len(rec) == 0:
        raise PreflightError(f'bag {source_bag} holds no committed step to resume from')
    if list(rec.step) != list(range(len(rec))):
        raise PreflightError(f'bag {source_bag} has gaps in its committed steps')
    if STATUS_DONE in set(int(s) for s in rec.state):
        raise PreflightError(f'bag {source_bag} holds a finished test ({len(rec) - 1} steps '
                             'done): nothing to resume')
    known = {k: v for k, v in rec.parameters.items() if k in config.PARAMETERS}
    if not known:
        raise PreflightError(f'bag {source_bag} holds no test parameters')
    if backend == 'replay' and replay_bag is not None:
        other = bag_series(replay_bag).parameters
        for key in _specimen_keys() + STRUCTURE_KEYS:
            if key in known and key in other and known[key] != other[key]:
                raise PreflightError(
                    f'bag {replay_bag} replays another test than {source_bag}: {key} = '
                    f'{other[key]!r} there, {known[key]!r} in the test to resume')
    # The bellows is still pressurized where the interrupted test left it.
    # (each corner of a vehicle: run.specimen_nodes passes its own)
    params = config.resolve(config.PARAMETERS, {**known, 'resume_from': str(source_bag),
                                                'start_pressure_gauge':
                                                float(rec.pressure[-1, 0])})
    return params, int(rec.step[-1])


def _log_path(out: pathlib.Path, label: str) -> pathlib.Path:
    """The log of node `label` ('fl/rig') in run directory `out`: logs/fl.rig.log."""
    return out / 'logs' / f'{label.replace("/", ".")}.log'


def _node_failure(label: str, log_path: pathlib.Path, code: int) -> str:
    """Why node `label` exited with `code`: its last error line, named by the node."""
    failure = _last_error(log_path) or f'exit code {code}'
    return failure if failure.startswith(f'{label}: ') else f'{label}: {failure}'


def _read_log(log_path: pathlib.Path) -> str:
    """A node's log ('' if it cannot be read)."""
    try:
        return log_path.read_text(errors='replace')
    except OSError:
        return ''


def _last_error(log_path: pathlib.Path) -> str:
    """The last error line a node wrote to its log ('' if none)."""
    for line in reversed(_read_log(log_path).splitlines()):
        if 'error' in line.lower() or 'fatal' in line.lower():
            # '[ERROR] [<time>] [recorder]: text' -> 'recorder: text'; 'error: text' -> 'text'
            line = re.sub(r'^\[\w+\] \[[\d.]+\] \[([\w/.]+)\]: ', r'\1: ', line.strip())
            return ' '.join(re.sub(r'^error: ', '', line).split())
    return ''


def _partial_summary(bag_path, exc: Exception) -> dict:
    """What can be said of a run whose bag yields no report (too few steps, unreadable)."""
    from airspring_integrator.bag import bag_series, read_bag
    from airspring_integrator.report import final_state

    out = {'steps': 0, 'bag': str(bag_path), 'complete': False, 'final_state': 'UNKNOWN',
           'report_error': ' '.join(str(exc).split()), 'committed_steps': 0}
    try:  # (how the test ended, as `airspring report` says it: from every recorded status)
        out['final_state'] = final_state([int(msg.state) for _, msg in
                                          read_bag(bag_path).topic(topology.STATUS)])
        rec = bag_series(bag_path)
    except (ValueError, OSError):
        return out
    out['committed_steps'] = len(rec)
    out.update(steps=max(len(rec) - 1, 0), complete=bool(rec.complete))
    if rec.complete:
        del out['report_error']  # a whole record, only too short for the figures
    return out


# SIGINTs received by this process. A KeyboardInterrupt raised while a child is being spawned
# would land in Popen's child set-up or in an at-fork handler (logging's lock release), where
# Python prints it as "Exception ignored" with a traceback and goes on. While a child is being
# spawned the handler only counts it, and the run raises it itself once Popen has returned and
# the child is one of the processes it stops (_raise_if_interrupted).
SIGINTS = [0, 0]  # received, raised
_FORK_HOOKS = ('_acquireLock', '_releaseLock', '_prepareFork', '_afterFork',  # 3.11-3.12, 3.13
               '_after_at_fork_child_reinit_locks')


def _spawning(frame) -> bool:
    """Whether `frame` or a caller of it is Popen spawning a child (subprocess's
    `_execute_child`, whose fork runs the at-fork handlers) or one of logging's at-fork
    handlers."""
    while frame is not None:
        code = frame.f_code
        path = code.co_filename
        if (code.co_name == '_execute_child' and os.path.basename(path) == 'subprocess.py') or \
                (code.co_name in _FORK_HOOKS and
                 os.path.basename(os.path.dirname(path)) == 'logging'):
            return True
        frame = frame.f_back
    return False


def _in_status_callback(frame) -> bool:
    """Whether `frame` or a caller of it is the monitor's status callback. rclpy's executor runs
    it from C++, where a KeyboardInterrupt raised inside it is caught and logged as a FATAL
    "Exception in 'subscriptions' callback" with its traceback. A SIGINT that came while the
    executor waited is handled at the first Python line it runs, most often this callback's (a
    status comes every step), so there the handler only counts it; the run's loop raises it
    once `spin_once` has returned (_raise_if_interrupted)."""
    while frame is not None:
        if frame.f_code is _STATUS_CALLBACK:
            return True
        frame = frame.f_back
    return False


def _on_sigint(signum, frame):
    SIGINTS[0] += 1
    if not _spawning(frame) and not _in_status_callback(frame):
        SIGINTS[1] = SIGINTS[0]
        raise KeyboardInterrupt


def _raise_if_interrupted() -> None:
    """Raise the KeyboardInterrupt of a SIGINT that _on_sigint only counted."""
    if SIGINTS[0] > SIGINTS[1]:
        SIGINTS[1] = SIGINTS[0]
        raise KeyboardInterrupt


def _abort_reason(seen: str, summary: dict, bag_path, integrator_log, code) -> str:
    """Why the test aborted, as the integrator said it ('' if it did not say): in the last
    status the monitor received (`seen`); else, the monitor having missed it (a short test can
    end before discovery matched the monitor; the integrator waits only for the recorder), in
    the bag's statuses; else, neither having got it (an abort before discovery matched them,
    as for a node that fails as it starts) and the integrator having exited with code 1, in its
    log `integrator_log`."""
    if seen:
        return seen
    if summary.get('final_state') == 'ABORTED':
        recorded = _recorded_abort_reason(bag_path)
        if recorded:
            return recorded
    if integrator_log is not None and code == topology.EXIT_ABORTED:
        return topology.logged_final_reason(_read_log(integrator_log))
    return ''


def _recorded_abort_reason(bag_path) -> str:
    """The reason of the integrator's last ABORTED status in the bag ('' if none or unreadable).
    The integrator's statuses carry a stamp; an abort request (a monitor's) has none."""
    from airspring_integrator import bag as bagmod
    try:
        statuses = bagmod.read_bag(bag_path).topic(topology.STATUS)
    except (ValueError, OSError):
        return ''
    for _, msg in reversed(statuses):
        if msg.header.stamp.sec or msg.header.stamp.nanosec:
            return msg.reason if msg.state == TestState.ABORTED else ''
    return ''


def run(params: dict, backend: str = 'sim', bag: Optional[str] = None,
        quiet: bool = False, extra_env: Optional[dict] = None,
        resume_last_step: Optional[int] = None, live: Optional[tuple] = None,
        compose: bool = False, plot: bool = True, run_dir: Optional[str] = None) -> dict:
    """Run one test; returns the summary (report.report_bag keys) with 'exit_code'. With
    `plot` the run directory gets report.png too (the summary is the same without it). The
    run directory is `run_dir` (refused if it exists), else runs/<case>-<timestamp>.

    With `params['resume_from']` set (see `resume_parameters`) the new bag starts with the
    committed steps 0..resume_last_step of that bag and the integrator continues after them.

    With `compose` the integrator and the rig-side nodes run in one process on one executor
    (`topology.COMPOSED`: the sim and hw backends); for a simulated test (one specimen, or
    several, each in its namespace) the recorder runs in it too (`topology.COMPOSED_RECORDED`),
    else in a process of its own. A vehicle with a corner on hw keeps that corner's processes,
    and each simulated corner gets one process (`composed_specimen_nodes`).

    Exit codes: 0 the test finished and its record is complete; 1 it aborted or its record is
    incomplete; 130 interrupted by the operator (Ctrl-C). Bad input found before anything
    starts raises PreflightError (exit 2). `live` = (host, port) also serves the test's topics
    and its pause/resume/abort services to Foxglove (see live.py).
    """
    import signal
    import threading
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _on_sigint)  # raises KeyboardInterrupt, and counts it
    from airspring_integrator import report as reportmod

    if params.get('resume_from') and resume_last_step is None:
        # (a resumed run's case.yaml given as --case; simulate and the others ignore it)
        raise PreflightError(f'resume_from is set, to {params["resume_from"]} (a resumed run\'s '
                             f'case file?): {config.NOT_SET["resume_from"]}')
    out, bag_path = prepare(params, bag, backend, run_dir)
    # (a map of backends per specimen names sim and hw only: specimen_backends)
    if compose and '=' not in backend and backend not in topology.COMPOSED:
        raise PreflightError(f'--compose runs the nodes of the {" and ".join(topology.COMPOSED)}'
                             f' backends in one process; the {backend} backend has none')
    if compose:
        _refuse_compose_without_simulated_corner(params, backend)
    n_steps = int(round(params['duration'] / params['dt']))
    # What can still be refused is refused before anything is made (a run directory, a lock
    # file, the bag's parent directories): the bag's place and free space, the bag to replay.
    _refuse_existing_bag(bag_path)
    _refuse_unwritable(bag_path.parent)
    if bag_path != out / 'bag':
        _refuse_unwritable(out, 'the run directory')  # (made after the bag's lock)
    check_space(bag_path, n_steps)
    _refuse_taken_port(live)
    replayed = _replayed_series(bag) if backend == 'replay' else None
    in_run_dir = bag_path == out / 'bag'
    exact = run_dir is not None
    if in_run_dir:  # the default bag: in a run directory of its own, made atomically
        out = _make_run_dir(out, exact)
        bag_path = out / 'bag'
    lock = BagLock(bag_path)
    try:
        _refuse_existing_bag(bag_path, locked=True)  # again, under the lock: another run
        # may have made it
        if not in_run_dir:
            out = _make_run_dir(out, exact)
        return _run_graph(params, backend, replayed, out, bag_path, lock, quiet, extra_env,
                          resume_last_step, n_steps, reportmod, live, compose, plot)
    finally:
        lock.release()


def _refuse_existing_bag(bag_path: pathlib.Path, locked: bool = False) -> None:
    """PreflightError when `bag_path` exists: in use by another run (its lock is held), or
    there already (a bag, a file). `locked`: this process holds the bag's lock (BagLock), so
    the lock is not probed."""
    if not (bag_path.exists() or bag_path.is_symlink()):
        return
    lock = bag_path.parent / f'.{bag_path.name}.lock'
    try:
        fd = -1 if locked else os.open(lock, os.O_RDWR)  # (an existing lock: nothing made)
    except OSError:
        fd = -1
    if fd >= 0:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise PreflightError(f'bag {bag_path} is in use by another run (lock {lock} '
                                 'is held)') from None
        finally:
            os.close(fd)
    what = 'directory' if bag_path.is_dir() else 'path (not a directory)'
    raise PreflightError(f'bag {what} {bag_path} already exists (refusing to overwrite)')


def _refuse_unwritable(directory: pathlib.Path, what: str = 'bag directory') -> None:
    """PreflightError when `directory` (the bag's, or the run directory; still to be made: its
    nearest existing ancestor) cannot be written."""
    where = _nearest_existing(directory)
    if os.statvfs(where).f_flag & os.ST_RDONLY:
        reason = 'Read-only file system'
    elif not os.access(where, os.W_OK | os.X_OK):
        reason = 'Permission denied'
    else:
        return
    raise PreflightError(f'{what} {directory} is not writable: {reason}')


def _refuse_compose_without_simulated_corner(params: dict, backend: str) -> None:
    """PreflightError for `--compose` of a test of several specimens none of which is
    simulated: only simulated corners are composed."""
    corners = _corners(specimen_nodes(params, backend))
    if '' not in corners and not any(_simulated(m) for m in corners.values()):
        raise PreflightError(f'--compose: no corner of this test is simulated (--backend '
                             f'{backend}); corners on hw keep a process per node, so run it '
                             'without --compose')


def _replayed_series(source_bag):
    """The recorded test the replay backend plays back (bag.series.BagSeries); a PreflightError
    naming the bag when it cannot be read."""
    from airspring_integrator.bag import bag_series
    try:
        return bag_series(source_bag)
    except (ValueError, OSError) as exc:
        raise PreflightError(' '.join(str(exc).split()) or type(exc).__name__) from None


def _import_plots_early():
    """Import report.png's plotting (matplotlib: about 1.2 s of CPU on this project's machine) in
    a thread, at a lower priority (nice +10), while the nodes start and the test runs, so that
    the report at the end does not wait for it. The caller joins the returned thread before it
    forks again (a restart) and before it returns, so that no fork and no interpreter exit
    happens during the import. An import that fails here fails again, and is reported, where
    the report needs it."""
    import threading

    def load():
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)  # this thread only
        except (OSError, AttributeError):
            pass
        try:
            import airspring_integrator.plots  # noqa: F401
        except Exception:  # (the report's own import raises it, with the summary kept)
            pass
    thread = threading.Thread(target=load, name='airspring-import-plots', daemon=True)
    thread.start()
    return thread


def _make_run_dir(out: pathlib.Path, exact: bool = False) -> pathlib.Path:
    """Create `out` (or `out-1`, `out-2`, ... if a run started in the same second has it; with
    `exact`, a PreflightError if it exists)."""
    base, n = out, 1
    while True:
        try:
            out.mkdir(parents=True)
            (out / 'logs').mkdir()
            return out
        except FileExistsError:
            if exact:
                raise PreflightError(f'run directory {out} already exists (refusing to '
                                     'overwrite)') from None
            out = base.with_name(f'{base.name}-{n}')
            n += 1
        except OSError as exc:
            raise PreflightError(f'cannot create the run directory {out}: '
                                 f'{exc.strerror}') from None


def _run_graph(params, backend, replayed, out, bag_path, lock, quiet, extra_env,
               resume_last_step, n_steps, reportmod, live=None, compose=False,
               plot=True) -> dict:
    node_args = {}
    if backend == 'replay':
        table = replay_table(replayed, out / 'replay_table.csv')
        node_args['replay_rig'] = ['-p', f'replay_table:={table}']
    # The test's id and secret, readable by this user only; the nodes get the file's path.
    auth.write_credentials(out / 'test.secret', auth.new_credentials())
    params = {**params, auth.PARAMETER: str((out / 'test.secret').resolve())}
    case_file = out / 'case.yaml'
    config.write_case(params, case_file)

    resume_pressures = None
    if params.get('resume_from') and params.get('structure', 'sdof') != 'sdof':
        from airspring_integrator.bag import specimen_series
        resume_pressures = specimen_series(params['resume_from']).pressure[-1]
    try:
        nodes = specimen_nodes(params, backend, resume_pressures)
    except (ValueError, OSError) as exc:
        raise PreflightError(' '.join(str(exc).split())) from None
    names = ['recorder'] + [label for _, _, label, _ in nodes]
    specimens = sorted({label.split('/')[0] for _, _, label, _ in nodes if '/' in label},
                       key=[label.split('/')[0] for _, _, label, _ in nodes].index)
    # With --compose the integrator's process holds the rig-side nodes too (the same nodes);
    # with several specimens and one of them on hw, each simulated corner's nodes share one
    # process of their own (below).
    integrator_exe = topology.COMPOSED[backend] if compose and not specimens else \
        ('airspring_integrator', 'integrator')
    # ... and for one simulated specimen the recorder too: one process makes the whole test.
    record_in_process = compose and not specimens and backend in topology.COMPOSED_RECORDED
    # ... and for several specimens, all simulated, the whole test is one process as well (each
    # corner's nodes in its namespace: composed.SPECIMENS_OPTION).
    corners = whole_test_specimens(nodes) if compose and specimens else None
    integrator_args = []
    if corners is not None:
        from airspring_integrator.composed import SPECIMENS_OPTION
        record_in_process = True
        integrator_args = [SPECIMENS_OPTION, json.dumps(corners)]
    if record_in_process:
        integrator_exe = topology.COMPOSED_RECORDED['sim']
    if compose:
        nodes = composed_specimen_nodes(nodes) if specimens and corners is None else []
    # The domain is claimed once nothing above can refuse the input: from here on the `finally`
    # below releases it and restores this process's environment.
    clean_fastdds_shm()  # what dead runs (even a kill -9 of `airspring run`) left in /dev/shm
    claim = claim_domain()
    env = claim.env()
    env.update(extra_env or {})
    print(f'airspring: run directory {out}, ROS domain {claim.domain_id}, bag {bag_path}',
          file=sys.stderr, flush=True)
    # This process's monitor too: its participant is made with these, the profile included. (Fast
    # DDS reads the profile once, at a process's first participant: an earlier one in this
    # process, a test's, keeps what it read, and the restore below does not undo it.)
    saved_env = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                PROFILE_VARIABLE)}
    os.environ.update({k: env[k] for k in saved_env if k in env})
    procs = []
    logs = []
    monitor = None
    aborted_by_user = False
    restarts = {}
    recorder_lost = False
    failure = ''  # the real cause when a node of the test failed
    code = 1
    recorder = integrator = None
    plots_import = None  # the thread importing the plotting (_import_plots_early)
    try:
        def start(pkg, exe, *ros_args, label=None, args=()):
            label = label or exe
            log = open(_log_path(out, label), 'a')
            logs.append(log)
            procs.append(NodeProcess(pkg, exe, ros_args=['--params-file', str(case_file),
                                                         *ros_args], env=env, log=log,
                                     pass_fds=(claim.fd, lock.fd), args=args))
            procs[-1].label, procs[-1].restart_args = label, ros_args
            _raise_if_interrupted()  # a Ctrl-C that fell inside the fork (see SIGINTS)
            return procs[-1]

        seed = []
        if params.get('resume_from'):
            seed = ['-p', f'seed_bag:={pathlib.Path(params["resume_from"]).resolve()}',
                    '-p', f'seed_last_step:={resume_last_step}']
        try:
            if specimens:
                seed += ['-p', f'specimens:={",".join(specimens)}']
            # An absolute path: `-p bag:=off` or `bag:=2024` would be read as a bool or an int.
            recorder_args = ['-p', f'bag:={bag_path.resolve()}', *seed]
            if not record_in_process:
                recorder = start('airspring_integrator', 'recorder', *recorder_args)
            for pkg, exe, label, args in nodes:  # (the SDOF's nodes: logs named as before)
                start(pkg, exe, *args, *node_args.get(exe, []),
                      label=label if '/' in label else exe)
            if live is not None:  # the live view: a node of its own (live.py)
                from airspring_integrator import live as livemod
                view = start('airspring_integrator', 'live', '-p', f'live_host:={live[0]}',
                             '-p', f'live_port:={live[1]}',
                             '-p', f'live_ready_file:={out / "live.ready"}')
                if not livemod.wait_ready(out / 'live.ready', lambda: view.poll() is not None):
                    raise RunError(_last_error(out / 'logs' / 'live.log') or
                                   f'the live view did not start on {livemod.url(*live)}')
                token = auth.live_token(auth.read_credentials(out / 'test.secret'))
                print(f'airspring: live view {livemod.url(*live)} (Foxglove WebSocket); token '
                      f'{token} for pause_test/resume_test/abort_test', file=sys.stderr,
                      flush=True)
            progress = _printer(n_steps) if not quiet else (lambda msg: None)
            monitor = _Monitor(progress)
            monitor.watch_lifecycle({p.label: lifecycle_nodes(p.package, p.name, p.label)
                                     for p in procs
                                     if getattr(p, 'package', '') in RIG_SIDE_PACKAGES})
            # The live view and this process's monitor are waited for too: their endpoints match
            # before the test starts, so even a short test's progress is shown.
            waited = names + ['live'] * (live is not None) + [topology.MONITOR]
            integrator = start(*integrator_exe, '-p', f'wait_for_nodes:={",".join(waited)}',
                               *(recorder_args if record_in_process else ()),
                               args=integrator_args)
            if plot:
                plots_import = _import_plots_early()
            checked = -float('inf')
            while integrator.poll() is None:
                monitor.spin(FINAL_POLL if monitor.final else 0.1)
                _raise_if_interrupted()
                now = time.monotonic()
                if now - checked < PROCESS_CHECK_PERIOD:
                    continue  # a status every step wakes this loop: the rest needs no more
                checked = now
                if monitor.abort_sent_at is not None and now - monitor.abort_sent_at > 10.0:
                    integrator.stop()  # it did not follow the abort request: stop it
                for i, p in enumerate(procs):
                    if p is integrator or p.poll() is None:
                        continue
                    label = getattr(p, 'label', p.name)
                    log_path = _log_path(out, label)
                    if p is recorder:
                        if not recorder_lost:
                            # Without a record the test must not go on: abort, report it.
                            recorder_lost = True
                            failure = _last_error(log_path) or \
                                f'the recorder exited with code {p.poll()}'
                            print(f'airspring: the recorder exited with code {p.poll()}; '
                                  'aborting the test, the record is incomplete',
                                  file=sys.stderr)
                            monitor.abort_with(f'the recorder exited with code {p.poll()}; '
                                               'the record is incomplete')
                        continue
                    if p.poll() > 0:
                        # A node that refused its input exits by itself: no restart helps.
                        failure = _node_failure(label, log_path, p.poll())
                        print(f'airspring: {failure}; aborting the test', file=sys.stderr)
                        monitor.abort_with(failure)
                        procs[i] = _Exited(p)
                        continue
                    # A rig-side node crashed: the integrator holds the awaited step (watchdog)
                    # and re-sends it; start the node again, up to MAX_RESTARTS times.
                    n = restarts.get(label, 0)
                    if n >= MAX_RESTARTS:
                        monitor.abort_with(f'{label} exited with code {p.poll()} again after '
                                           f'{n} restarts')
                        raise RunError(f'{label} exited with code {p.poll()} again after {n} '
                                       f'restarts (log: {log_path})')
                    restarts[label] = n + 1
                    print(f'airspring: {label} exited with code {p.poll()}; restarting it '
                          f'({n + 1}/{MAX_RESTARTS})', file=sys.stderr)
                    if plots_import is not None:
                        plots_import.join()  # (no fork while another thread imports)
                    again = p.restart_args
                    if p.package == 'airspring_hw_bridge' and RESTARTED not in again and \
                            monitor is not None and monitor.committed >= 1:
                        # (the test is under way: its first move is from the actuator's stroke;
                        # until step 1, where a step 0 is a move to where the actuator is or to
                        # the test's start, the bridge takes it as a new test's)
                        again = (*again, '-p', RESTARTED)
                    if monitor is not None and label in monitor.held:
                        again = (*again, '-p', HELD)
                        nodes = lifecycle_nodes(p.package, p.name, label)
                        release = '; '.join(f'airspring operator activate --node {node} '
                                            f'--auth-file {out / "test.secret"}'
                                            for node in nodes)
                        print(f'airspring: {label} had been deactivated during the test: it '
                              f'comes back held; release {"it" if len(nodes) == 1 else "them"} '
                              f'with {release}', file=sys.stderr)
                    procs[i] = start(p.package, p.name, *again, label=label)
                    procs.pop()  # start() appended it; it replaces the dead one in place
            # A node that refused its input since the last look (at most PROCESS_CHECK_PERIOD
            # before the integrator exited) is the test's failure too.
            for p in procs:
                if p is not integrator and p is not recorder and not failure and \
                        (p.poll() or 0) > 0:
                    label = getattr(p, 'label', p.name)
                    failure = _node_failure(label, _log_path(out, label), p.poll())
        except KeyboardInterrupt:
            aborted_by_user = True
            print('airspring: interrupted, aborting the test', file=sys.stderr, flush=True)
            if integrator is not None and integrator.poll() is None:
                if monitor is None or not monitor.abort():
                    integrator.stop()
                integrator.wait(timeout=10)
        if monitor is not None:
            for _ in range(5):  # the final status, for the progress line
                if monitor.last is not None and TestState(monitor.last.state).final:
                    break
                monitor.spin(0.05)
        if integrator is not None:
            code = integrator.wait()
        # The rig side together (SIGINT to all, then the wait), the recorder last.
        rest = [p for p in procs if p is not recorder and p is not integrator]
        stop_all([p for p in rest if isinstance(p, NodeProcess)])
        for p in rest:
            if not isinstance(p, NodeProcess):
                p.stop()
        if recorder is not None:
            rc = recorder.stop(grace=5.0)
            if rc not in (0, None) and not recorder_lost:
                recorder_lost = True
                failure = failure or _last_error(out / 'logs' / 'recorder.log') or \
                    f'the recorder exited with code {rc}'
    except KeyboardInterrupt:
        aborted_by_user = True  # a second Ctrl-C while stopping: the finally still stops all
    finally:
        for p in procs:
            if p.poll() is None:
                p.stop()
        if monitor is not None:
            monitor.close()
        killed = [p.pid for p in procs if p.killed]
        if killed:
            clean_fastdds_shm(killed)
        claim.release()
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        for log in logs:
            log.close()
        if plots_import is not None:
            plots_import.join()  # (no return, and no exit on an error, during the import)
    last = monitor.last if monitor is not None else None
    reason = last.reason if last is not None and last.state == TestState.ABORTED else ''
    if integrator is not None and code not in (0, 1) and not failure and not aborted_by_user:
        # (named by its process: 'integrator', or 'integrator_sim_recorded' for a composed one,
        # whose corner nodes name their corner: composed.factories)
        failure = _node_failure(integrator.name, out / 'logs' / f'{integrator.name}.log', code)
    if not bag_path.exists():
        summary = _partial_summary(bag_path, RunError(f'the recorder wrote no bag at {bag_path}'))
    else:
        try:
            summary = reportmod.report_bag(bag_path,
                                           plot=str(out / 'report.png') if plot else None)
        except (ValueError, OSError) as exc:
            summary = _partial_summary(bag_path, exc)
    reason = _abort_reason(reason, summary, bag_path, None if integrator is None else
                           out / 'logs' / f'{integrator.name}.log', code)
    finished = summary.get('final_state') == 'DONE' and code == 0
    record_complete = bool(summary.get('complete')) and not recorder_lost
    summary['test_finished'] = finished
    summary['record_complete'] = record_complete
    summary['complete'] = record_complete
    summary['reason'] = reason or failure or ('interrupted by the operator'
                                              if aborted_by_user else '')
    if aborted_by_user:
        summary['exit_code'] = topology.EXIT_INTERRUPTED
    else:
        summary['exit_code'] = 0 if finished and record_complete else 1
    summary['restarts'] = dict(restarts)
    summary['run_dir'] = str(out)
    try:
        (out / 'summary.json').write_text(reportmod.to_json(
            {k: v for k, v in summary.items() if k != 'series'}, indent=2) + '\n')
    except OSError:
        pass
    return summary


class _Exited:
    """Stands in for a node process that has exited and must not be restarted."""

    def __init__(self, proc: NodeProcess):
        self._proc = proc
        self.name, self.package, self.killed = proc.name, proc.package, proc.killed
        self.label = getattr(proc, 'label', proc.name)
        self.pid = proc.pid

    def poll(self):
        return None  # never looked at again by the watch loop

    def stop(self, grace: float = 3.0) -> int:
        return self._proc.poll()

    def wait(self, timeout=None) -> int:
        return self._proc.poll()
