"""Test bags: rosbags round trip, the recorder and replay executables over DDS, kill safety."""

import dataclasses
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import pytest
import yaml
from airspring_msgs.msg import (DisplacementCommand, LimitEvent, PressureMeasurement,
                                PressureSetpoint, ReactionMeasurement)
from airspring_msgs.msg import TestStatus as Status  # not "Test*": pytest would collect it
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

from airspring_integrator.bag import BagWriter, bag_series, read_bag, read_raw, typestore
from airspring_integrator.processes import NodeProcess, executable, wait_for
from airspring_integrator.recorder_node import message_class
import airspring_ros
from airspring_core import topology
from rostest import ros_node, spin_until

STORAGES = ['sqlite3', 'mcap']
PARAMETERS = json.dumps({'dt': 0.01, 'mass': 1200.0, 'software_version': '0.1.0'})


def sample(type_name: str, i: int):
    """Message number `i` of a type, with distinct field values."""
    cls = message_class(type_name)
    if cls is String:
        return String(data=PARAMETERS)
    msg = cls(step=i)
    msg.header.stamp.sec = 1000 + i
    msg.header.frame_id = f'f{i}'
    for field, value in (('time', 0.01 * i), ('stroke', 1e-4 * i), ('force', 10.0 * i),
                         ('pressure_gauge', 2e5 + i), ('state', i % 6), ('reason', f'r{i}'),
                         ('limit', 'max_stroke'), ('value', 0.1 * i), ('settled', i % 2 == 0)):
        if hasattr(msg, field):
            setattr(msg, field, value)
    return msg


def fields(msg) -> dict:
    """Comparable field values of an rclpy or a rosbags message (nested messages as dicts)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        names = list(msg.get_fields_and_field_types())
    elif dataclasses.is_dataclass(msg):
        names = [f.name for f in dataclasses.fields(msg)
                 if f.name != '__msgtype__' and not f.name.isupper()]  # no constants
    elif hasattr(msg, 'tolist'):
        return msg.tolist()  # a fixed-size array (e.g. a command's tag)
    else:
        return msg
    return {name: fields(getattr(msg, name)) for name in names}


def db_count(bag) -> int:
    """Messages committed to an sqlite3 bag so far (readable while the recorder writes)."""
    db = bag / f'{bag.name}.db3'
    if not db.exists():
        return 0
    conn = sqlite3.connect(f'file:{db}?mode=ro', uri=True, timeout=1.0)
    try:
        return conn.execute('SELECT count(*) FROM messages').fetchone()[0]
    except sqlite3.DatabaseError:
        return 0
    finally:
        conn.close()


# --- BagWriter / read_bag, no DDS --------------------------------------------------------------

@pytest.mark.parametrize('storage', STORAGES)
def test_messages_stay_the_same_between_write_and_read(tmp_path, storage):
    bag = tmp_path / 'bag'
    written = {}
    with BagWriter(bag, storage, custom_data={'test_parameters': PARAMETERS}) as writer:
        stamp = 10**18
        for i in range(5):
            for name, type_name, qos in topology.RECORDED_TOPICS:
                raw = serialize_message(sample(type_name, i))
                stamp += 1000
                writer.write('/' + name, type_name, airspring_ros.qos(qos), stamp, raw)
                written.setdefault('/' + name, []).append((stamp, raw))
        writer.set_custom_data('software_version', '0.1.0')
    record = read_bag(bag)
    assert record.complete and record.storage == storage
    assert record.custom_data == {'test_parameters': PARAMETERS, 'software_version': '0.1.0'}
    assert record.parameters == json.loads(PARAMETERS)
    store = typestore()
    for name, type_name, _ in topology.RECORDED_TOPICS:
        got = record.topics['/' + name]
        assert record.types['/' + name] == type_name
        assert [t for t, _ in got] == [t for t, _ in written['/' + name]]
        cls = message_class(type_name)
        for (_, msg), (_, raw) in zip(got, written['/' + name]):
            assert fields(msg) == fields(deserialize_message(raw, cls))
            # rosbags' CDR is rclpy's CDR (bytes may differ in alignment padding only: Fast CDR
            # leaves padding uninitialized).
            again = bytes(store.serialize_cdr(msg, type_name))
            assert fields(deserialize_message(again, cls)) == fields(msg)
            assert len(again) == len(raw)
    # The stored bytes are the bytes written, unchanged.
    assert [(topic, t, raw) for topic, _, t, raw in read_raw(bag)] == sorted(
        ((topic, t, raw) for topic, items in written.items() for t, raw in items),
        key=lambda x: x[1])
    # What `ros2 bag info` reads: version 9, custom data, per-topic counts; definitions embedded.
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == storage
    assert meta['message_count'] == 5 * len(topology.RECORDED_TOPICS)
    assert meta['custom_data']['software_version'] == '0.1.0'
    with Reader(bag) as reader:
        assert all(c.msgdef.data and c.digest.startswith('RIHS01_') for c in reader.connections)
    suffix = {'sqlite3': 'db3', 'mcap': 'mcap'}[storage]
    assert sorted(p.name for p in bag.iterdir()) == [f'bag.{suffix}', 'metadata.yaml']


def test_existing_path_is_refused(tmp_path):
    with pytest.raises(FileExistsError, match='exists already'):
        BagWriter(tmp_path)
    with pytest.raises(ValueError, match='storage'):
        BagWriter(tmp_path / 'new', 'rosbag')


def _one_command(writer: BagWriter, i: int) -> None:
    name, type_name, spec = next(t for t in topology.RECORDED_TOPICS
                                 if t[0] == topology.DISPLACEMENT_COMMAND)
    writer.write('/' + name, type_name, airspring_ros.qos(spec), 1_000_000 + i,
                 serialize_message(sample(type_name, i)))
    writer.commit()


def test_a_close_that_a_reader_made_fail_can_be_tried_again_and_writes_one_metadata_row(
        tmp_path):
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    _one_command(writer, 1)
    reader = sqlite3.connect(f'file:{bag / "bag.db3"}?mode=ro', uri=True, isolation_level=None)
    reader.execute('BEGIN')
    assert reader.execute('SELECT count(*) FROM messages').fetchone() == (1,)
    with pytest.raises(sqlite3.OperationalError, match='locked'):
        writer.close()  # (the database cannot leave WAL mode while the reader holds it)
    reader.execute('COMMIT')
    reader.close()
    writer.close()
    with sqlite3.connect(bag / 'bag.db3') as db:
        assert db.execute('SELECT count(*) FROM metadata').fetchone() == (1,)
    assert sorted(p.name for p in bag.iterdir()) == ['bag.db3', 'metadata.yaml']
    info = read_bag(bag)
    assert info.complete and sum(len(m) for m in info.topics.values()) == 1


def test_the_wal_is_synced_on_a_thread_of_its_own_while_the_bag_is_open(tmp_path):
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    flusher = writer._writer.storage.flusher
    wal = bag / 'bag.db3-wal'
    # the flusher's own descriptor is of the WAL file itself (sqlite has another)
    assert os.fstat(flusher._fd).st_ino == os.stat(wal).st_ino
    deadline = time.monotonic() + 10.0
    i = 0
    while flusher.syncs < 3 and time.monotonic() < deadline:
        i += 1
        _one_command(writer, i)
        time.sleep(0.005)
    assert flusher.syncs >= 3  # (every 20 ms)
    thread = flusher._thread
    assert thread.is_alive() and thread in threading.enumerate()
    writer.close()
    assert not thread.is_alive() and not flusher.running
    assert sum(len(m) for m in read_bag(bag).topics.values()) == i


def test_a_writer_whose_custom_data_is_refused_stops_its_wal_flusher(tmp_path):
    before = set(threading.enumerate())
    with pytest.raises(ValueError, match=r"custom_data must map str to str, got 'k': 1"):
        BagWriter(tmp_path / 'bag', custom_data={'k': 1})
    assert set(threading.enumerate()) == before

KILLED_WRITER = r'''
import os, signal, sys
from rclpy.serialization import serialize_message
from airspring_msgs.msg import DisplacementCommand
from airspring_integrator.bag import BagWriter
import airspring_ros
from airspring_core import topology
STEP_QOS = airspring_ros.qos(topology.STEP_QOS)
writer = BagWriter(sys.argv[1], sys.argv[2], custom_data={'test_parameters': '{"dt": 0.01}'})
for i in range(int(sys.argv[3])):
    writer.write('/displacement_command', 'airspring_msgs/msg/DisplacementCommand', STEP_QOS,
                 10**18 + i, serialize_message(DisplacementCommand(step=i, stroke=1e-4 * i)))
    if i % 5 == 4:  # a "step" of five messages, committed as the recorder commits a step
        writer.commit()
os.kill(os.getpid(), signal.SIGKILL)
'''


def test_sigkilled_sqlite3_writer_leaves_every_committed_message(tmp_path):
    # 503 messages, committed in steps of five: the 500 committed ones survive the kill, the
    # three of the step in flight do not.
    bag = tmp_path / 'bag'
    proc = subprocess.run([sys.executable, '-c', KILLED_WRITER, str(bag), 'sqlite3', '503'],
                          timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    record = read_bag(bag)  # reindexes
    assert (bag / 'metadata.yaml').exists() and not (bag / 'bag.db3-wal').exists()
    assert not record.complete
    assert [m.step for _, m in record.topics['/displacement_command']] == list(range(500))
    assert record.parameters == {'dt': 0.01}
    assert not read_bag(bag).complete  # still marked incomplete after reindex


def test_sigkilled_mcap_writer_is_reported_unrecoverable(tmp_path):
    bag = tmp_path / 'bag'
    subprocess.run([sys.executable, '-c', KILLED_WRITER, str(bag), 'mcap', '50'], timeout=60)
    with pytest.raises(ValueError, match='cannot be recovered'):
        read_bag(bag)


def test_bad_bags_give_one_line_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match='no bag'):
        read_bag(tmp_path / 'missing')
    (tmp_path / 'empty').mkdir()
    (tmp_path / 'file').write_text('x')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk.db3').write_bytes(b'this is not sqlite' * 100)
    good = tmp_path / 'good'
    with BagWriter(good) as writer:
        writer.write('/status', 'airspring_msgs/msg/TestStatus', airspring_ros.qos(topology.LATCHED_QOS), 1,
                     serialize_message(Status(step=1)))
    (good / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: [')
    truncated = tmp_path / 'truncated'
    with BagWriter(truncated) as writer:
        writer.write('/status', 'airspring_msgs/msg/TestStatus', airspring_ros.qos(topology.LATCHED_QOS), 1,
                     serialize_message(Status(step=1)))
    (truncated / 'metadata.yaml').unlink()
    (truncated / 'truncated.db3').write_bytes((truncated / 'truncated.db3').read_bytes()[:100])
    for path in ('empty', 'file', 'junk', 'good', 'truncated'):
        with pytest.raises(ValueError) as info:
            read_bag(tmp_path / path)
        assert '\n' not in str(info.value) and str(tmp_path / path) in str(info.value), path


def test_a_message_that_is_not_its_type_is_named_in_one_line(tmp_path):
    """A bag whose one message's bytes were cut (a disk error, a bad copy): the error names
    the bag, the topic, the time and the type, in one line (it was rosbags' traceback)."""
    bag = tmp_path / 'bag'
    with BagWriter(bag) as writer:
        for i in range(3):
            writer.write('/reaction', topology.REACTION_TYPE,
                         airspring_ros.qos(topology.STEP_QOS), 100 + i,
                         serialize_message(sample(topology.REACTION_TYPE, i)))
    with sqlite3.connect(bag / 'bag.db3') as db:
        db.execute('UPDATE messages SET data = substr(data, 1, 6) WHERE timestamp = 101')
    with pytest.raises(ValueError) as info:
        read_bag(bag)
    assert str(info.value).startswith(
        f'cannot read bag {bag}: its message on /reaction at 101 ns is not a valid '
        f'{topology.REACTION_TYPE}: Could not deserialize'), str(info.value)
    assert '\n' not in str(info.value)
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'report',
                          str(bag)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert (out.returncode, out.stdout, out.stderr.count('\n')) == (2, '', 1), out.stderr
    assert out.stderr.startswith(f'airspring: error: cannot read bag {bag}: its message on '
                                 '/reaction at 101 ns'), out.stderr


@pytest.mark.parametrize('case', ['paper-step-10kN', 'full-car-bump'])
def test_the_report_of_a_test_that_aborted_before_its_steps_names_the_bag_and_exits_1(
        tmp_path, case):
    """A test that aborted before its first step (a node failed at start) leaves a bag with
    its status and no committed step: the report is one line naming the bag and how the test
    ended, exit 1 as for any test that did not finish (it was exit 2, naming neither), for the
    SDOF and for a vehicle (whose corners' commands of step 0 are in, not their reactions)."""
    from airspring_integrator import config

    params = config.test_parameters(case)
    bag = tmp_path / 'bag'
    with BagWriter(bag, custom_data={'test_parameters': json.dumps(params)}) as writer:
        if case != 'paper-step-10kN':
            for corner in ('fl', 'fr', 'rl', 'rr'):
                writer.write(f'/{corner}/displacement_command', topology.DISPLACEMENT_COMMAND_TYPE,
                             airspring_ros.qos(topology.STEP_QOS), 1,
                             serialize_message(DisplacementCommand(step=0)))
        writer.write('/status', 'airspring_msgs/msg/TestStatus',
                     airspring_ros.qos(topology.STATUS_QOS), 2,
                     serialize_message(Status(state=Status.STATE_ABORTED, step=0,
                                              reason='rig: autostart: configure failed')))
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'report',
                          str(bag)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert (out.returncode, out.stdout, out.stderr) == (
        1, '', f'airspring: bag {bag}: it holds 0 committed steps starting at step -, where '
        'step 0 and at least two more are needed (the test ended ABORTED)\n')
    # compare names the bag too
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'compare',
                          str(bag)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    if case == 'paper-step-10kN':
        assert (out.returncode, out.stderr) == (
            2, f'airspring: error: bag {bag}: it holds 0 committed steps starting at step -, '
            'where step 0 and at least two more are needed\n')


def test_bag_series_joins_committed_steps(tmp_path):
    bag = tmp_path / 'bag'
    t = iter(range(10**18, 10**18 + 1000))
    with BagWriter(bag) as writer:
        def put(name, msg):
            type_name = next(ty for n, ty, _ in topology.RECORDED_TOPICS if n == name)
            writer.write('/' + name, type_name, airspring_ros.qos(topology.STEP_QOS), next(t), serialize_message(msg))
        put('test_parameters', String(data=PARAMETERS))
        for n in range(5):
            put('displacement_command', DisplacementCommand(step=n, time=0.1 * n, stroke=n * 1e-3))
            put('pressure_setpoint', PressureSetpoint(step=n, pressure_gauge=2e5 + n))
            put('pressure', PressureMeasurement(step=n, pressure_gauge=2e5 + n + 0.5))
            put('reaction', ReactionMeasurement(step=n, stroke=n * 1e-3 + 1e-6, force=100.0 * n))
            if n == 2:  # a duplicate: the first one counts
                put('reaction', ReactionMeasurement(step=n, stroke=9.0, force=9.0))
            put('status', Status(state=Status.STATE_RUNNING, step=n))
        put('status', Status(state=Status.STATE_PAUSED, step=4))
        # Step 5 was commanded and measured but the integrator never committed it.
        put('displacement_command', DisplacementCommand(step=5, time=0.5, stroke=5e-3))
        put('reaction', ReactionMeasurement(step=5, stroke=5e-3, force=500.0))
    series = bag_series(bag)
    assert series.complete and len(series) == 5
    assert series.step.tolist() == [0, 1, 2, 3, 4]
    assert series.t.tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert series.stroke_command.tolist() == pytest.approx([0, 1e-3, 2e-3, 3e-3, 4e-3])
    assert series.force.tolist() == pytest.approx([0, 100, 200, 300, 400])
    assert series.stroke[2] == pytest.approx(2e-3 + 1e-6)
    assert series.pressure.tolist() == pytest.approx([2e5 + n + 0.5 for n in range(5)])
    assert series.pressure_setpoint[4] == 2e5 + 4
    assert series.state.tolist() == [1, 1, 1, 1, Status.STATE_PAUSED]
    assert series.parameters == json.loads(PARAMETERS)


# --- recorder and replay executables over DDS --------------------------------------------------

def publishers(node):
    return {name: node.create_publisher(message_class(type_name), name, airspring_ros.qos(qos))
            for name, type_name, qos in topology.RECORDED_TOPICS}


def settle(executor) -> None:
    """Let the recorder's side of discovery finish too.

    The publisher sees the subscription before the subscription has matched the publisher;
    a volatile reader drops what it receives before then (measured: the first 1-3 messages of
    each topic were lost without this).
    """
    spin_until(executor, lambda: False, 1.0)


@pytest.fixture
def recorder(tmp_path):
    bag = tmp_path / 'bag'
    with open(tmp_path / 'recorder.log', 'w') as log:
        proc = NodeProcess('airspring_integrator', 'recorder', ros_args=['-p', f'bag:={bag}'],
                           log=log)
        try:
            yield proc, bag
        finally:
            proc.stop()


def test_recorder_records_every_topic_in_order(recorder):
    proc, bag = recorder
    n = 20
    with ros_node('bag_probe') as (node, executor):
        pubs = publishers(node)
        assert spin_until(executor, lambda: all(p.get_subscription_count() for p in
                                                pubs.values()), 20.0)
        settle(executor)
        pubs[topology.TEST_PARAMETERS].publish(String(data=PARAMETERS))
        per_round = len(topology.RECORDED_TOPICS) - 1
        for i in range(n):
            for name, type_name, _ in topology.RECORDED_TOPICS:
                if name != topology.TEST_PARAMETERS:
                    pubs[name].publish(sample(type_name, i))
            time.sleep(0.005)
            if i % 5 == 4:  # at most 5 rounds in flight: under the keep-last 10 of the latched
                # topics, so a recorder slowed by a loaded machine is not outrun by the probe
                assert wait_for(lambda: db_count(bag) >= 1 + (i + 1) * per_round, 20.0), \
                    (i, db_count(bag))
        expected = 1 + n * per_round
        assert wait_for(lambda: db_count(bag) >= expected, 20.0), db_count(bag)
    assert proc.stop() == 0 and not proc.killed
    record = read_bag(bag)
    assert record.complete
    assert record.custom_data == {'test_parameters': PARAMETERS, 'software_version': '0.1.0'}
    for name, type_name, _ in topology.RECORDED_TOPICS:
        got = record.topics['/' + name]
        assert record.types['/' + name] == type_name
        if name == topology.TEST_PARAMETERS:
            assert [m.data for _, m in got] == [PARAMETERS]
            continue
        assert [m.step for _, m in got] == list(range(n)), name
        stamps = [t for t, _ in got]
        assert stamps == sorted(stamps)
        assert fields(got[7][1]) == fields(sample(type_name, 7))


def test_sigkilled_recorder_leaves_every_committed_step(recorder):
    # The recorder commits once per step, when the step's status is in: every step whose status
    # it received is in the bag after a SIGKILL; the command of the step in flight is not.
    from airspring_msgs.msg import TestStatus
    from std_msgs.msg import Int64

    proc, bag = recorder
    n = 50
    committed = []
    with ros_node('bag_probe') as (node, executor):
        pub = node.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                    airspring_ros.qos(topology.STEP_QOS))
        status = node.create_publisher(TestStatus, topology.STATUS, airspring_ros.qos(topology.STATUS_QOS))
        node.create_subscription(Int64, topology.RECORDER_COMMITTED,
                                 lambda m: committed.append(m.data), airspring_ros.qos(topology.PARAMETERS_QOS))
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0
                          and status.get_subscription_count() > 0, 20.0)
        settle(executor)
        for i in range(n):
            pub.publish(sample('airspring_msgs/msg/DisplacementCommand', i))
            status.publish(TestStatus(state=TestStatus.STATE_RUNNING, step=i))
            time.sleep(0.002)
        pub.publish(sample('airspring_msgs/msg/DisplacementCommand', n))  # in flight
        assert spin_until(executor, lambda: committed and committed[-1] == n - 1, 20.0)
        time.sleep(0.2)
        proc.kill()
    # announced in order (keep-last-1: a slow reader sees only the latest)
    assert committed[-1] == n - 1 and committed == sorted(set(committed))
    assert not (bag / 'metadata.yaml').exists()
    record = read_bag(bag)
    assert not record.complete
    assert [m.step for _, m in record.topics['/status']] == list(range(n))
    steps = [m.step for _, m in record.topics['/displacement_command']]
    assert steps == list(range(n))


def test_recorder_refuses_an_existing_bag(tmp_path):
    proc = NodeProcess('airspring_integrator', 'recorder', ros_args=['-p', f'bag:={tmp_path}'])
    try:
        assert proc.wait(30) == topology.EXIT_BAD_PARAMETER
    finally:
        proc.stop()


@pytest.fixture
def timed_bag(tmp_path):
    """11 displacement commands and 11 limit events, 100 ms apart (1.0 s in all)."""
    bag = tmp_path / 'timed'
    with BagWriter(bag) as writer:
        for i in range(11):
            t = 10**18 + i * 100_000_000
            writer.write('/displacement_command', 'airspring_msgs/msg/DisplacementCommand',
                         airspring_ros.qos(topology.STEP_QOS), t, serialize_message(DisplacementCommand(step=i)))
            writer.write('/limit_event', 'airspring_msgs/msg/LimitEvent', airspring_ros.qos(topology.LATCHED_QOS),
                         t + 1, serialize_message(LimitEvent(step=i)))
    return bag


@pytest.mark.parametrize('rate', [1.0, 4.0])
def test_replay_republishes_with_scaled_timing(timed_bag, rate):
    with ros_node('replay_probe') as (node, executor):
        got = []
        events = []
        node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                 lambda m: got.append((time.monotonic(), m.step)), airspring_ros.qos(topology.STEP_QOS))
        node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append, airspring_ros.qos(topology.LATCHED_QOS))
        proc = subprocess.Popen([str(executable('airspring_integrator', 'replay')),
                                 str(timed_bag), '--rate', str(rate),
                                 '--topics', 'displacement_command',
                                 '--wait-for-subscribers', '1'],
                                stdin=subprocess.DEVNULL, start_new_session=True)
        try:
            assert spin_until(executor, lambda: len(got) >= 11, 30.0), len(got)
            assert proc.wait(30) == 0
            spin_until(executor, lambda: False, 0.3)  # nothing more may arrive
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    assert [s for _, s in got] == list(range(11))
    assert events == []  # --topics filtered limit_event out
    span = got[-1][0] - got[0][0]
    assert 0.6 / rate <= span <= 1.6 / rate + 0.1, span


def test_a_replay_stopped_by_ctrl_c_exits_130(timed_bag):
    """Ctrl-C during a replay ends it with 130, as every command's Ctrl-C (it was 1)."""
    with ros_node('replay_probe') as (node, executor):
        got = []
        node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                 lambda m: got.append(m.step),
                                 airspring_ros.qos(topology.STEP_QOS))
        proc = subprocess.Popen([str(executable('airspring_integrator', 'replay')),
                                 str(timed_bag), '--rate', '0.02', '--topics',
                                 'displacement_command', '--wait-for-subscribers', '1'],
                                stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
        try:
            assert spin_until(executor, lambda: got, 30.0)
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    assert proc.returncode == 130 and 'Traceback' not in err, err
    assert len(got) < 11  # (the whole bag takes 25 s at that rate)


def test_replay_rejects_bad_input(tmp_path, timed_bag):
    replay = str(executable('airspring_integrator', 'replay'))
    for argv in ([str(tmp_path / 'missing')], [str(timed_bag), '--rate', '0'],
                 [str(timed_bag), '--topics', 'nope']):
        proc = subprocess.run([replay, *argv], capture_output=True, text=True, timeout=30)
        assert proc.returncode == 2, argv
        assert proc.stderr.startswith('replay: error: ') and proc.stderr.count('\n') == 1, proc.stderr


def test_a_bag_s_own_definitions_suffice_and_partial_ones_fall_back_to_the_stock_types(
        tmp_path):
    """An airspring bag embeds every type it holds with its dependencies: it is read with those
    alone (no stock Jazzy store). A bag whose definition leaves a type out (here std_msgs/Header,
    the command's header) is read with the stock and installed types, to the same message."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    from airspring_integrator.bag import reader as bag_reader
    from airspring_integrator.bag.msgtypes import to_qos, unresolved

    type_name = 'airspring_msgs/msg/DisplacementCommand'
    data = serialize_message(DisplacementCommand(step=7, stroke=0.0125))
    whole = tmp_path / 'whole'
    writer = BagWriter(whole)
    writer.write('/displacement_command', type_name, airspring_ros.qos(topology.STEP_QOS),
                 10**18, data)
    writer.close()
    with Reader(whole) as reader:
        store = bag_reader._reader_store(reader)
        assert 'geometry_msgs/msg/Point' not in store.fielddefs  # not the stock store
        assert unresolved(store, [type_name]) == set()
        full = reader.connections[0].msgdef.data
    top = full.split('=' * 80)[0].strip()  # the command's own fields, not its dependencies
    assert 'std_msgs/Header header' in top and 'MSG: std_msgs/Header' in full
    assert unresolved(get_typestore(Stores.EMPTY), [type_name]) == {type_name}
    partial = tmp_path / 'partial'
    with Writer(partial, version=9) as w:
        conn = w.add_connection('/displacement_command', type_name, msgdef=top,
                                rihs01='RIHS01_' + '0' * 64,
                                offered_qos_profiles=[to_qos(airspring_ros.qos(
                                    topology.STEP_QOS))])
        w.write(conn, 10**18, data)
    with Reader(partial) as reader:
        store = bag_reader._reader_store(reader)
        assert 'geometry_msgs/msg/Point' in store.fielddefs  # the stock store
    for bag in (whole, partial):
        (_, msg), = read_bag(bag).topics['/displacement_command']
        assert (msg.step, msg.stroke) == (7, 0.0125), bag


def test_the_writer_s_types_are_the_stock_store_s_without_it(tmp_path):
    """The writer's store holds airspring_msgs and what a test's bag holds besides, read from
    the installed .msg files into an empty store: each recorded type's definition and hash are
    those rosbags' stock Jazzy store gives. A type outside them (std_msgs/Int64) is still
    written, from the stock store."""
    from airspring_integrator.bag.msgtypes import OTHER_RECORDED_TYPES, unresolved

    lean, full = typestore(), typestore(full=True)
    assert 'geometry_msgs/msg/Point' not in lean.fielddefs
    assert 'geometry_msgs/msg/Point' in full.fielddefs
    recorded = sorted({t for _, t, _ in topology.RECORDED_TOPICS})
    assert OTHER_RECORDED_TYPES == ('std_msgs/msg/String',)
    assert unresolved(lean, recorded) == set()
    for name in recorded:
        assert lean.generate_msgdef(name, ros_version=2) == \
            full.generate_msgdef(name, ros_version=2), name
        assert lean.hash_rihs01(name) == full.hash_rihs01(name), name
    from std_msgs.msg import Int64
    writer = BagWriter(tmp_path / 'bag')
    writer.write('/count', 'std_msgs/msg/Int64', airspring_ros.qos(topology.STEP_QOS), 10**18,
                 serialize_message(Int64(data=42)))
    writer.close()
    (_, msg), = read_bag(tmp_path / 'bag').topics['/count']
    assert msg.data == 42


def test_a_run_whose_bag_gives_no_report_names_its_final_state_as_the_report_does(tmp_path):
    """`airspring run`'s summary of a bag too short for a report (run._partial_summary) says
    how the test ended in the report's words (report.final_state): a last status RUNNING with
    none after is "INTERRUPTED (last status RUNNING)" in both (the summary said "RUNNING")."""
    from airspring_integrator import config
    from airspring_integrator.report import TooFewSteps
    from airspring_integrator.run import _partial_summary

    bag = tmp_path / 'bag'
    params = config.test_parameters('paper-step-10kN')
    with BagWriter(bag, custom_data={'test_parameters': json.dumps(params)}) as writer:
        for step in (0, 1):
            writer.write('/status', 'airspring_msgs/msg/TestStatus',
                         airspring_ros.qos(topology.STATUS_QOS), step + 1,
                         serialize_message(Status(state=Status.STATE_RUNNING, step=step)))
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), 'report',
                          str(bag)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 1 and out.stderr.endswith(
        '(the test ended INTERRUPTED (last status RUNNING))\n'), out.stderr
    summary = _partial_summary(bag, TooFewSteps('too few'))
    assert summary['final_state'] == 'INTERRUPTED (last status RUNNING)'
    assert _partial_summary(tmp_path / 'none', TooFewSteps('no bag'))['final_state'] == 'UNKNOWN'
