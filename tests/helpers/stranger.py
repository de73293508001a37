"""A stranger on a test's ROS domain: publishes commands that are not the integrator's.

    stranger.py AFTER_STEP [COMMAND_READERS SETPOINT_READERS [ANSWER_READERS [PRESSURE_READERS]]]

Waits until the test's status reports step AFTER_STEP or later (and its rig, pressure controller
and recorder are matched: COMMAND_READERS readers of its commands, default 3 = rig, recorder and
its own sniffer; SETPOINT_READERS of its set-points, default 2 = controller and recorder), then
publishes, once each:
  1. a DisplacementCommand for a future step (the status's step + 300) with a 90 mm stroke and no
     tag (the stranger of issue 13);
  2. a DisplacementCommand for the awaited step with a 90 mm stroke, the test's own id (copied
     from the traffic: it is not secret) and a forged tag;
  3. a PressureSetpoint for a future step at 1.5 MPa gauge, without a tag;
  4. a ReactionMeasurement for the awaited step (its command is out, its answer is not yet:
     the test's rig answers 20 ms late) at a 90 mm stroke and 40 kN, without a tag;
  5. a PressureMeasurement for that step at 0.9 MPa gauge, the test's id and a forged tag;
  6. a specimen force (`specimen/force`, the simulated bellows' answer to the rig) for that step
     at 40 kN, the test's id and a forged tag.
It waits until ANSWER_READERS (default 2: the integrator and the recorder; the rig and the
recorder of the specimen's force) read the answer topics, and PRESSURE_READERS (default 3: the
integrator, the recorder and the bellows, which takes the controller's pressure) the pressure, and until every reader has acknowledged them and prints one JSON line of what it sent. The
ROS domain comes from the environment (ROS_DOMAIN_ID).

Its first line, once its node and endpoints exist, is {"ready": true}: the test starts its run only
then, so the stranger's start-up is not a race with the run. If the test ends (DONE or ABORTED)
before the stranger could strike, or 120 s pass, it prints one JSON line naming what it saw and
what was missing, and exits 1.
"""

import json
import os
import sys
import time

import rclpy
from airspring_msgs.msg import (DisplacementCommand, PressureMeasurement, PressureSetpoint,
                                ReactionMeasurement, TestStatus)
from rclpy.duration import Duration

from airspring_core import topology
from airspring_ros import qos


def main():
    after = int(sys.argv[1])
    cmd_readers, sp_readers = (int(a) for a in (sys.argv[2:4] or (3, 2)))
    answer_readers = int(sys.argv[4]) if len(sys.argv) > 4 else 2
    pressure_readers = int(sys.argv[5]) if len(sys.argv) > 5 else 3
    rclpy.init()
    node = rclpy.create_node('stranger')
    seen = {'status': None, 'test_id': ''}

    def on_status(msg):
        seen['status'] = msg

    def on_command(msg):
        seen['test_id'] = seen['test_id'] or msg.test_id

    node.create_subscription(TestStatus, topology.STATUS, on_status, qos(topology.STATUS_QOS))
    node.create_subscription(DisplacementCommand, topology.DISPLACEMENT_COMMAND, on_command,
                             qos(topology.STEP_QOS))
    cmd_pub = node.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                    qos(topology.STEP_QOS))
    sp_pub = node.create_publisher(PressureSetpoint, topology.PRESSURE_SETPOINT, qos(topology.STEP_QOS))
    reaction_pub = node.create_publisher(ReactionMeasurement, topology.REACTION,
                                         qos(topology.STEP_QOS))
    pressure_pub = node.create_publisher(PressureMeasurement, topology.PRESSURE,
                                         qos(topology.STEP_QOS))
    force_pub = node.create_publisher(ReactionMeasurement, topology.SPECIMEN_FORCE,
                                      qos(topology.STEP_QOS))
    pubs = {'displacement_command': cmd_pub, 'pressure_setpoint': sp_pub,
            'reaction': reaction_pub, 'pressure': pressure_pub, 'specimen/force': force_pub}
    print(json.dumps({'ready': True}), flush=True)
    deadline = time.monotonic() + 120.0
    while True:
        rclpy.spin_once(node, timeout_sec=0.01)
        s = seen['status']
        # rig + recorder (+ the stranger's own sniffer) on the commands, controller + recorder.
        if (s is not None and s.state == TestStatus.STATE_RUNNING and s.step >= after
                and seen['test_id'] and cmd_pub.get_subscription_count() >= cmd_readers
                and sp_pub.get_subscription_count() >= sp_readers
                and reaction_pub.get_subscription_count() >= answer_readers
                and pressure_pub.get_subscription_count() >= pressure_readers
                and force_pub.get_subscription_count() >= answer_readers):
            break
        ended = s is not None and s.state in (TestStatus.STATE_DONE, TestStatus.STATE_ABORTED)
        if ended or time.monotonic() > deadline:
            print(json.dumps({
                'error': 'the test ended before the stranger could strike' if ended
                else 'no strike within 120 s',
                'status': None if s is None else {'state': int(s.state), 'step': int(s.step)},
                'test_id_seen': bool(seen['test_id']),
                'command_readers': cmd_pub.get_subscription_count(), 'wanted': cmd_readers,
                'setpoint_readers': sp_pub.get_subscription_count(), 'wanted_sp': sp_readers,
                'answer_readers': [reaction_pub.get_subscription_count(),
                                   pressure_pub.get_subscription_count(),
                                   force_pub.get_subscription_count()],
                'wanted_answers': [answer_readers, pressure_readers, answer_readers],
                'after_step': after}), flush=True)
            return 1
    step = int(seen['status'].step)
    sent = [
        ('displacement_command', DisplacementCommand(step=step + 300, time=0.3, stroke=0.09)),
        ('displacement_command', DisplacementCommand(step=step + 1, time=0.0, stroke=0.09,
                                                     test_id=seen['test_id'],
                                                     tag=list(os.urandom(32)))),
        ('pressure_setpoint', PressureSetpoint(step=step + 300, pressure_gauge=1.5e6)),
        ('reaction', ReactionMeasurement(step=step + 1, stroke=0.09, force=40000.0)),
        ('pressure', PressureMeasurement(step=step + 1, pressure_gauge=9.0e5, settled=True,
                                         test_id=seen['test_id'], tag=list(os.urandom(32)))),
        ('specimen/force', ReactionMeasurement(step=step + 1, stroke=0.09, force=40000.0,
                                               test_id=seen['test_id'],
                                               tag=list(os.urandom(32)))),
    ]
    for topic, msg in sent:
        pubs[topic].publish(msg)
    for pub in pubs.values():
        pub.wait_for_all_acked(Duration(seconds=5.0))
    print(json.dumps({'at_step': step, 'sent': [(t, int(m.step)) for t, m in sent]}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
