"""Each rig-side node refuses over-limit and out-of-sequence commands itself, even when they
carry the test's valid tag (the integrator's own checks bypassed): the sim rig and pressure
controller, and the hardware bridge against the Modbus device simulator.

The test holds the test's secret and publishes signed commands straight to the nodes. What the
actuator held is read from the sim rig's specimen topic and from the device simulator's command
log; nothing refused is ever among it. The absence of a move is shown by order, not by waiting:
each refused command is followed by a valid one whose answer comes back after it.
"""

import pytest
from airspring_msgs.msg import (DisplacementCommand, LimitEvent, PressureMeasurement,
                                PressureSetpoint, ReactionMeasurement)

from airspring_core import auth
from airspring_integrator import config, run
from airspring_integrator.processes import NodeProcess
from airspring_core import topology
from airspring_ros import qos
from rostest import match_reports, matched, ros_node, spin_until
from test_hw_bridge import CASE, DeviceSim

CMD = 'airspring_msgs/msg/DisplacementCommand'
SP = 'airspring_msgs/msg/PressureSetpoint'
REACTION = 'airspring_msgs/msg/ReactionMeasurement'
PRESSURE = 'airspring_msgs/msg/PressureMeasurement'
# Increment and pressure hold (the node refuses, the test could go on), stroke aborts (latches).
LIMITS = {'max_stroke': 0.1, 'max_stroke_increment': 0.01, 'max_pressure': 1.0e6,
          'max_stroke_policy': 'abort', 'max_stroke_increment_policy': 'hold',
          'max_pressure_policy': 'hold'}


def command(signer, step, stroke, time=0.0):
    """A DisplacementCommand signed as the integrator signs it (its tag covers the topic)."""
    return signer.sign(CMD, '/' + topology.DISPLACEMENT_COMMAND,
                       DisplacementCommand(step=step, time=time, stroke=stroke))


def setpoint(signer, step, pressure_gauge):
    """A PressureSetpoint signed as the integrator signs it."""
    return signer.sign(SP, '/' + topology.PRESSURE_SETPOINT,
                       PressureSetpoint(step=step, pressure_gauge=pressure_gauge))


@pytest.fixture
def secret(tmp_path):
    creds = auth.new_credentials()
    auth.write_credentials(tmp_path / 'test.secret', creds)
    return auth.Signer(creds), tmp_path / 'test.secret'


def start_nodes(tmp_path, secret_file, nodes, extra=()):
    params = config.test_parameters(CASE, extra={**LIMITS, 'auth_file': str(secret_file)})
    case = tmp_path / 'case.yaml'
    config.write_case(params, case)
    procs = []
    for pkg, exe in nodes:
        log = open(tmp_path / f'{pkg}-{exe}.log', 'w')
        procs.append((NodeProcess(pkg, exe, ros_args=['--params-file', str(case), *extra],
                                  log=log), log))
    return procs


def stop_nodes(procs):
    for p, log in procs:
        p.stop()
        log.close()


def command_publishers(node, ex):
    """Publishers of commands and set-points, once the nodes' subscriptions have matched them."""
    cmd = node.create_publisher(DisplacementCommand, topology.DISPLACEMENT_COMMAND,
                                qos(topology.STEP_QOS))
    sp = node.create_publisher(PressureSetpoint, topology.PRESSURE_SETPOINT, qos(topology.STEP_QOS))
    assert spin_until(ex, lambda: cmd.get_subscription_count() >= 1
                      and sp.get_subscription_count() >= 1, 60.0)
    return cmd, sp


def drive(signer, held):
    """Publish signed commands to the nodes and check what they refused and what they did.

    :param held: callable returning the strokes the actuator was sent to so far [m]
    """
    with ros_node('bypass') as (node, ex):
        events, reactions, pressures = [], {}, {}
        node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                 qos(topology.LATCHED_QOS))
        node.create_subscription(ReactionMeasurement, topology.REACTION,
                                 lambda m: reactions.setdefault(m.step, m), qos(topology.STEP_QOS))
        node.create_subscription(PressureMeasurement, topology.PRESSURE,
                                 lambda m: pressures.setdefault(m.step, m), qos(topology.STEP_QOS))
        cmd, sp = command_publishers(node, ex)

        def send(step, stroke=None, pressure=None):
            if pressure is not None:
                sp.publish(setpoint(signer, step, pressure))
            if stroke is not None:
                cmd.publish(command(signer, step, stroke, step * 1e-3))

        def event(n):
            assert spin_until(ex, lambda: len(events) >= n, 30.0), [e.reason for e in events]
            return events[n - 1]

        # Step 0, re-sent every 2 s as the integrator's watchdog would: on a loaded machine the
        # nodes' own writers (to the specimen, back to this probe) may match after the first
        # send. A repeat is answered again, never re-applied.
        for _ in range(30):
            send(0, 0.0, 2.0e5)
            if spin_until(ex, lambda: 0 in reactions and 0 in pressures, 2.0):
                break
        assert 0 in reactions and 0 in pressures
        send(1, 0.005, 2.5e5)
        assert spin_until(ex, lambda: 1 in reactions and 1 in pressures, 30.0)
        # A 85 mm jump with a valid tag: refused by the rig (hold), then the valid step 2.
        send(2, 0.09)
        e = event(1)
        assert (e.node, e.limit, e.action) == ('rig', 'max_stroke_increment',
                                               LimitEvent.ACTION_HOLD)
        assert e.step == 2 and e.value == pytest.approx(0.085) and e.threshold == 0.01
        assert 'max_stroke_increment exceeded: 0.085 m > 0.01 m' in e.reason
        # A set-point over max_pressure with a valid tag: refused by the pressure controller.
        send(2, pressure=1.2e6)
        e = event(2)
        assert (e.node, e.limit, e.action) == ('pressure_controller', 'max_pressure',
                                               LimitEvent.ACTION_HOLD)
        assert e.value == 1.2e6 and e.threshold == 1.0e6
        send(2, 0.012, 3.0e5)
        assert spin_until(ex, lambda: 2 in reactions and 2 in pressures, 30.0)
        assert reactions[2].stroke == pytest.approx(0.012, abs=1e-6)
        # The answers carry the test's id and a valid tag (the integrator refuses any other).
        assert (signer.check(REACTION, '/reaction', reactions[2]),
                signer.check(PRESSURE, '/pressure', pressures[2])) \
            == ('', '')
        assert reactions[2].test_id == pressures[2].test_id == signer.test_id
        # A future step, valid tag: out of sequence.
        send(40, 0.013)
        e = event(3)
        assert (e.node, e.limit) == ('rig', 'sequence') and 'step 3 is awaited' in e.reason
        # Over max_stroke (abort policy): refused and latched, so the valid step 3 is too.
        send(3, 0.105)
        e = event(4)
        assert (e.node, e.limit, e.action) == ('rig', 'max_stroke', LimitEvent.ACTION_ABORT)
        send(3, 0.015, 3.0e5)
        e = event(5)
        assert (e.node, e.limit) == ('rig', 'tripped') and e.rejected_messages == 4
        assert spin_until(ex, lambda: 3 in pressures, 30.0)
        assert 3 not in reactions
    assert [round(s, 6) for s in held()] == [0.0, 0.005, 0.012]
    return [e.rejected_messages for e in events]


def test_sim_rig_and_pressure_controller_refuse_a_signed_over_limit_command(tmp_path, secret):
    signer, path = secret
    procs = []
    try:
        with ros_node('specimen_watch') as (node, ex):
            moves = []  # (step, stroke) the rig sent to the specimen
            node.create_subscription(DisplacementCommand, topology.SPECIMEN_STROKE,
                                     lambda m: moves.append((m.step, m.stroke)),
                                     qos(topology.STEP_QOS))
            reports = match_reports(node)
            procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),
                                                 ('airspring_rig_sim', 'bellows'),
                                                 ('airspring_rig_sim', 'pressure_controller')))
            # A repeat of an answered step is answered again, not forwarded again: a step 0
            # this probe missed would stay missed. So the rig's stroke writer must have matched
            # both its readers (the bellows, this probe), by the rig's own count.
            assert spin_until(ex, lambda: matched(reports, 'rig',
                                                          '/specimen/stroke') >= 2, 60.0), \
                reports

            def held():
                for _ in range(20):
                    ex.spin_once(timeout_sec=0.05)
                # A re-sent step 0 is forwarded again for the bellows to answer: the same
                # stroke, never another one; each step counts once.
                first = {}
                for step, stroke in moves:
                    assert first.setdefault(step, stroke) == stroke, (step, moves)
                return [first[step] for step in sorted(first)]
            counts = drive(signer, held)
    finally:
        stop_nodes(procs)
    assert counts == [1, 1, 2, 3, 4]  # the rig's and the controller's own counts


def start_bridges(tmp_path, secret_file, dev, extra=()):
    """The hardware bridge's rig and pressure controller on device simulator `dev`."""
    return start_nodes(tmp_path, secret_file, (('airspring_hw_bridge', 'rig'),
                                               ('airspring_hw_bridge', 'pressure_controller')),
                       extra=('-p', f'hw.port:={dev.port}', *extra))


def test_hw_bridge_refuses_a_signed_over_limit_command(tmp_path, secret):
    signer, path = secret
    with DeviceSim(tmp_path) as dev:
        procs = start_bridges(tmp_path, path, dev)
        try:
            counts = drive(signer, lambda: [e['stroke'] for e in dev.moves()])
        finally:
            stop_nodes(procs)
        # The over-limit set-point never reached the regulator either.
        assert [e['pressure_gauge'] for e in dev.setpoints()] == pytest.approx(
            [2.0e5, 2.5e5, 3.0e5, 3.0e5])
    assert counts == [1, 1, 2, 3, 4]


@pytest.mark.parametrize('step,extra', [(7, ()), (0, ('-p', run.RESTARTED))],
                         ids=['step-7', 'step-0-restarted'])
def test_hw_bridge_checks_its_first_commands_increment_from_the_actuators_stroke(tmp_path,
                                                                                 secret, step,
                                                                                 extra):
    """A bridge activated mid-test (restarted, or a --resume) takes the actuator's measured
    stroke as the start of its first increment: a first command 50 mm from where the machine
    stands (0 mm) is refused with a valid tag (10 mm allowed), one 4 mm away is applied. The
    device never sees the refused one (before, a first command was checked against
    max_stroke only, and the 50 mm move was applied). A bridge that `airspring run` starts
    again after a crash (`restarted`, run.RESTARTED) checks a step 0 so too: a captured copy of
    the test's first command, which a new test's bridge takes as the move to the start."""
    signer, path = secret
    with DeviceSim(tmp_path) as dev:
        procs = start_bridges(tmp_path, path, dev, extra)
        try:
            with ros_node('bypass') as (node, ex):
                events, reactions = [], {}
                node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                         qos(topology.LATCHED_QOS))
                node.create_subscription(ReactionMeasurement, topology.REACTION,
                                         lambda m: reactions.setdefault(m.step, m),
                                         qos(topology.STEP_QOS))
                cmd, sp = command_publishers(node, ex)
                sp.publish(setpoint(signer, step, 2.0e5))
                for _ in range(30):  # re-sent until the rig's LimitEvent writer has matched
                    cmd.publish(command(signer, step, 0.05))
                    if spin_until(ex, lambda: events, 2.0):
                        break
                e = events[0]
                assert (e.node, e.limit, e.action, e.step) == (
                    'rig', 'max_stroke_increment', LimitEvent.ACTION_HOLD, step)
                assert e.value == pytest.approx(0.05) and e.threshold == 0.01
                assert e.reason.endswith('max_stroke_increment exceeded: 0.05 m > 0.01 m from '
                                         'the measured stroke 0 m'), e.reason
                for _ in range(15):  # both re-sent, as the watchdog does: the rig waits for
                    # the step's pressure, which may have gone out before it had matched it
                    sp.publish(setpoint(signer, step, 2.0e5))
                    cmd.publish(command(signer, step, 0.004))
                    if spin_until(ex, lambda: step in reactions, 2.0):
                        break
                assert step in reactions
                assert reactions[step].stroke == pytest.approx(0.004, abs=1e-6)
        finally:
            stop_nodes(procs)
        moves = [(m['step'], m['stroke']) for m in dev.moves()]
        assert [s for s, _ in moves] == [step]  # (a float32 register: 0.004 to 2e-10 m)
        assert moves[0][1] == pytest.approx(0.004, abs=1e-9)


def test_hw_rig_refuses_a_pressure_measurement_that_is_not_the_tests(tmp_path, secret):
    """The hardware rig waits for each step's pressure (hw.wait_for_pressure) on the pressure
    controller's PressureMeasurement: one without the test's tag is refused and reported, so a
    stranger's cannot release that wait (its step 500 would release every step up to 500); the
    controller's own, signed, is taken: the rig's answer of step 0 comes after the pressure of
    step 0, whose set-point is sent 1 s after the command."""
    signer, path = secret
    with DeviceSim(tmp_path) as dev:
        procs = start_bridges(tmp_path, path, dev)
        try:
            with ros_node('stranger') as (node, ex):
                events, heard = [], []
                node.create_subscription(LimitEvent, topology.LIMIT_EVENT, events.append,
                                         qos(topology.LATCHED_QOS))
                node.create_subscription(ReactionMeasurement, topology.REACTION,
                                         lambda m: heard.append(('reaction', m.step)),
                                         qos(topology.STEP_QOS))
                node.create_subscription(PressureMeasurement, topology.PRESSURE,
                                         lambda m: heard.append(('pressure', m.step))
                                         if m.test_id else None, qos(topology.STEP_QOS))
                reports = match_reports(node)
                pub = node.create_publisher(PressureMeasurement, topology.PRESSURE,
                                            qos(topology.STEP_QOS))
                forged = [PressureMeasurement(step=500, pressure_gauge=2.0e5, settled=True),
                          PressureMeasurement(step=501, pressure_gauge=2.0e5, settled=True,
                                              test_id=signer.test_id, tag=[7] * 32)]
                for _ in range(30):  # re-sent until the rig's LimitEvent writer has matched
                    for msg in forged:
                        pub.publish(msg)
                    if spin_until(ex, lambda: len({e.step for e in events}) >= 2, 2.0):
                        break
                cmd, sp = command_publishers(node, ex)
                # Each answer of step 0 goes out once: its writer must have matched this probe
                # (and the controller's, the rig too), by the node's own count.
                assert spin_until(ex, lambda: matched(reports, 'rig', '/reaction') >= 1
                                  and matched(reports, 'pressure_controller',
                                                      '/pressure') >= 2, 60.0), reports
                cmd.publish(command(signer, 0, 0.0))
                spin_until(ex, lambda: False, 1.0)  # the rig has the command, not the pressure
                sp.publish(setpoint(signer, 0, 2.0e5))
                assert spin_until(ex, lambda: ('reaction', 0) in heard, 30.0), heard
        finally:
            stop_nodes(procs)
    assert ('pressure', 0) in heard[:heard.index(('reaction', 0))], heard  # (not released)
    got = {e.step: e for e in events}
    assert sorted(got) == [500, 501]
    assert {(e.node, e.limit, e.action) for e in events} == {
        ('rig', 'authentication', LimitEvent.ACTION_REPORT)}
    assert got[500].reason == ('rig: PressureMeasurement for step 500 refused: no test id '
                               '(unauthenticated)')
    assert got[501].reason == 'rig: PressureMeasurement for step 501 refused: bad tag'


def test_the_replay_rig_answers_only_the_tests_commands(tmp_path, secret):
    """The replay backend's rig moves nothing, but its answers carry the test's tag: it answers
    a command or set-point only with the test's own tag. A stranger's command for step 0 at
    30 mm, sent first, gets no answer; the test's own at 10 mm, right after, gets the table's
    force there (before, the stranger's got a validly tagged answer at 30 mm)."""
    signer, path = secret
    table = tmp_path / 'table.csv'
    table.write_text('stroke_m,force_N,pressure_gauge_Pa\n0.0,1000.0,2.0e5\n'
                     '0.02,3000.0,2.4e5\n0.04,7000.0,2.8e5\n')
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'replay_rig'),),
                        extra=('-p', f'replay_table:={table}'))
    try:
        with ros_node('stranger') as (node, ex):
            reactions, pressures = [], []
            node.create_subscription(ReactionMeasurement, topology.REACTION, reactions.append,
                                     qos(topology.STEP_QOS))
            node.create_subscription(PressureMeasurement, topology.PRESSURE, pressures.append,
                                     qos(topology.STEP_QOS))
            cmd, sp = command_publishers(node, ex)
            for _ in range(30):  # until the rig's writers have matched this probe
                cmd.publish(DisplacementCommand(step=0, stroke=0.03))
                sp.publish(PressureSetpoint(step=0, pressure_gauge=9.0e5))
                cmd.publish(command(signer, 0, 0.01))
                sp.publish(setpoint(signer, 0, 2.2e5))
                if spin_until(ex, lambda: reactions and pressures, 2.0):
                    break
            spin_until(ex, lambda: False, 0.5)
    finally:
        stop_nodes(procs)
    assert reactions and {(m.step, m.stroke, m.force) for m in reactions} == {(0, 0.01, 2000.0)}
    assert {(m.step, m.pressure_gauge) for m in pressures} == {(0, 2.2e5)}
    assert all(signer.check(REACTION, '/reaction', m) == '' for m in reactions)
    assert all(signer.check(PRESSURE, '/pressure', m) == '' for m in pressures)


def test_the_recorders_receipts_never_name_a_strangers_answer(tmp_path, secret):
    """While the test holds, the recorder publishes the step and stamp of the last answer it
    recorded on each answer topic, and the integrator takes an answer only once they name it.
    A stranger's answer, recorded apart as rejected, is not the topic's last answer: its step
    (and a copied stamp) never reach the receipts, which name the rig's signed answer sent
    after it (before, they named the stranger's step 9)."""
    from std_msgs.msg import String

    from airspring_core import receipts
    from airspring_msgs.msg import TestStatus

    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_integrator', 'recorder'),),
                        extra=('-p', f'bag:={tmp_path / "bag"}'))
    try:
        with ros_node('stranger') as (node, ex):
            got = []
            node.create_subscription(String, topology.RECORDER_RECEIPTS,
                                     lambda m: got.append(receipts.decode(m.data)),
                                     qos(topology.PARAMETERS_QOS))
            status = node.create_publisher(TestStatus, topology.STATUS, qos(topology.STATUS_QOS))
            answer = node.create_publisher(ReactionMeasurement, topology.REACTION,
                                           qos(topology.STEP_QOS))
            assert spin_until(ex, lambda: status.get_subscription_count() >= 1
                              and answer.get_subscription_count() >= 1, 60.0)
            held = TestStatus(state=TestStatus.STATE_HOLDING, step=2)
            for _ in range(30):  # until the recorder's receipts writer has matched this probe
                status.publish(held)
                if spin_until(ex, lambda: got, 2.0):
                    break
            forged = ReactionMeasurement(step=9, stroke=0.01, force=4.0e4)
            forged.header.stamp.sec = 7
            own = signer.sign(REACTION, '/reaction',
                              ReactionMeasurement(step=3, stroke=0.01, force=2.0e4))
            own.header.stamp.sec = 8
            answer.publish(forged)
            answer.publish(own)
            assert spin_until(ex, lambda: any('/reaction' in r for r in got), 30.0), got
            spin_until(ex, lambda: False, 0.5)
    finally:
        stop_nodes(procs)
    named = [r['/reaction'] for r in got if '/reaction' in r]
    assert named and set(named) == {(3, 8 * 10**9)}, got


def test_the_integrator_holds_when_the_rig_refuses(tmp_path, secret):
    """The rig's own limit is tighter than the integrator's (2 mm against 10 mm per step): the
    rig refuses the first larger step, its LimitEvent holds the test, nothing beyond moved."""
    from std_srvs.srv import Trigger

    from rostest import status_probe

    signer, path = secret
    params = config.test_parameters(CASE, extra={**LIMITS, 'auth_file': str(path),
                                                 'wait_for_nodes': 'rig,bellows,'
                                                 'pressure_controller,probe'})
    case = tmp_path / 'case.yaml'
    config.write_case(params, case)
    procs = []
    try:
        # The probe and its subscription exist before the nodes start, so the rig's stroke
        # publisher matches it while the graph comes up (the integrator waits for the probe).
        with status_probe() as (node, ex, status):
            moves = []  # (step, stroke) the rig sent to the specimen
            node.create_subscription(DisplacementCommand, topology.SPECIMEN_STROKE,
                                     lambda m: moves.append((m.step, m.stroke)),
                                     qos(topology.STEP_QOS))
            reports = match_reports(node)

            def start(pkg, exe, *extra):
                log = open(tmp_path / f'{exe}.log', 'w')
                procs.append((NodeProcess(pkg, exe, ros_args=['--params-file', str(case),
                                                              *extra], log=log), log))
            start('airspring_rig_sim', 'rig', '-p', 'max_stroke_increment:=0.002')
            start('airspring_rig_sim', 'bellows')
            start('airspring_rig_sim', 'pressure_controller')
            # The integrator starts once the rig's stroke writer has matched this probe and the
            # bellows (by the rig's own count), so the probe hears step 0 on: the integrator's
            # readiness check sees its own endpoints, not the rig's writer to a third party.
            assert spin_until(ex, lambda: matched(reports, 'rig', '/specimen/stroke') >= 2,
                              60.0), reports
            spin_until(ex, lambda: False, 0.5)
            start('airspring_integrator', 'integrator')
            # The limit hold (a watchdog hold of a slow start is HOLDING too, and passes)
            assert spin_until(ex, lambda: status and status[-1].state == 3
                              and status[-1].reason.startswith('rig:'), 120.0), \
                [s.reason for s in status[-3:]]
            held = status[-1]
            abort = node.create_client(Trigger, 'abort_test')
            assert abort.wait_for_service(timeout_sec=10.0)
            abort.call_async(Trigger.Request())
            assert spin_until(ex, lambda: status[-1].state == 4, 20.0)
            for _ in range(10):
                ex.spin_once(timeout_sec=0.05)
    finally:
        stop_nodes(procs)
    assert held.reason.startswith(f'rig: DisplacementCommand for step {held.step + 1} refused: '
                                  'max_stroke_increment exceeded')
    assert held.rejected_messages == 1
    # Every move the actuator made is within the rig's 2 mm, and it stopped at the held step.
    # A step forwarded twice (the rig re-forwards a watchdog repeat) is the same stroke.
    strokes = {}
    for step, stroke in moves:
        assert strokes.setdefault(step, stroke) == stroke, step
    assert sorted(strokes) == list(range(held.step + 1))
    strokes = [strokes[n] for n in sorted(strokes)]
    assert max(abs(b - a) for a, b in zip(strokes, strokes[1:])) <= 0.002
    assert strokes[-1] == pytest.approx(held.stroke, abs=1e-12)


@pytest.mark.parametrize('pkg', ['airspring_rig_sim', 'airspring_hw_bridge'])
def test_a_rig_refuses_to_start_on_a_readable_secret_file(tmp_path, secret, pkg):
    import os
    import subprocess

    from airspring_integrator.processes import executable

    _, path = secret
    os.chmod(path, 0o644)
    out = subprocess.run([str(executable(pkg, 'rig')), '--ros-args', '-p',
                          f'auth_file:={path}'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1] == (
        f'error: auth_file {path} has mode 0644; it must be readable by its owner only '
        '(chmod 600)')


def test_a_repeat_that_comes_while_the_answer_is_delayed_is_not_answered_before_it(tmp_path,
                                                                                  secret):
    # The sim rig answers a step after `delay` s. A repeat of the step in that time (the
    # integrator's watchdog re-sending) must not send the answer early and unstamped: each answer
    # goes out once, when its delay ends, with its stamp; a repeat after that is answered again
    # with the same message (the recorder's receipts key answers by step and stamp).
    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),
                                         ('airspring_rig_sim', 'bellows'),
                                         ('airspring_rig_sim', 'pressure_controller')),
                        extra=('-p', 'delay:=1.0'))
    try:
        with ros_node('repeats') as (node, ex):
            reactions = []
            node.create_subscription(ReactionMeasurement, topology.REACTION, reactions.append,
                                     qos(topology.STEP_QOS))
            cmd, sp = command_publishers(node, ex)
            assert spin_until(ex, lambda: node.count_publishers(topology.REACTION) >= 1, 60.0)

            def send(step, stroke):
                sp.publish(setpoint(signer, step, 2.0e5))
                cmd.publish(command(signer, step, stroke, step * 1e-3))
            for _ in range(30):  # step 0 until its answer is back (the nodes' writers matched)
                send(0, 0.0)
                if spin_until(ex, lambda: any(r.step == 0 for r in reactions), 3.0):
                    break
            spin_until(ex, lambda: False, 1.5)
            send(1, 0.001)
            spin_until(ex, lambda: False, 0.3)
            send(1, 0.001)  # a repeat while the answer waits out its delay
            assert spin_until(ex, lambda: any(r.step == 1 for r in reactions), 10.0)
            spin_until(ex, lambda: False, 0.5)
            first = [r for r in reactions if r.step == 1]
            stamp = first[0].header.stamp
            assert len(first) == 1 and (stamp.sec, stamp.nanosec) != (0, 0)
            send(1, 0.001)  # a repeat once it is out: answered again, the same message
            assert spin_until(ex, lambda: sum(r.step == 1 for r in reactions) == 2, 10.0)
            again = [r for r in reactions if r.step == 1][1]
            assert again.header.stamp == first[0].header.stamp and again.force == first[0].force
    finally:
        stop_nodes(procs)


def _publisher(node, ex, cls, topic):
    """A step-QoS publisher, once a node's subscription has matched it."""
    pub = node.create_publisher(cls, topic, qos(topology.STEP_QOS))
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 60.0), topic
    return pub


def _watch(node, *topics):
    """Lists of what the probe hears on each (message type, topic) of `topics` (step QoS), and
    on the LimitEvents; under topology.MATCHED, the nodes' match reports (`match_reports`)."""
    heard = {topology.MATCHED: match_reports(node)}
    for cls, topic, q in (*((c, t, topology.STEP_QOS) for c, t in topics),
                          (LimitEvent, topology.LIMIT_EVENT, topology.LATCHED_QOS)):
        heard[topic] = []
        node.create_subscription(cls, topic, heard[topic].append, qos(q))
    return heard


def _forwarded(node, ex, heard, send, forwarded, answer_type, answer_topic, relayed):
    """`send()` (a signed command or set-point to the node) until the node forwards it on
    `forwarded`; then a publisher of answers on `answer_topic`, once the node reads it and
    (`relayed`: (node, topic)) its writer of what it makes of them has matched this probe, by
    its own count: it relays an answer once."""
    for _ in range(30):  # until the node's writer to the specimen has matched this probe
        send()
        if spin_until(ex, lambda: heard[forwarded], 2.0):
            break
    answer = node.create_publisher(answer_type, answer_topic, qos(topology.STEP_QOS))
    assert spin_until(ex, lambda: answer.get_subscription_count() >= 1
                      and matched(heard[topology.MATCHED], *relayed) >= 1, 30.0), \
        (answer_topic, heard[topology.MATCHED])
    return heard[forwarded][0], answer


def test_the_sim_rig_reads_only_its_specimens_tagged_force(tmp_path, secret):
    """The sim rig tags the stroke it sends its specimen, and its load cell reads only a force
    with the test's tag for `specimen/force`. A forged force of 40 kN and one of 30 kN validly
    tagged for another topic (`/reaction`), both for the pending step and sent first, are
    refused (LimitEvents, REPORT) and never read; the rig's answer carries the 1,234 N that
    came third (before, the first force of the step was read, whoever sent it)."""
    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'rig'),))
    try:
        with ros_node('specimen') as (node, ex):
            heard = _watch(node, (DisplacementCommand, topology.SPECIMEN_STROKE),
                           (ReactionMeasurement, topology.REACTION))
            cmd = _publisher(node, ex, DisplacementCommand, topology.DISPLACEMENT_COMMAND)
            stroke, force = _forwarded(node, ex, heard,
                                       lambda: cmd.publish(command(signer, 0, 0.004)),
                                       topology.SPECIMEN_STROKE, ReactionMeasurement,
                                       topology.SPECIMEN_FORCE, ('rig', '/reaction'))
            force.publish(ReactionMeasurement(step=0, stroke=stroke.stroke, force=4.0e4,
                                              test_id=signer.test_id, tag=[7] * 32))
            force.publish(signer.sign(REACTION, '/reaction', ReactionMeasurement(
                step=0, stroke=stroke.stroke, force=3.0e4)))
            force.publish(signer.sign(REACTION, '/specimen/force', ReactionMeasurement(
                step=0, stroke=stroke.stroke, force=1234.0)))
            assert spin_until(ex, lambda: heard[topology.REACTION]
                              and len(heard[topology.LIMIT_EVENT]) >= 2, 30.0), heard
    finally:
        stop_nodes(procs)
    assert (stroke.step, stroke.stroke) == (0, 0.004)
    assert signer.check(CMD, '/specimen/stroke', stroke) == ''
    assert signer.check(CMD, '/displacement_command', stroke) == 'bad tag'  # bound to its topic
    assert [(m.step, m.force) for m in heard[topology.REACTION]] == [(0, 1234.0)]
    assert [(e.node, e.step, e.limit, e.action, e.reason, e.rejected_messages)
            for e in heard[topology.LIMIT_EVENT]] == [
        ('rig', 0, 'authentication', LimitEvent.ACTION_REPORT,
         f'rig: ReactionMeasurement for step 0 refused: bad tag', n) for n in (1, 2)]


def test_the_sim_pressure_controller_relays_only_its_bellows_tagged_pressure(tmp_path, secret):
    """With the valve in the bellows (regulator=valve), the pressure controller forwards each
    set-point tagged for `specimen/pressure_setpoint` and relays only a pressure tagged for
    `specimen/pressure`: a forged 0.9 MPa sent first is refused; the 0.21 MPa after it is
    relayed, tagged for `/pressure`."""
    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'pressure_controller'),),
                        extra=('-p', 'specimen_gas:=state', '-p', 'regulator:=valve'))
    try:
        with ros_node('bellows') as (node, ex):
            heard = _watch(node, (PressureSetpoint, topology.SPECIMEN_PRESSURE_SETPOINT),
                           (PressureMeasurement, topology.PRESSURE))
            sp = _publisher(node, ex, PressureSetpoint, topology.PRESSURE_SETPOINT)
            forwarded, answer = _forwarded(node, ex, heard,
                                           lambda: sp.publish(setpoint(signer, 0, 2.1e5)),
                                           topology.SPECIMEN_PRESSURE_SETPOINT,
                                           PressureMeasurement, topology.SPECIMEN_PRESSURE,
                                           ('pressure_controller', '/pressure'))
            answer.publish(PressureMeasurement(step=0, pressure_gauge=9.0e5, settled=True,
                                               test_id=signer.test_id, tag=[7] * 32))
            answer.publish(signer.sign(PRESSURE, '/specimen/pressure', PressureMeasurement(
                step=0, pressure_gauge=2.1e5, settled=True)))
            assert spin_until(ex, lambda: heard[topology.PRESSURE]
                              and heard[topology.LIMIT_EVENT], 30.0), heard
    finally:
        stop_nodes(procs)
    assert (forwarded.step, forwarded.pressure_gauge) == (0, 2.1e5)
    assert signer.check(SP, '/specimen/pressure_setpoint', forwarded) == ''
    assert [(m.step, m.pressure_gauge) for m in heard[topology.PRESSURE]] == [(0, 2.1e5)]
    assert signer.check(PRESSURE, '/pressure', heard[topology.PRESSURE][0]) == ''
    assert [(e.node, e.limit, e.reason) for e in heard[topology.LIMIT_EVENT]] == [
        ('pressure_controller', 'authentication',
         'pressure_controller: PressureMeasurement for step 0 refused: bad tag')]


def test_the_sim_bellows_takes_only_the_tests_stroke_and_pressure(tmp_path, secret):
    """The simulated bellows (specimen_gas=imposed) takes a stroke tagged for
    `specimen/stroke` and the pressure controller's pressure tagged for `/pressure`: a 50 mm
    stroke without a tag and a forged 0.9 MPa, sent first, are refused; its force comes from
    the 4 mm and 0.2 MPa sent after them, tagged for `specimen/force`."""
    from airspring_core.specimens.bellows import make_spring
    from airspring_core.parameters import SPRING_PARAMETERS

    signer, path = secret
    procs = start_nodes(tmp_path, path, (('airspring_rig_sim', 'bellows'),))
    try:
        with ros_node('rig') as (node, ex):
            heard = _watch(node, (ReactionMeasurement, topology.SPECIMEN_FORCE))
            stroke = node.create_publisher(DisplacementCommand, topology.SPECIMEN_STROKE,
                                           qos(topology.STEP_QOS))
            pressure = node.create_publisher(PressureMeasurement, topology.PRESSURE,
                                             qos(topology.STEP_QOS))
            assert spin_until(ex, lambda: stroke.get_subscription_count() >= 1
                              and pressure.get_subscription_count() >= 1
                              and node.count_publishers(topology.LIMIT_EVENT) >= 1
                              and node.count_publishers(topology.SPECIMEN_FORCE) >= 1, 60.0)
            for _ in range(30):  # until the bellows' writers have matched this probe
                stroke.publish(DisplacementCommand(step=0, stroke=0.05))
                pressure.publish(PressureMeasurement(step=0, pressure_gauge=9.0e5, settled=True,
                                                     test_id=signer.test_id, tag=[7] * 32))
                stroke.publish(signer.sign(CMD, '/specimen/stroke',
                                           DisplacementCommand(step=0, stroke=0.004)))
                pressure.publish(signer.sign(PRESSURE, '/pressure', PressureMeasurement(
                    step=0, pressure_gauge=2.0e5, settled=True)))
                if spin_until(ex, lambda: heard[topology.SPECIMEN_FORCE], 2.0):
                    break
            spin_until(ex, lambda: False, 0.5)
    finally:
        stop_nodes(procs)
    cfg = config.test_parameters(CASE)
    spring = make_spring({p.name: cfg[p.name] for p in SPRING_PARAMETERS})
    forces = heard[topology.SPECIMEN_FORCE]
    assert {(m.step, m.stroke, m.force) for m in forces} == {
        (0, 0.004, float(spring.force_at_pressure(0.004, 2.0e5)))}
    assert all(signer.check(REACTION, '/specimen/force', m) == '' for m in forces)
    reasons = {e.reason for e in heard[topology.LIMIT_EVENT]}
    assert reasons == {'bellows: DisplacementCommand for step 0 refused: no test id '
                       '(unauthenticated)',
                       'bellows: PressureMeasurement for step 0 refused: bad tag'}
    assert {e.node for e in heard[topology.LIMIT_EVENT]} == {'bellows'}
