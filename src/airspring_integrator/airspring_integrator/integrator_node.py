"""The integrator node: the virtual structure of a pseudo-dynamic test (paper Fig. 7).

It declares the test as ROS parameters (config.PARAMETERS: the same names as `airspring --set`),
runs the lockstep loop of `loop.PseudoDynamicLoop` and publishes what it decides: for each step the
displacement command and the gas-law pressure set-point, then, once the reaction and the pressure
of that step are in, the status. With k specimens (a vehicle's corners) it publishes each specimen's command and
set-point on the specimen's topics (`fl/displacement_command`, ..., topology.specimen_topic) and
commits step n once every specimen's reaction and pressure of step n is in. Services start_test
and resume_test (airspring_msgs/srv/OperatorRequest: with the test's secret, taken only with the
test's id, a fresh nonce and a valid tag, interlock.OperatorRequests), pause_test and abort_test
(std_srvs/Trigger: anyone may halt a test). A watchdog timer holds the test (re-sending the
awaited command) when no measurement arrives in `step_timeout` (re-sending to the specimens that
have not answered)
and aborts after `abort_timeout`; in such a hold an answer is accepted only once the recorder has
recorded that very message (`recorder/receipts`, airspring_core.receipts), so that a restarted
node's answers are all in the bag; so it is after a new writer appears on an answer topic while
the test is paused or held. When the test ends the node publishes DONE (or ABORTED) and
exits with 0 (1 on abort) once the recorder reports that status committed (`recorder/final`, at
most FINAL_WAIT s; without a recorder, once DDS has it acknowledged). No callback blocks; the
loop is driven by message arrivals.
"""

import json
import time

from airspring_core import auth, receipts
from airspring_msgs.msg import (DisplacementCommand, LimitEvent, PressureMeasurement,
                                PressureSetpoint, ReactionMeasurement, TestStatus)
from rclpy.duration import Duration
from rclpy.node import Node
from airspring_msgs.srv import OperatorRequest
from std_msgs.msg import Int64, String
from std_srvs.srv import Trigger

from airspring_core import interlock, loop
from airspring_integrator import config
from airspring_integrator.status_bytes import stamp_ns
from airspring_core import topology
from airspring_ros import MatchReport, declare, header_stamp, publish_refusal, qos, run_node

SOFTWARE_VERSION = '0.1.0'
# [s] the longest the node waits at the end for its final status to be committed by the recorder
# (without a recorder: acknowledged by every reader)
FINAL_WAIT = 2.0
START_SETTLE = 0.5  # [s] see IntegratorNode.start_settle
# [s] a test not started this long after the node's start logs what it is waiting for (and
# again whenever that changes)
WAIT_REPORT_AFTER = 5.0


class FinalStatuses:
    """Whether the last final status (DONE or ABORTED) this node published is in the bag: the
    recorder announces the stamp of every final status it commits, another node's too (an
    abort from `airspring run` or a hardware bridge), so only this node's last stamp counts."""

    def __init__(self):
        self.last = None  # [ns] the stamp of this node's last final status
        self._committed = set()  # [ns] the stamps the recorder announced

    def published(self, stamp: int) -> None:
        self.last = stamp

    def committed(self, stamp: int) -> None:
        self._committed.add(stamp)

    @property
    def in_bag(self) -> bool:
        return self.last is not None and self.last in self._committed


class IntegratorNode(Node):
    """Runs one pseudo-dynamic test and exits."""

    def __init__(self):
        super().__init__('integrator')
        self._name = self.get_name()  # (rclpy's get_name is a C call of about 1 µs, per answer)
        params = declare(self, tuple(config.PARAMETERS.values()))
        self.loop = loop.PseudoDynamicLoop(params)
        self.params = params
        self._specimens = self.loop.specimens
        self._signer = auth.signer_from(params)
        self._rejected = {}  # node -> messages it refused (its latest LimitEvent; this one's)
        # step -> the reason of the last message of that step refused by a node (this one's
        # answers, or a rig side's commands): the watchdog's hold names it
        self._refusals = {}
        if params['resume_from']:
            from airspring_integrator.bag import specimen_series
            rec = specimen_series(params['resume_from'], self._specimens)
            last = self.loop.restore(rec.step, rec.t, rec.stroke_command, rec.force,
                                     rec.pressure)
            self.get_logger().info(f'resuming {params["resume_from"]} after step {last}')
        self.finished = False
        self.exit_code = topology.EXIT_OK
        self._sent_at = None
        self._held_since = None
        self._sent_step = None
        self._ready_since = None
        self._status_at = 0.0
        self._receipts = receipts.ReceiptGate()  # a gated specimen's answers, until recorded
        self._writers = None  # answer topic -> writers matched at the last tick, once started
        self._wait_for = [n.strip() for n in params['wait_for_nodes'].split(',') if n.strip()]
        # Recorder gate: step n + 2 is sent only once the recorder has committed step n.
        self._committed = None if 'recorder' in self._wait_for else float('inf')
        self._gated = None  # (command, since) held back until the recorder catches up
        self._trip_known = None  # the last trip published as a LimitEvent (by whom tripped it)
        # The end: the last final status published (DONE or ABORTED) is in the bag, then the
        # node is finished.
        self._finals = FinalStatuses()
        self._finishing_since = None
        # [s] the peers stay ready this long before the test starts, so that the endpoints of
        # other processes match too (0 in a process that holds every peer and the recorder)
        self.start_settle = START_SETTLE

        step_qos = qos(topology.STEP_QOS)
        topic = topology.specimen_topic
        self._cmd_pubs = [self.create_publisher(DisplacementCommand,
                                                topic(s, topology.DISPLACEMENT_COMMAND), step_qos)
                          for s in self._specimens]
        self._sp_pubs = [self.create_publisher(PressureSetpoint,
                                               topic(s, topology.PRESSURE_SETPOINT), step_qos)
                         for s in self._specimens]
        # (fully qualified: each specimen's tags are bound to its topics, auth.canonical_bytes)
        self._command_topics = [(sp.topic_name, cmd.topic_name)
                                for sp, cmd in zip(self._sp_pubs, self._cmd_pubs)]
        self._status_pub = self.create_publisher(TestStatus, topology.STATUS,
                                                 qos(topology.STATUS_QOS))
        self._status_msg = TestStatus()
        self.create_subscription(LimitEvent, topology.LIMIT_EVENT, self._limit_callback(''),
                                 qos(topology.LATCHED_READER_QOS))
        for s in self._specimens:  # each specimen's rig-side refusals, in its namespace
            if s:
                self.create_subscription(LimitEvent, topic(s, topology.LIMIT_EVENT),
                                         self._limit_callback(s),
                                         qos(topology.LATCHED_READER_QOS))
        self._limit_pub = self.create_publisher(LimitEvent, topology.LIMIT_EVENT,
                                                qos(topology.LATCHED_QOS))
        params_pub = self.create_publisher(String, topology.TEST_PARAMETERS, qos(topology.PARAMETERS_QOS))
        params_pub.publish(String(data=json.dumps(
            {**params, 'software_version': SOFTWARE_VERSION}, sort_keys=True)))
        # Each specimen's reaction and pressure topics, fully qualified (as the reports name them).
        self._answer_topics = [tuple(self.resolve_topic_name(topic(s, t))
                                     for t in (topology.REACTION, topology.PRESSURE))
                               for s in self._specimens]
        self._reaction_subs = [self.create_subscription(
            ReactionMeasurement, topic(s, topology.REACTION), self._reaction_callback(j),
            step_qos) for j, s in enumerate(self._specimens)]
        self._pressure_subs = [self.create_subscription(
            PressureMeasurement, topic(s, topology.PRESSURE), self._pressure_callback(j),
            step_qos) for j, s in enumerate(self._specimens)]
        # What the endpoints of each node of the test have matched (topology.MATCHED), by node
        # as wait_for_nodes names it. This node publishes its own report too (for a monitor)
        # and reads it directly for its start.
        self._reports = {}
        for ns in dict.fromkeys(('', *self._specimens)):
            self.create_subscription(String, topic(ns, topology.MATCHED), self._on_report,
                                     qos(topology.MATCH_REPORT.reader_qos))
        self._own_report = MatchReport(self, topology.MATCH_REPORT,
                                       [name for name, _, _ in
                                        topology.recorded_topics(self._specimens)])
        self._started_at = time.monotonic()
        self._wait_logged = None  # what the start waited for when last logged
        self.create_subscription(Int64, topology.RECORDER_COMMITTED, self._on_recorder_committed,
                                 qos(topology.PARAMETERS_QOS))
        self.create_subscription(Int64, topology.RECORDER_FINAL, self._on_recorder_final,
                                 qos(topology.LATCHED_QOS))
        self.create_subscription(String, topology.RECORDER_RECEIPTS, self._on_receipts,
                                 qos(topology.PARAMETERS_QOS))
        # (a request signed before this process started was meant for another: refused)
        self._operator = interlock.OperatorRequests(self.get_name(), self._signer,
                                                    since_ns=time.time_ns())
        self._start_srv = self.create_service(OperatorRequest, topology.START_TEST,
                                              self._srv_start)
        self.create_service(Trigger, topology.PAUSE_TEST, self._srv_pause)
        self._resume_srv = self.create_service(OperatorRequest, topology.RESUME_TEST,
                                               self._srv_resume)
        self.create_service(Trigger, topology.ABORT_TEST, self._srv_abort)
        # The other nodes' abort requests (not STATUS: each status of this node would come back)
        self.create_subscription(TestStatus, topology.ABORT_REQUEST, self._on_abort_request,
                                 qos(topology.LATCHED_QOS))
        self._timer = self.create_timer(0.05, self._tick)
        self._publish_status()

    # ----- message handlers ------------------------------------------------------------------
    def _reaction_callback(self, j: int):
        topic = self._answer_topics[j][0]

        def on_reaction(msg: ReactionMeasurement, recorded: bool = False) -> None:
            if not recorded and self._refused(topology.REACTION_TYPE, topic, msg):
                return
            if not recorded and self._receipts.gates(topic):
                self._offer(topic, msg, lambda: on_reaction(msg, True))
                return
            self._after(self.loop.on_reaction(msg.step, msg.stroke, msg.force, j))
        return on_reaction

    def _pressure_callback(self, j: int):
        topic = self._answer_topics[j][1]

        def on_pressure(msg: PressureMeasurement, recorded: bool = False) -> None:
            if not recorded and self._refused(topology.PRESSURE_TYPE, topic, msg):
                return
            if not recorded and self._receipts.gates(topic):
                self._offer(topic, msg, lambda: on_pressure(msg, True))
                return
            self._after(self.loop.on_pressure(msg.step, msg.pressure_gauge, msg.settled, j))
        return on_pressure

    def _refused(self, type_name: str, topic: str, msg) -> bool:
        """True for an answer without this test's id and a valid tag (a stranger's, or a rig
        side without the test's secret): never given to the loop, counted in the status's
        rejected_messages and reported as a LimitEvent (ACTION_REPORT); the test goes on and
        waits for the rig side's own answer."""
        name = self._name
        refusal = interlock.tag_refusal(name, self._signer, type_name, topic, msg,
                                           self._rejected.get(name, 0))
        if refusal is None:
            return False
        self._report(refusal)
        return True

    def _report(self, refusal) -> None:
        """A message or request of this node's refused: counted, published, in the status."""
        self._rejected[self.get_name()] = refusal.rejected_messages
        self._refused_at(refusal.step, refusal.reason)
        publish_refusal(self, self._limit_pub, refusal)
        self._publish_status()

    def _offer(self, topic: str, msg, deliver) -> None:
        """An answer on a gated topic (since a watchdog hold, or a new writer seen while the
        test was paused or held: a rig-side node was lost, maybe restarted): delivered once
        the recorder has reported it, by its step and header stamp, and every gated topic of
        its specimen has such an answer (airspring_core.receipts). Kept while the test runs,
        it holds the test at once: the recorder reports what it has recorded while the test
        holds."""
        key = (msg.step, stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))
        due = self._receipts.offer(topic, key, deliver)
        if not due and self.loop.state == loop.RUNNING:
            self.loop.hold(f'the recorder has not reported recording the answer of step '
                           f'{msg.step} on {topic}; holding until it does')
            self.get_logger().warn(self.loop.reason)
            self._publish_status()
        for answer in due:
            answer()

    def _on_receipts(self, msg: String) -> None:
        try:
            got = receipts.decode(msg.data)
        except ValueError as exc:
            self.get_logger().warn(f'recorder receipts ignored ({exc}): {msg.data[:200]!r}')
            return
        for due in self._receipts.update(got):
            due()

    def _recorder_matches(self) -> dict:
        """The recorder's subscriptions (fully qualified topic) -> writers matched, as it
        last reported them (empty before its first report)."""
        report = self._reports.get('recorder') or {}
        return {t: min(counts) for t, counts in report.get('subscribes', {}).items()}

    def _on_abort_request(self, msg: TestStatus) -> None:
        # An abort requested by another node of the test (topology.ABORT_REQUEST) stops it.
        if msg.state == TestStatus.STATE_ABORTED and \
                self.loop.state not in (loop.ABORTED, loop.DONE):
            self.loop.abort(f'aborted by another node: {msg.reason}')
            self._after(None)

    def _limit_callback(self, specimen: str):
        return lambda msg: self._on_limit_event(msg, specimen)

    def _on_limit_event(self, msg: LimitEvent, specimen: str = '') -> None:
        if msg.node in ('', self.get_name()):
            return  # our own, or a node that does not name itself
        node = topology.specimen_node(specimen, msg.node)
        self._rejected[node] = max(self._rejected.get(node, 0), msg.rejected_messages)
        if msg.action == LimitEvent.ACTION_REPORT:
            self._refused_at(msg.step, f'specimen {specimen}: {msg.reason}' if specimen
                             else msg.reason)
        if msg.action == LimitEvent.ACTION_REPORT or self.loop.state in (loop.ABORTED, loop.DONE):
            self._publish_status()
            return
        reason = f'specimen {specimen}: {msg.reason}' if specimen else msg.reason
        self.loop.trip_from_outside(loop.LimitTrip(
            msg.step, msg.limit, msg.value, msg.threshold, msg.action == LimitEvent.ACTION_HOLD,
            reason, specimen))
        self._trip_known = self.loop.trip  # (the node that refused published it)
        self.get_logger().error(reason)
        self._publish_status()
        self._after(None)

    def _after(self, command) -> None:
        """Publish what the loop decided after a message or an operator action."""
        if command is not None:
            self._publish_status(self._send_gated(command))
        elif self.loop.last is not None and self.loop.command is not None and \
                self.loop.last.step == self.loop.command.step:
            self._publish_status()  # the step completed without a new command (done/paused/trip)
        # Each trip once: a later one (a second hold after a resume, the watchdog's abort)
        # is published too.
        if self.loop.trip is not None and self.loop.trip is not self._trip_known:
            self._publish_limit(self.loop.trip)
        if self.loop.state in (loop.DONE, loop.ABORTED):
            self._finish()

    def _recorder_allows(self, step: int) -> bool:
        committed = -1 if self._committed is None else self._committed
        return step <= committed + 2

    def _send_gated(self, cmd: loop.Command):
        """Send `cmd` if the recorder allows it (returns the stamp), else hold it back (None)."""
        if self._recorder_allows(cmd.step):
            self._gated = None
            return self._send(cmd)
        self._gated = (cmd, time.monotonic())
        return None

    def _on_recorder_committed(self, msg: Int64) -> None:
        self._committed = max(msg.data, -1 if self._committed is None else self._committed)
        if self._gated is not None and self._recorder_allows(self._gated[0].step) and \
                self.loop.state in (loop.RUNNING, loop.HOLDING) and \
                self.loop.command is self._gated[0]:
            self._send_gated(self._gated[0])

    def _send(self, cmd: loop.Command, missing=None):
        """Publish the set-point and the command of `cmd` to every specimen, or, with
        `missing` (loop.missing()), only to the specimens that have not answered both; returns
        their stamp. A specimen gets both again even when one of its answers is in: its
        simulated bellows answers the stroke only with the pressure of the same step, which it
        may have missed (a node that joined late, or restarted)."""
        stamp = header_stamp(self.get_clock())
        which = range(len(self._specimens)) if missing is None else [j for j, _, _ in missing]
        for j in which:
            sp = PressureSetpoint(step=cmd.step, pressure_gauge=cmd.pressures_gauge[j])
            sp.header.stamp = stamp
            out = DisplacementCommand(step=cmd.step, time=cmd.time, stroke=cmd.strokes[j])
            out.header.stamp = stamp
            if self._signer is not None:
                sp_topic, cmd_topic = self._command_topics[j]
                self._signer.sign(topology.PRESSURE_SETPOINT_TYPE, sp_topic, sp)
                self._signer.sign(topology.DISPLACEMENT_COMMAND_TYPE, cmd_topic, out)
            self._sp_pubs[j].publish(sp)
            self._cmd_pubs[j].publish(out)
        self._sent_at = time.monotonic()
        if cmd.step != self._sent_step:  # a new step, not a watchdog repeat
            self._sent_step = cmd.step
            self._held_since = self._sent_at
        return stamp

    def _publish_status(self, stamp=None) -> None:
        """The test's state after the last committed step, once per step and on every change.

        It goes out after the next step's command, off the critical path, and costs no more
        than it must: one message object reused (publish copies it) and, after a command, that
        command's stamp instead of another clock reading (bench/README.md).
        """
        msg = self._status_msg
        msg.state, msg.ignored_messages, msg.reason = self.loop.state, self.loop.ignored, \
            self.loop.reason
        msg.rejected_messages = sum(self._rejected.values())
        last = self.loop.last
        if last is not None:
            msg.step, msg.time, msg.stroke, msg.force = last.step, last.time, last.stroke, \
                last.force
            msg.energy_error, msg.tracking_error = last.energy_error, last.tracking_error
        msg.header.stamp = stamp if stamp is not None else header_stamp(self.get_clock())
        self._status_pub.publish(msg)
        if msg.state in (TestStatus.STATE_DONE, TestStatus.STATE_ABORTED):
            self._finals.published(stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))
        self._status_at = time.monotonic()

    def _publish_limit(self, trip: loop.LimitTrip) -> None:
        self._trip_known = trip
        msg = LimitEvent(node=self.get_name(), step=trip.step, limit=trip.limit,
                         value=float(trip.value),
                         threshold=float(trip.threshold),
                         action=LimitEvent.ACTION_HOLD if trip.hold else LimitEvent.ACTION_ABORT,
                         reason=trip.reason)
        msg.header.stamp = header_stamp(self.get_clock())
        self._limit_pub.publish(msg)
        self.get_logger().error(trip.reason)

    @property
    def specimens(self) -> tuple:
        """The test's specimens as the loop names them (('',) for the SDOF's one)."""
        return tuple(self._specimens)

    @property
    def wait_for(self) -> tuple:
        """The nodes the test waits for before it starts (parameter wait_for_nodes)."""
        return tuple(self._wait_for)

    def _finish(self) -> None:
        """The test is DONE or ABORTED: its final status goes out, and the node is finished once
        the recorder has committed it (at most FINAL_WAIT s); without a recorder, once DDS has
        every reader's acknowledgement (at most FINAL_WAIT s). The exit code is set at once (a
        SIGINT meanwhile still ends the process with it)."""
        if self.finished or self._finishing_since is not None:
            return
        self._publish_status()
        self.exit_code = topology.EXIT_OK if self.loop.state == loop.DONE else \
            topology.EXIT_ABORTED
        self._finishing_since = time.monotonic()
        if 'recorder' in self._wait_for:
            self._maybe_finished()
            return
        try:
            self._status_pub.wait_for_all_acked(Duration(seconds=FINAL_WAIT))
        except Exception as exc:  # rclpy's RCLError: the context is shutting down (a SIGINT
            # racing an abort); the status is published, only its acknowledgement is unknown
            self.get_logger().warn(f'final status not acknowledged: '
                                   f'{" ".join(str(exc).split())}')
        self._finished()

    def _on_recorder_final(self, msg: Int64) -> None:
        self._finals.committed(msg.data)
        self._maybe_finished()

    def _maybe_finished(self) -> None:
        if self._finishing_since is None or self.finished:
            return
        if self._finals.in_bag:
            self._finished()
        elif time.monotonic() - self._finishing_since > FINAL_WAIT:
            self.get_logger().warn(f'the recorder has not reported the final status committed '
                                   f'within {FINAL_WAIT:g} s')
            self._finished()

    def _finished(self) -> None:
        kept = self._receipts.deferred
        self.get_logger().info(topology.final_log_line(loop.STATE_NAMES[self.loop.state],
                                                       self.loop.reason, self.loop.ignored) + (
                                   f'; {kept} answers kept until the recorder had them'
                                   if kept else ''))
        self.finished = True

    # ----- timer: autostart and watchdog -----------------------------------------------------
    def _awaited(self) -> list:
        """What the start still waits for, one line each, empty when everything is there and
        matched: every node of `wait_for_nodes`; our own endpoints; the report of each of them
        that reports (topology.MATCHED), and both ends of every step topic of those reports
        matched (topology.unmatched: a writer that has not matched a reader yet would lose what
        it sends); when a recorder is expected, every publisher of the test as matched by the
        recorder."""
        names = {topology.node_key(name, ns) for name, ns in self.get_node_names_and_namespaces()}
        absent = [n for n in self._wait_for if n not in names]
        if absent:
            return [f'node {n} is not in the graph' for n in absent]
        wait = set(self._wait_for)
        recorder = 'recorder' in wait
        node = topology.specimen_node
        own = self._status_pub.get_subscription_count() >= topology.status_readers(wait) and all(
            cmd.get_subscription_count() >= (node(s, 'rig') in wait) + recorder
            and sp.get_subscription_count() >= (node(s, 'pressure_controller') in wait) + recorder
            and r.get_publisher_count() >= 1 and p.get_publisher_count() >= 1
            for s, cmd, sp, r, p in zip(self._specimens, self._cmd_pubs, self._sp_pubs,
                                        self._reaction_subs, self._pressure_subs))
        if not own:
            return ['the integrator\'s own commands and answers are not matched yet']
        reporting = [n for n in self._wait_for if topology.node_spec(n) is not None]
        silent = [n for n in reporting if n not in self._reports]
        if silent:
            return [f'node {n} has not reported its endpoints ({topology.MATCHED})'
                    for n in silent]
        # Every report counts for what each end must match (a live view's readers too); the
        # waited nodes' ends and this node's are checked.
        me = topology.node_key(self.get_name(), self.get_namespace())
        reports = {**{n: r for n, r in self._reports.items() if n in names},
                   me: self._own_report.current()}
        out = topology.unmatched(reports, [*reporting, me])
        if recorder:
            rec = self._recorder_matches()
            expect = topology.recorded_publishers(wait, self._specimens)
            out += [f'the recorder has matched {rec.get(self.resolve_topic_name(t), 0)} of '
                    f'{n} writers of {t}' for t, n in expect.items()
                    if rec.get(self.resolve_topic_name(t), 0) < n]
        return out

    def _watch_writers(self, state: int) -> None:
        """A writer that appears on a specimen's answer topic while the test is paused or held
        (its rig-side node restarted meanwhile: no watchdog hold gates a pause or a limit's
        hold, nor a specimen that a watchdog hold does not await) gates that specimen as a
        watchdog hold does: its answers are taken only once the recorder has recorded them
        (airspring_core.receipts; an answer kept once the test runs again holds it until the
        recorder reports it). A writer counted by the subscription's match count, read every
        tick: a new writer that matches in the tick in which a killed one's lease ends (20 s
        after the kill) is not seen. While the test runs a new writer gates nothing: a node
        lost then brings a watchdog hold, unless it is back between two steps (a long `delay`,
        or a command held back for the recorder), and a stranger's writer must not stall the
        test."""
        counts = {}
        for j, topics in enumerate(self._answer_topics):
            subs = (self._reaction_subs[j], self._pressure_subs[j])
            counts.update(zip(topics, (sub.get_publisher_count() for sub in subs)))
        if self._writers is not None:
            for j, topics in enumerate(self._answer_topics):
                new = [t for t in topics if counts[t] > self._writers[t]]
                if new and state in (loop.PAUSED, loop.HOLDING) and \
                        not self._receipts.gates(topics[0]):
                    self._receipts.hold(j, topics)
                    self.get_logger().warn(
                        f'a new writer on {", ".join(new)}: answers on {", ".join(topics)} '
                        f'are taken once the recorder has them')
        self._writers = counts

    def _on_report(self, msg: String) -> None:
        try:
            report = topology.read_report(msg.data)
        except ValueError as exc:
            self.get_logger().warn(f'endpoint report ignored ({exc}): {msg.data[:200]!r}')
            return
        self._reports[report['node']] = report

    def _tick(self) -> None:
        now = time.monotonic()
        if self._finishing_since is not None:
            self._maybe_finished()
            return
        state = self.loop.state
        if state != loop.IDLE and 'recorder' in self._wait_for:
            self._watch_writers(state)
        if state in (loop.IDLE, loop.PAUSED, loop.HOLDING) and now - self._status_at > 1.0:
            self._publish_status()  # heartbeat: a monitor joining now learns the state
        if state == loop.IDLE and self.params['autostart']:
            awaited = self._awaited()
            if awaited:
                self._ready_since = None
                if now - self._started_at > WAIT_REPORT_AFTER and awaited != self._wait_logged:
                    when = f'not started after {WAIT_REPORT_AFTER:g} s' \
                        if self._wait_logged is None else 'still not started'
                    self.get_logger().warn(f'{when}; waiting for: {"; ".join(awaited)}')
                    self._wait_logged = awaited
            elif self._ready_since is None:
                self._ready_since = now
            elif now - self._ready_since > self.start_settle:
                self._after(self.loop.start())
            return
        if self._gated is not None and state in (loop.RUNNING, loop.HOLDING):
            cmd, since = self._gated
            if now - since > self.params['abort_timeout']:
                self.loop.abort(f'the recorder has not committed step {cmd.step - 2} in '
                                f'{now - since:.1f} s (abort_timeout '
                                f'{self.params["abort_timeout"]} s); the record cannot go on')
                self._after(None)
            return
        awaiting = self.loop.command is not None and (
            self.loop.last is None or self.loop.last.step != self.loop.command.step)
        if state not in (loop.RUNNING, loop.HOLDING) or not awaiting or self._sent_at is None \
                or self.loop.trip is not None:
            return  # (a limit hold waits for the operator: nothing to re-send or time out)
        waited = now - self._sent_at
        total = now - self._held_since
        if total > self.params['abort_timeout']:
            self.loop.abort(f'watchdog: {self._unanswered()} in {total:.1f} s (abort_timeout '
                            f'{self.params["abort_timeout"]} s)')
            self.loop.trip = loop.LimitTrip(self.loop.command.step, 'abort_timeout', total,
                                            self.params['abort_timeout'], False, self.loop.reason)
            self._after(None)
        elif waited > self.params['step_timeout']:
            if state == loop.RUNNING:
                what = self._unanswered()  # (before the gate: a new writer's answers kept)
                if 'recorder' in self._wait_for:  # a restarted node's answers: recorded first
                    for j, _, _ in self.loop.missing():
                        self._receipts.hold(j, self._answer_topics[j])
                self.loop.hold(f'watchdog: {what} in {waited:.1f} s; holding and re-sending')
                self.get_logger().warn(self.loop.reason)
                self._publish_status()
            # idempotent: a rig answers a repeat, never re-applies; only unanswered specimens
            self._send(self.loop.command, self.loop.missing())

    def _refused_at(self, step: int, reason: str) -> None:
        """Keep the reason of a refused message of `step`, for the watchdog (the awaited step's
        and the one before it only)."""
        awaited = self.loop.command.step if self.loop.command is not None else 0
        if step >= awaited - 1:
            self._refusals = {s: r for s, r in self._refusals.items() if s >= awaited - 1}
            self._refusals[int(step)] = reason

    def _unanswered(self) -> str:
        """What the awaited step lacks, for the watchdog: no measurement (and the last message
        of that step a node refused: a rig side without the test's secret answers untagged), or
        answers kept that the recorder has not reported recording (airspring_core.receipts)."""
        held = self._receipts.held
        if not held:
            step = self.loop.command.step
            refused = self._refusals.get(step)
            return f'no measurement for step {step}' + (
                f' (the last one refused: {refused})' if refused else '')
        return 'the recorder has not reported recording ' + ', '.join(
            f'the answer of step {step} on {t}' for t, (step, _) in sorted(held.items()))

    # ----- services --------------------------------------------------------------------------
    def _service(self, response, action):
        try:
            command = action()
        except RuntimeError as exc:
            response.success, response.message = False, str(exc)
            return response
        self._after(command)
        self._publish_status()
        response.success = True
        response.message = f'test is {loop.STATE_NAMES[self.loop.state]}'
        return response

    def _authorized(self, service, request, response, action):
        """`_service` of an OperatorRequest that the test's credentials allow; else refused
        (response.success False, its reason), counted in rejected_messages and reported as a
        LimitEvent (REPORT), and nothing is done."""
        name = self.get_name()
        last = self.loop.last
        refusal = self._operator.refusal(service.service_name, request,
                                         0 if last is None else last.step,
                                         self._rejected.get(name, 0), time.time_ns())
        if refusal is None:
            return self._service(response, action)
        self._report(refusal)
        response.success, response.message = False, refusal.reason
        return response

    def _srv_start(self, request, response):
        return self._authorized(self._start_srv, request, response, self.loop.start)

    def _srv_pause(self, request, response):
        return self._service(response, self.loop.pause)

    def _srv_resume(self, request, response):
        return self._authorized(self._resume_srv, request, response, self.loop.resume)

    def _srv_abort(self, request, response):
        return self._service(response, lambda: self.loop.abort('aborted by operator'))


def main(args=None):
    raise SystemExit(run_node(IntegratorNode, args=args))


if __name__ == '__main__':
    main()
