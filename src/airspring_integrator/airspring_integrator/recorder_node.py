"""The `recorder` node: writes every airspring topic of a test into one bag.

Subscribes raw (CDR bytes, no deserialization) to each topic of `topology.RECORDED_TOPICS` with the
publishers' QoS and stores the bytes unchanged, stamped with the receive time, under the topic's
resolved (absolute) name, as `ros2 bag record` does. With the default sqlite3 storage the bag
is committed once per step: when the integrator's status of step n arrives (the last message of
step n), everything up to it is committed and `recorder/committed` announces n; a final status
(DONE or ABORTED) once committed is announced by its stamp on `recorder/final`. A SIGKILL loses
at most the step in flight; SIGINT or SIGTERM closes the bag cleanly. The test_parameters message
also goes into the bag's custom_data. With parameter `specimens` (a vehicle's corners, e.g.
'fl,fr,rl,rr') it records each specimen's topics (/fl/reaction, ...; topology.recorded_topics):
one bag holds every specimen.

A write or commit that fails (disk full, read-only, removed) stops the test: the recorder
publishes an abort request naming the cause (topology.ABORT_REQUEST, and the same ABORTED status
on the status topic), stops committing, and exits with code 1.
While the test holds (a HOLDING status), the recorder publishes on `recorder/receipts` the step
and header stamp of the last message it recorded on each answer topic (reaction, pressure:
airspring_core.receipts), at the hold's first status and after each answer: after a watchdog hold
the integrator accepts a specimen's answers only once the recorder has them.
With `auth_file` set the recorder verifies the test id and tag (airspring_core.auth) of each
command, set-point, reaction and pressure measurement that comes over DDS, on the step's topics
and on the simulated specimen's (one published in its own process is one of the test's nodes'),
and records one that fails under `<topic>_rejected` instead: the bag holds everything, and nothing that reads those topics (report, replay, resume)
ever uses it.
"""

import importlib
import json
import sqlite3

from airspring_core import auth, receipts
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from airspring_msgs.msg import TestStatus
from std_msgs.msg import Int64, String

from airspring_integrator import cdr
from airspring_integrator.bag import (KEY_SOFTWARE_VERSION, KEY_TEST_PARAMETERS, STORAGES,
                                      BagWriter, copy_committed)
from airspring_integrator.status_bytes import state_and_step, stamp_ns, status_stamp_ns
from airspring_core import topology
from airspring_core.topology import (DISPLACEMENT_COMMAND, EXIT_ABORTED, PRESSURE_SETPOINT,
                                     RECORDER_COMMITTED, RECORDER_FINAL, STATUS, TEST_PARAMETERS)
from airspring_ros import MatchReport, now_ns, qos, run_node

# The topics whose messages carry the test's id and tag (auth.SIGNED_FIELDS): the step's
# commands and answers, and the simulated specimen's (its stroke, force, set-point and pressure).
SIGNED_TOPICS = topology.STEP_TOPICS

PARAMETERS_QOS = qos(topology.PARAMETERS_QOS)
LATCHED_QOS = qos(topology.LATCHED_QOS)  # the last 10 kept for a late reader
STATUS_QOS = qos(topology.STATUS_QOS)
# (name, type, rclpy QoS) of every recorded topic of a one-specimen test
RECORDED_TOPICS = tuple((name, type_name, qos(spec))
                        for name, type_name, spec in topology.RECORDED_TOPICS)


def recorded_topics(specimens):
    """(name, type, rclpy QoS) of every recorded topic of a test of `specimens`."""
    return tuple((name, type_name, qos(spec))
                 for name, type_name, spec in topology.recorded_topics(specimens))


def _base_name(name: str, specimens) -> str:
    """'displacement_command' for 'fl/displacement_command' (a specimen's topic), else name."""
    for s in specimens:
        if s and name.startswith(s + '/'):
            return name[len(s) + 1:]
    return name

# Errors of a bag write: sqlite's (disk full, read-only database, I/O) and the file system's.
WRITE_ERRORS = (sqlite3.Error, OSError)

# Publications of its own process a recorder awaits back from DDS per topic (recorded already).
MAX_ECHOES = 1024


def echo_key(data: bytes) -> tuple:
    """What identifies a publication among the CDR bytes of its topic: its header's stamp and
    its length. (Every recorded airspring message starts with a std_msgs/Header; the padding
    bytes of two serializations of one message differ, so the bytes themselves do not.)"""
    return data[4:12], len(data)


# Suffix of the topic under which a command that failed authentication is recorded.
REJECTED_SUFFIX = '_rejected'


def message_class(type_name: str):
    """The rclpy message class for 'pkg/msg/Type'."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class Recorder(Node):
    """Records RECORDED_TOPICS into the bag given by parameter `bag`."""

    def __init__(self, **node_args):
        """`node_args`: rclpy Node keyword arguments (e.g. context)."""
        super().__init__('recorder', **node_args)
        self.declare_parameter('bag', '', ParameterDescriptor(
            description='output bag directory; must not exist', read_only=True))
        self.declare_parameter('storage', 'sqlite3', ParameterDescriptor(
            description='storage plugin: sqlite3 (kill-safe) or mcap', read_only=True))
        self.declare_parameter('seed_bag', '', ParameterDescriptor(
            description='bag of an interrupted test whose committed steps start this bag '
                        '(airspring run --resume)', read_only=True))
        self.declare_parameter('seed_last_step', -1, ParameterDescriptor(
            description='last committed step of seed_bag to copy', read_only=True))
        self.declare_parameter(auth.PARAMETER, '', ParameterDescriptor(
            description='file of the test id and secret (mode 0600): commands without a valid '
                        'tag are recorded as <topic>_rejected; empty = not checked',
            read_only=True))
        self.declare_parameter('specimens', '', ParameterDescriptor(
            description='comma-separated specimen names whose namespaced topics are recorded '
                        '(a vehicle\'s corners: fl,fr,rl,rr); empty = the one specimen of the '
                        'SDOF, un-namespaced', read_only=True))
        names = [n.strip() for n in self.get_parameter('specimens').value.split(',')
                 if n.strip()]
        self._specimens = tuple(names) or ('',)
        self._topics = recorded_topics(self._specimens)
        self._signer = auth.signer_from({auth.PARAMETER: self.get_parameter(
            auth.PARAMETER).value})
        self.rejected = 0
        path = self.get_parameter('bag').value
        storage = self.get_parameter('storage').value
        if not path:
            raise ValueError('parameter bag (output directory) is required')
        if storage not in STORAGES:
            raise ValueError(f'parameter storage must be one of {", ".join(STORAGES)}, '
                             f'not {storage!r}')
        try:
            self.writer = BagWriter(path, storage)
        except FileExistsError as exc:
            raise ValueError(str(exc)) from None
        seed = self.get_parameter('seed_bag').value
        if seed:
            offered = {name: q for name, _, q in self._topics}
            n = copy_committed(seed, self.writer, self.get_parameter('seed_last_step').value,
                               offered)
            self.get_logger().info(f'copied {n} messages of steps 0..'
                                   f'{self.get_parameter("seed_last_step").value} from {seed}')
        if storage == 'mcap':
            self.get_logger().warn('mcap bags are readable only if the recorder is closed '
                                   'cleanly; use storage sqlite3 to survive a crash')
        self._clock = self.get_clock()
        self.failed = None  # the write error that stopped recording, if any
        self.final_recorded = False  # a DONE or ABORTED status is in the bag
        self.exit_code = 0
        self._committed_pub = self.create_publisher(Int64, RECORDER_COMMITTED, PARAMETERS_QOS)
        self._final_pub = self.create_publisher(Int64, RECORDER_FINAL, LATCHED_QOS)
        self._status_pub = self.create_publisher(TestStatus, STATUS, STATUS_QOS)
        self._abort_pub = self.create_publisher(TestStatus, topology.ABORT_REQUEST, LATCHED_QOS)
        self._receipts_pub = self.create_publisher(String, topology.RECORDER_RECEIPTS,
                                                   PARAMETERS_QOS)
        self._last_answers = {}  # answer topic -> CDR bytes of the last message recorded
        self._answer_classes = {}  # answer topic -> its message class
        self._holding = False  # the last status recorded is HOLDING
        self._subscriptions_by_topic = {}
        self._echoes = {}  # topic -> {echo_key: count} of own publications DDS brings back
        for name, type_name, offered in self._topics:
            topic = self.resolve_topic_name(name)
            record = self._callback(topic, type_name, offered, name)
            if _base_name(name, self._specimens) in topology.RIG_SIDE_PUBLISHES:
                record = self._receipted(topic, record, message_class(type_name))
            # (the bag keeps the writers' QoS; a reader of limit events keeps every one: a burst
            # of more than 10 from several writers would lose the oldest: topology.reader_qos)
            reader = topology.reader_qos(topology.TOPIC_QOS[_base_name(name, self._specimens)])
            self._subscriptions_by_topic[topic] = self.create_subscription(
                message_class(type_name), name, record, qos(reader), raw=True)
        self.get_logger().info(f'recording {len(self._topics)} topics to {path} ({storage})')
        # What each subscription has matched, for the integrator's start (topology.MATCHED).
        self._match_report = MatchReport(self, topology.MATCH_REPORT,
                                         [name for name, _, _ in self._topics])

    def _callback(self, topic, type_name, qos, name):
        name = _base_name(name, self._specimens)
        is_status = name == STATUS
        is_parameters = name == TEST_PARAMETERS
        signed = self._signer is not None and name in SIGNED_TOPICS
        # (the fields a tag covers, read from the bytes: cdr.reader, faster than rclpy's)
        read = cdr.reader(message_class(type_name)) if signed else None
        # The step's own messages wait for its status (one commit per step); a status, a limit
        # event and the parameters are committed at once.
        commit_now = name in (STATUS, topology.LIMIT_EVENT, TEST_PARAMETERS)

        echoes = self._echoes.setdefault(topic, {})

        def callback(data: bytes, msg=None) -> bool:
            """`data` the message's CDR bytes; `msg` the message itself when it was published
            in this process (a composed process), so it is not deserialized again. True if it
            was written now to the topic itself (not a copy recorded before, not one set apart
            under `<topic>_rejected`, nor after a failed write)."""
            if msg is None and echoes:
                key = echo_key(data)
                if key in echoes:
                    # DDS bringing back a publication of this process, recorded at publication
                    if echoes[key] > 1:
                        echoes[key] -= 1
                    else:
                        del echoes[key]
                    return False
            if self.failed is not None:
                return False
            where = topic
            if signed and msg is None and self._signer.check(type_name, topic, read(data)):
                where = topic + REJECTED_SUFFIX
                self.rejected += 1
            try:
                self.writer.write(where, type_name, qos, self._now_ns(), data)
                if is_parameters:
                    self._store_parameters(data)
                if commit_now:
                    self.writer.commit()
            except WRITE_ERRORS as exc:
                self._write_failed(exc)
                return False
            if is_status:
                state, step = state_and_step(data)
                holding = state == TestStatus.STATE_HOLDING
                if holding and not self._holding:
                    self._publish_receipts()
                self._holding = holding
                if state != TestStatus.STATE_IDLE:
                    self._committed_pub.publish(Int64(data=int(step)))
                if state in (TestStatus.STATE_DONE, TestStatus.STATE_ABORTED):
                    self.final_recorded = True
                    self._final_pub.publish(Int64(data=status_stamp_ns(data)))
            return where == topic
        return callback

    def _receipted(self, topic: str, record, cls):
        """The callback of answer topic `topic` (of message class `cls`): records the
        message (`record`), keeps it as the topic's last, and while the test holds publishes
        the receipts."""
        self._answer_classes[topic] = cls

        def callback(data: bytes, msg=None) -> None:
            if record(data, msg):
                self._last_answers[topic] = data
                if self._holding:
                    self._publish_receipts()
        return callback

    def _publish_receipts(self) -> None:
        """The step and header stamp of the last message recorded on each answer topic
        (airspring_core.receipts), read from its bytes only now: a hold is rare."""
        got = {}
        for topic, data in self._last_answers.items():
            msg = deserialize_message(data, self._answer_classes[topic])
            got[topic] = (msg.step, stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))
        self._receipts_pub.publish(String(data=receipts.encode(got)))

    def local_callback(self, sub):
        """The callback of subscription `sub` for a message object published in this process
        (airspring_ros.LocalDelivery): `record(msg, to_dds)` records its CDR bytes, as DDS
        would deliver them, at once; with `to_dds` the publication also goes to DDS, and the
        copy that DDS brings back to `sub` is dropped (matched by `echo_key`; at most
        `MAX_ECHOES` are awaited per topic)."""
        callback = sub.callback
        echoes = self._echoes.setdefault(sub.topic_name, {})
        serialize = cdr.serializer(sub.msg_type)  # the same bytes as rclpy's, faster

        def record(msg, to_dds: bool = False) -> None:
            data = serialize(msg)
            if to_dds:
                key = echo_key(data)
                echoes[key] = echoes.get(key, 0) + 1
                if len(echoes) > MAX_ECHOES:  # copies DDS never brought back
                    del echoes[next(iter(echoes))]
            callback(data, msg)
        return record

    def flushed(self) -> bool:
        """The test's final status is recorded, or recording has stopped: in a composed
        process (`airspring_ros.spin`) the nodes may now be destroyed."""
        return self.final_recorded or self.failed is not None

    def _now_ns(self) -> int:
        """The receive time [ns]: the node's ROS clock, which is the system clock unless
        simulated time is on (then the clock's own reading)."""
        return now_ns(self._clock)

    def _write_failed(self, exc: BaseException) -> None:
        """Stop recording and stop the test, with the cause on one line."""
        text = ' '.join(str(exc).split()) or type(exc).__name__
        self.failed = f'recorder: cannot write bag {self.writer.path}: {text}'
        self.get_logger().error(self.failed)
        self.exit_code = EXIT_ABORTED
        msg = TestStatus(state=TestStatus.STATE_ABORTED, reason=self.failed)
        self._abort_pub.publish(msg)  # the integrator follows it
        self._status_pub.publish(msg)  # for whoever watches the status (the bag takes no more)

    def _store_parameters(self, data: bytes) -> None:
        text = deserialize_message(data, String).data
        self.writer.set_custom_data(KEY_TEST_PARAMETERS, text)
        try:
            version = json.loads(text).get(KEY_SOFTWARE_VERSION)
        except (json.JSONDecodeError, AttributeError):
            self.get_logger().warn('test_parameters is not a JSON object')
            return
        if version is not None:
            self.writer.set_custom_data(KEY_SOFTWARE_VERSION, str(version))

    def destroy_node(self):
        writer = getattr(self, 'writer', None)
        if writer is not None:
            try:
                writer.close()
                self.get_logger().info(f'closed {writer.path}: {writer.message_count} messages, '
                                       f'{self.rejected} rejected')
            except WRITE_ERRORS as exc:
                self.exit_code = EXIT_ABORTED
                self.get_logger().error(f'cannot close bag {writer.path}: '
                                        f'{" ".join(str(exc).split())}')
        super().destroy_node()


def main(args=None) -> int:
    return run_node(Recorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
