"""The recorder commits a step's messages once, with the step's status: the specimen's pressure
topics included (they were committed one by one as they came)."""

import contextlib
import re
import sqlite3

from airspring_msgs.msg import (PressureMeasurement, PressureSetpoint, ReactionMeasurement,
                                TestStatus)
from std_msgs.msg import Int64

from airspring_core import topology
from airspring_integrator.processes import NodeProcess
from airspring_ros import qos
from rostest import ros_node, spin_until

STEP_TOPICS = (
    (topology.SPECIMEN_PRESSURE, PressureMeasurement(step=3, pressure_gauge=2.0e5)),
    (topology.SPECIMEN_PRESSURE_SETPOINT, PressureSetpoint(step=3, pressure_gauge=2.0e5)),
    (topology.REACTION, ReactionMeasurement(step=3, stroke=0.01, force=100.0)),
)


def committed(bag) -> dict:
    """Messages per topic that another reader of the bag can see (committed ones only)."""
    dbs = sorted(bag.glob('*.db3'))
    if not dbs:
        return {}
    with sqlite3.connect(f'file:{dbs[0]}?mode=ro', uri=True) as db:
        return dict(db.execute('SELECT topics.name, count(*) FROM messages JOIN topics ON '
                               'topics.id = messages.topic_id GROUP BY topics.name'))


@contextlib.contextmanager
def recorder(tmp_path):
    """A recorder process writing tmp_path/bag (yielded), stopped at the end."""
    bag = tmp_path / 'bag'
    with open(tmp_path / 'recorder.log', 'w') as log:
        proc = NodeProcess('airspring_integrator', 'recorder', ros_args=['-p', f'bag:={bag}'],
                           log=log)
        try:
            yield bag
        finally:
            proc.stop()


def test_the_specimen_pressure_topics_wait_for_the_status_of_their_step(tmp_path):
    with recorder(tmp_path) as bag:
        with ros_node('step_source') as (node, executor):
            pubs = {name: node.create_publisher(type(msg), name, qos(topology.STEP_QOS))
                    for name, msg in STEP_TOPICS}
            status = node.create_publisher(TestStatus, topology.STATUS,
                                           qos(topology.STATUS_QOS))
            acks = []
            node.create_subscription(Int64, topology.RECORDER_COMMITTED,
                                     lambda m: acks.append(m.data),
                                     qos(topology.PARAMETERS_QOS))
            assert spin_until(executor, lambda: all(p.get_subscription_count() == 1
                                                    for p in (*pubs.values(), status)), 60.0)
            # Step 2 whole: every topic is known to the bag from now on (a topic's first
            # message adds its connection, which commits).
            for name, msg in STEP_TOPICS:
                pubs[name].publish(msg)
            status.publish(TestStatus(state=TestStatus.STATE_RUNNING, step=2))
            assert spin_until(executor, lambda: 2 in acks, 30.0)
            # Once more, a round trip later: a step-2 message from another publisher that
            # reached the recorder after the first status is committed by this one.
            status.publish(TestStatus(state=TestStatus.STATE_RUNNING, step=2))
            assert spin_until(executor, lambda: acks.count(2) == 2, 30.0)
            before = committed(bag)
            assert before == {'/' + name: 1 for name in dict(STEP_TOPICS)} | {'/status': 2}
            for name, msg in STEP_TOPICS:
                msg.step = 3
                pubs[name].publish(msg)
            # Step 3 written, not committed: no other reader sees it (before the fix the two
            # specimen topics showed up here at once).
            seen = {}
            spin_until(executor, lambda: seen.update(
                {k: n for k, n in committed(bag).items() if n != before.get(k)}) or seen, 3.0)
            assert not seen
            status.publish(TestStatus(state=TestStatus.STATE_RUNNING, step=3))
            assert spin_until(executor, lambda: 3 in acks, 30.0)
            after = committed(bag)
    assert after == {'/' + name: 2 for name in dict(STEP_TOPICS)} | {'/status': 3}


def test_the_recorder_announces_each_final_status_it_has_committed_by_its_stamp(tmp_path):
    """recorder/final carries the header stamp [ns] of each DONE or ABORTED status once it is
    committed to the bag, whoever published it (here an abort with no stamp, as `airspring
    run` sends it, then a DONE): the integrator ends once the stamp of its own last final
    status comes back. A RUNNING status is not announced."""
    with recorder(tmp_path) as bag:
        with ros_node('status_source') as (node, executor):
            status = node.create_publisher(TestStatus, topology.STATUS,
                                           qos(topology.STATUS_QOS))
            finals, acks = [], []
            node.create_subscription(Int64, topology.RECORDER_FINAL,
                                     lambda m: finals.append(m.data),
                                     qos(topology.LATCHED_QOS))
            node.create_subscription(Int64, topology.RECORDER_COMMITTED,
                                     lambda m: acks.append(m.data),
                                     qos(topology.PARAMETERS_QOS))
            assert spin_until(executor, lambda: status.get_subscription_count() == 1, 60.0)
            status.publish(TestStatus(state=TestStatus.STATE_RUNNING, step=7))
            assert spin_until(executor, lambda: 7 in acks, 30.0)
            assert finals == []  # a RUNNING status is not final
            status.publish(TestStatus(state=TestStatus.STATE_ABORTED, reason='from elsewhere'))
            assert spin_until(executor, lambda: finals == [0], 30.0)
            assert committed(bag) == {'/status': 2}  # announced once committed
            done = TestStatus(state=TestStatus.STATE_DONE, step=8)
            done.header.stamp.sec, done.header.stamp.nanosec = 1_797_000_000, 123_456_789
            status.publish(done)
            assert spin_until(executor, lambda: finals == [0, 1_797_000_000_123_456_789], 30.0)
            assert committed(bag) == {'/status': 3}


def test_a_recorder_that_joins_late_records_every_latched_limit_event_of_every_writer(tmp_path):
    """Two nodes' limit events, 8 each, published before the recorder starts: each writer keeps
    its last 10 (topology.LATCHED_QOS) and sends them all to a late reader, which keeps them all
    (topology.reader_qos). A recorder that kept 10 of its own recorded only the newest 10 of the
    16, so the bag lost why a test had stopped. The bag keeps the writers' QoS."""
    from airspring_msgs.msg import LimitEvent
    from rclpy.serialization import deserialize_message
    with ros_node('limit_sources') as (node, executor):
        pubs = [node.create_publisher(LimitEvent, topology.LIMIT_EVENT,
                                      qos(topology.LATCHED_QOS)) for _ in range(2)]
        for n in range(8):
            for w, pub in enumerate(pubs):
                pub.publish(LimitEvent(node=f'writer{w}', step=n, limit='max_stroke',
                                       action=LimitEvent.ACTION_REPORT, reason=f'{w}/{n}'))
        with recorder(tmp_path) as bag:
            spin_until(executor, lambda: committed(bag).get('/limit_event', 0) >= 16, 60.0)
            spin_until(executor, lambda: False, 1.0)  # (none more comes)
            late = committed(bag)
            # A burst to the recorder while it runs: 10 from each writer (each writer's whole
            # history) before it has taken the first (it commits each limit event at once).
            for n in range(8, 18):
                for w, pub in enumerate(pubs):
                    pub.publish(LimitEvent(node=f'writer{w}', step=n, limit='max_stroke',
                                           action=LimitEvent.ACTION_REPORT, reason=f'{w}/{n}'))
            spin_until(executor, lambda: committed(bag).get('/limit_event', 0) >= 36, 30.0)
            spin_until(executor, lambda: False, 1.0)
            counts = committed(bag)
    assert late == {'/limit_event': 16}
    assert counts == {'/limit_event': 36}
    db = sqlite3.connect(f'file:{next(bag.glob("*.db3"))}?mode=ro', uri=True)
    try:
        events = [deserialize_message(data, LimitEvent) for data, in db.execute(
            'SELECT data FROM messages')]
        offered = db.execute("SELECT offered_qos_profiles FROM topics WHERE name = "
                             "'/limit_event'").fetchone()[0]
    finally:
        db.close()
    assert sorted(e.reason for e in events) == sorted(f'{w}/{n}' for w in range(2)
                                                      for n in range(18))
    assert re.search(r'depth: 10\n', offered) and 'history: keep_last\n' in offered  # the writers'
