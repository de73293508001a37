"""airspring_ros.LocalDelivery with a recorder in the process (the recorded composed process):
a publication that no other process reads is recorded in-process and never written to DDS;
once another participant reads the topic, it goes to DDS, and the recorder drops the copy DDS
brings back. Real rclpy nodes, a real Recorder writing a real bag; the outside reader is a
second rclpy context (a participant of its own, as another process would be)."""

import time

import rclpy
from airspring_msgs.msg import DisplacementCommand
from std_msgs.msg import Int64
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

import airspring_ros
from airspring_core import topology
from airspring_integrator.bag import read_bag
from airspring_integrator.recorder_node import Recorder
from rostest import ros_node, spin_until

QOS = airspring_ros.qos(topology.STEP_QOS)


def test_local_publications_are_recorded_once_and_reach_dds_only_for_an_outside_reader(tmp_path):
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '-p', f'bag:={tmp_path / "bag"}'])
    try:
        recorder = Recorder(context=context)
        integrator = Node('integrator', context=context)
        rig = Node('rig', context=context)
        pub = integrator.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND, QOS)
        held = []
        rig.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                lambda m: held.append(int(m.step)), QOS)
        local = airspring_ros.LocalDelivery([recorder, integrator, rig],
                                            (topology.DISPLACEMENT_COMMAND,),
                                            recorders=[recorder])
        executor = EventsExecutor(context=context)
        for n in (recorder, integrator, rig):
            executor.add_node(n)

        def spin(seconds):
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
                local.drain()

        def send(steps):
            for n in steps:
                msg = DisplacementCommand(step=n, stroke=n * 1e-3)
                msg.header.stamp.sec, msg.header.stamp.nanosec = 1, n  # a stamp per message
                pub.publish(msg)
                local.drain()

        spin(0.5)
        send(range(20))  # nobody outside reads the commands
        assert (local.dds_writes, local.local_records) == (0, 20)
        with ros_node('outside') as (node, outside):
            heard = []
            node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                     lambda m: heard.append(int(m.step)), QOS)
            deadline = time.monotonic() + 20
            while pub.get_subscription_count() < 3 and time.monotonic() < deadline:
                spin(0.05)  # recorder + rig (in-process) + the outside reader
                outside.spin_once(timeout_sec=0.0)
            send(range(20, 40))
            assert (local.dds_writes, local.local_records) == (20, 20)
            assert spin_until(outside, lambda: len(heard) == 20, 20.0)
            spin(0.5)  # the recorder takes DDS's copies back, and drops them
        assert heard == list(range(20, 40))
        assert held == list(range(40))  # the in-process rig got every command, in order
        recorder.destroy_node()
        steps = [int(m.step) for _, m in read_bag(tmp_path / 'bag').topic('/displacement_command')]
        assert steps == list(range(40))  # each command once, in publication order
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_a_drain_that_never_empties_returns_within_its_budget_in_publication_order():
    # A lockstep pair that answers every message at once never leaves the queue empty: a drain
    # still returns after BUDGET s (then the executor's timers, services and DDS get their
    # turn), and the next drain goes on where it stopped, in publication order.
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        a, b = Node('ping', context=context), Node('pong', context=context)
        to_b = a.create_publisher(DisplacementCommand, 'ping', QOS)
        to_a = b.create_publisher(DisplacementCommand, 'pong', QOS)
        seen = []

        def answer(pub):
            def callback(msg):
                seen.append(int(msg.step))
                pub.publish(DisplacementCommand(step=msg.step + 1))
            return callback
        b.create_subscription(DisplacementCommand, 'ping', answer(to_a), QOS)
        a.create_subscription(DisplacementCommand, 'pong', answer(to_b), QOS)
        local = airspring_ros.LocalDelivery([a, b], ('ping', 'pong'))
        to_b.publish(DisplacementCommand(step=0))
        t0 = time.monotonic()
        local.drain()
        took = time.monotonic() - t0
        budget = airspring_ros.LocalDelivery.BUDGET
        assert local.pending and budget <= took < budget + 1.0  # (it returns: not a timing test)
        first = len(seen)
        assert first > 10 and seen == list(range(first))
        local.drain()
        assert len(seen) > first and seen == list(range(len(seen)))
    finally:
        rclpy.try_shutdown(context=context)


def test_namespaced_nodes_get_their_own_namespaces_publications_only():
    # A vehicle in one process: the integrator (root namespace) commands each corner on
    # 'fl/displacement_command', ...; each corner's rig (namespace /fl, ...) reads
    # 'displacement_command'. Matched by resolved name, each rig gets its own corner's only.
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        integrator = Node('integrator', context=context)
        rigs = {c: Node('rig', namespace=c, context=context) for c in ('fl', 'fr')}
        pubs = {c: integrator.create_publisher(DisplacementCommand, f'{c}/displacement_command',
                                               QOS) for c in rigs}
        held = {c: [] for c in rigs}
        for c, rig in rigs.items():
            rig.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                    lambda m, c=c: held[c].append(int(m.step)), QOS)
        local = airspring_ros.LocalDelivery([integrator, *rigs.values()],
                                            ('fl/displacement_command',
                                             'fr/displacement_command'))
        assert sorted(local.callbacks) == ['/fl/displacement_command', '/fr/displacement_command']
        # DDS's copies: none (the rigs' DDS subscriptions to their commands are removed)
        assert not [s for rig in rigs.values() for s in rig.subscriptions
                    if s.topic_name.endswith(topology.DISPLACEMENT_COMMAND)]
        for n in range(10):
            pubs['fl' if n % 2 else 'fr'].publish(DisplacementCommand(step=n))
        local.drain()
        assert held == {'fl': [1, 3, 5, 7, 9], 'fr': [0, 2, 4, 6, 8]}
        assert local.dds_writes == 10  # no recorder here: every one goes to DDS too
        assert [p.get_subscription_count() for p in pubs.values()] == [1, 1]
    finally:
        rclpy.try_shutdown(context=context)


def test_a_quiet_topic_goes_to_dds_only_while_another_process_reads_it():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        recorder, integrator = Node('recorder', context=context), Node('integrator',
                                                                        context=context)
        pub = recorder.create_publisher(Int64, topology.RECORDER_COMMITTED, QOS)
        got = []
        integrator.create_subscription(Int64, topology.RECORDER_COMMITTED,
                                       lambda m: got.append(m.data), QOS)
        local = airspring_ros.LocalDelivery([recorder, integrator],
                                            (topology.RECORDER_COMMITTED,),
                                            quiet=(topology.RECORDER_COMMITTED,))
        for n in range(5):
            pub.publish(Int64(data=n))
        local.drain()
        assert (got, local.dds_writes) == ([0, 1, 2, 3, 4], 0)
        with ros_node('outside') as (node, outside):
            heard = []
            node.create_subscription(Int64, topology.RECORDER_COMMITTED,
                                     lambda m: heard.append(m.data), QOS)
            deadline = time.monotonic() + 20
            while pub.get_subscription_count() < 2 and time.monotonic() < deadline:
                time.sleep(0.05)  # the integrator (in-process) + the outside reader
            for n in range(5, 8):
                pub.publish(Int64(data=n))
            local.drain()
            assert local.dds_writes == 3
            assert spin_until(outside, lambda: len(heard) == 3, 20.0)
        assert heard == [5, 6, 7] and got == list(range(8))
    finally:
        rclpy.try_shutdown(context=context)
