"""Crash recovery: a killed rig, integrator, recorder or whole run; nothing lost, nothing twice."""

import json
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest
from airspring_msgs.msg import TestStatus

from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import NodeProcess, executable
from airspring_core import topology
from graphs import graph, log_tails
from rostest import spin_until, status_probe

CASE = 'paper-step-10kN'
AIRSPRING = str(executable('airspring_integrator', 'airspring'))


def children(pid):
    out = subprocess.run(['pgrep', '-P', str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def cmdline(pid):
    try:
        return open(f'/proc/{pid}/cmdline').read().replace('\0', ' ')
    except OSError:
        return ''


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """Committed strokes and forces of an uninterrupted run."""
    cwd = tmp_path_factory.mktemp('ref')
    out = subprocess.run([AIRSPRING, 'run', '--case', CASE, '--bag', 'ref', '--json'],
                         capture_output=True, text=True, timeout=180, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return bag_series(cwd / 'ref')


def assert_same_trajectory(series, ref):
    np.testing.assert_array_equal(series.step, ref.step)  # every step once, in order
    np.testing.assert_array_equal(series.stroke_command, ref.stroke_command)
    np.testing.assert_allclose(series.force, ref.force, rtol=1e-9)


def wait_for_progress(run, step):
    """Read `airspring run`'s progress lines (stderr) until it reports `step` or more."""
    for line in run.stderr:
        words = line.split()
        if len(words) > 2 and words[1] == 'step' and int(words[2].split('/')[0]) >= step:
            return int(words[2].split('/')[0])
    raise AssertionError(f'the run ended before reaching step {step}')


def test_killed_rig_holds_then_resumes_after_restart(tmp_path, reference):
    with graph(tmp_path, CASE, {'delay': 0.01, 'step_timeout': 1.0}) as procs:
        with status_probe() as (node, executor, status):
            assert spin_until(executor, lambda: status and status[-1].step >= 50, 60.0)
            procs['rig'].kill()
            killed_at = status[-1].step
            assert spin_until(executor, lambda: status[-1].state == TestStatus.STATE_HOLDING,
                              30.0)
            held = status[-1]
            assert held.step in (killed_at, killed_at + 1) and 'watchdog' in held.reason
            log = open(tmp_path / 'rig-restarted.log', 'w')
            procs['rig'] = NodeProcess('airspring_rig_sim', 'rig', ros_args=[
                '--params-file', str(tmp_path / 'case.yaml')], log=log)
            assert spin_until(executor, lambda: status[-1].state == TestStatus.STATE_DONE,
                              120.0)
        assert procs['integrator'].wait(timeout=30) == 0
    assert_same_trajectory(bag_series(tmp_path / 'bag'), reference)
    committed = [m.step for _, m in read_bag(tmp_path / 'bag').topic(topology.STATUS)
                 if m.state == TestStatus.STATE_RUNNING]
    assert set(committed) == set(range(200))  # steps 0..199 committed, 200 is DONE
    assert committed == sorted(committed)


def watch_answers(node):
    """(reactions, reports): the probe `node`'s lists of the rig's reactions and of each node's
    last endpoint report (topology.MATCHED), by node."""
    import airspring_ros
    from airspring_msgs.msg import ReactionMeasurement
    from std_msgs.msg import String
    reactions, reports = [], {}
    node.create_subscription(ReactionMeasurement, topology.REACTION, reactions.append,
                             airspring_ros.qos(topology.STEP_QOS))
    node.create_subscription(
        String, topology.MATCHED,
        lambda m: reports.__setitem__(json.loads(m.data)['node'], json.loads(m.data)),
        airspring_ros.qos(topology.MATCH_REPORT.reader_qos))
    return reactions, reports


def test_a_restarted_rigs_answer_is_accepted_only_once_the_recorder_has_it(tmp_path, reference):
    # A restarted node's new writer matches each reader on its own, and may reach the integrator
    # before the recorder (airspring_core.receipts). After a watchdog hold the integrator
    # therefore takes an answer only once the recorder reports that it recorded that very
    # message. Here the watchdog re-sends every STEP_TIMEOUT s. Right after the hold begins the
    # rig is restarted; once the recorder has matched it (and the rig is up), and before the
    # next re-send, the recorder is stopped (SIGSTOP). The rig's answer to that re-send reaches
    # the probe and the integrator, yet the test stays held at its step; the recorder continued
    # (SIGCONT) records it, the test goes on, and the bag holds every step once. (With the
    # recorder's match counts as the check, as before, the answer was taken at once: the
    # counts matched.) No process is stopped while another starts or matches: a participant
    # started while another is stopped did not come up for 30 s in 2 of 16 runs of an earlier
    # version of this test, which stopped the integrator during the rig's restart.
    step_timeout = 10.0
    with graph(tmp_path, CASE, {'delay': 0.01, 'step_timeout': step_timeout,
                                'abort_timeout': 90.0}) as procs:
        with status_probe() as (node, executor, status):
            reactions, reports = watch_answers(node)

            def recorder_matched(n):
                counts = reports.get('recorder', {}).get('subscribes', {}).get('/reaction')
                return counts is not None and min(counts) >= n

            def state():  # what the probe saw, and what the nodes said, for a failure's message
                return (f'held at {held}; reactions since: {[r.step for r in reactions[seen:]]}; '
                        f'statuses since: {[(m.state, m.step) for m in status[stopped:]]}; '
                        f'match reports: {json.dumps(reports)}\n{log_tails(tmp_path)}')

            assert spin_until(executor, lambda: status and status[-1].step >= 50, 60.0)
            assert recorder_matched(1)
            procs['rig'].kill()
            assert spin_until(executor, lambda: status[-1].state == TestStatus.STATE_HOLDING,
                              step_timeout + 30.0)
            since = time.monotonic()  # (the integrator has just re-sent: the next in 10 s)
            held = status[-1].step  # (a HOLDING status carries the last step committed)
            seen, stopped = len(reactions), len(status)
            restarted = tmp_path / 'rig-restarted.log'
            procs['rig'] = NodeProcess('airspring_rig_sim', 'rig', ros_args=[
                '--params-file', str(tmp_path / 'case.yaml')], log=open(restarted, 'w'))
            # the killed rig's writer stays matched until its lease ends (20 s): 2 = it and
            # the restarted one
            assert spin_until(executor, lambda: recorder_matched(2) and 'active: serving'
                              in restarted.read_text(), step_timeout - 3.0), state()
            spin_until(executor, lambda: False, 1.0)  # (the rig's writers match the readers)
            assert time.monotonic() - since < step_timeout - 1.0, state()
            assert len(reactions) == seen, state()  # (nothing re-sent to it yet)
            procs['recorder'].send(signal.SIGSTOP)  # (stopped for less than the 20 s lease)
            try:
                assert spin_until(executor, lambda: any(r.step == held + 1
                                                        for r in reactions[seen:]), 15.0), state()
                spin_until(executor, lambda: False, 2.0)  # the integrator had it 2 s ago
                assert [(m.state, m.step) for m in status[stopped:]] == \
                    [(TestStatus.STATE_HOLDING, held)] * (len(status) - stopped), state()
                assert status[-1].state == TestStatus.STATE_HOLDING, state()
            finally:
                procs['recorder'].send(signal.SIGCONT)
            assert spin_until(executor, lambda: any(m.state == TestStatus.STATE_RUNNING
                                                    for m in status[stopped:]),
                              step_timeout + 30.0), state()
        assert procs['integrator'].wait(timeout=120) == 0, log_tails(tmp_path)
    assert_same_trajectory(bag_series(tmp_path / 'bag'), reference)
    answered = [m.step for _, m in read_bag(tmp_path / 'bag').topic(topology.REACTION)]
    assert sorted(set(answered)) == list(range(201)) and held + 1 in answered
    final = [m.state for _, m in read_bag(tmp_path / 'bag').topic(topology.STATUS)][-1]
    assert final == TestStatus.STATE_DONE


def test_a_rig_restarted_during_a_pause_is_answered_only_once_the_recorder_has_it(tmp_path,
                                                                                   reference):
    # A rig-side node restarted while the test is paused is in no watchdog hold: the integrator
    # sees the new writer on its answer topic, and from the resume on takes that specimen's
    # answers only once the recorder has recorded them (as in a watchdog hold). Here the rig
    # is killed and restarted during a pause at step 50; once the recorder and the integrator
    # have seen it, the recorder is stopped (SIGSTOP) and the test resumed. The rig's answer
    # of step 51 reaches the probe, yet step 51 is not committed: the test holds at once; the
    # recorder continued reports the answers, the test goes on, and the bag holds every step
    # once. (Without the new writer's gate, step 51 was committed at once, while the recorder
    # was stopped.)
    from airspring_integrator import operator_requests as ops
    with graph(tmp_path, CASE, {'delay': 0.01, 'pause_at_step': 50, 'abort_timeout': 90.0}) \
            as procs:
        with status_probe() as (node, executor, status):
            reactions, reports = watch_answers(node)
            resume = node.create_client(ops.service_type('resume_test'), 'resume_test')

            def state():  # what the probe saw, and what the nodes said, for a failure's message
                return (f'reactions since: {[r.step for r in reactions[seen:]]}; statuses '
                        f'since: {[(m.state, m.step, m.reason) for m in status[paused:]][-6:]}; '
                        f'match reports: {json.dumps(reports)}\n{log_tails(tmp_path)}')

            assert spin_until(executor, lambda: status and status[-1].state
                              == TestStatus.STATE_PAUSED, 60.0)
            paused = len(status)
            assert status[-1].step == 50
            procs['rig'].kill()
            seen = len(reactions)
            restarted = tmp_path / 'rig-restarted.log'
            procs['rig'] = NodeProcess('airspring_rig_sim', 'rig', ros_args=[
                '--params-file', str(tmp_path / 'case.yaml')], log=open(restarted, 'w'))
            # 2 writers of /reaction: the killed rig's (until its lease ends) and the new one
            assert spin_until(executor, lambda: min(reports.get('recorder', {}).get(
                'subscribes', {}).get('/reaction', [0])) >= 2 and 'active: serving'
                in restarted.read_text(), 30.0), state()
            # ... and the integrator has seen the new writer while the test is paused
            assert spin_until(executor, lambda: 'a new writer on /reaction' in (
                tmp_path / 'integrator.log').read_text(), 10.0), state()
            spin_until(executor, lambda: False, 1.0)  # (the rig's writers match the readers)
            assert resume.wait_for_service(timeout_sec=10.0)
            procs['recorder'].send(signal.SIGSTOP)  # (stopped for less than the 20 s lease)
            try:
                # (untagged: this test has no secret; its answer is not needed: the status)
                resume.call_async(ops.request('resume_test', '/resume_test'))
                assert spin_until(executor, lambda: any(r.step == 51 for r in reactions[seen:]),
                                  12.0), state()
                spin_until(executor, lambda: False, 1.0)  # the integrator had it 1 s ago
                assert max(m.step for m in status) == 50, state()
            finally:
                procs['recorder'].send(signal.SIGCONT)
            assert spin_until(executor, lambda: any(m.step == 51 for m in status), 30.0), state()
            held = [m for m in status[paused:] if m.state == TestStatus.STATE_HOLDING]
            assert held and re.fullmatch(
                'the recorder has not reported recording the answer of step 51 on '
                '/(reaction|pressure); holding until it does', held[0].reason), state()
            # (and the resumed test's statuses no longer say it is paused)
            assert [m.reason for m in status[paused:] if m.state == TestStatus.STATE_RUNNING] \
                == [''] * sum(m.state == TestStatus.STATE_RUNNING for m in status[paused:])
        assert procs['integrator'].wait(timeout=120) == 0, log_tails(tmp_path)
    log = (tmp_path / 'integrator.log').read_text()
    assert log.count('a new writer on /reaction: answers on /reaction, /pressure are taken '
                     'once the recorder has them') == 1, log
    kept = re.search(r'ignored messages; (\d+) answers kept until the recorder had them', log)
    assert kept and int(kept.group(1)) >= 2, log  # (step 51's reaction and pressure at least)
    assert_same_trajectory(bag_series(tmp_path / 'bag'), reference)
    answered = [m.step for _, m in read_bag(tmp_path / 'bag').topic(topology.REACTION)]
    assert sorted(set(answered)) == list(range(201))


@pytest.mark.parametrize('compose', [False, True], ids=['separate', 'composed'])
def test_whole_run_killed_then_resumed_from_its_bag(tmp_path, reference, compose):
    # Composed, the recorder is in the one process with the integrator and the sim nodes, and
    # records what they exchange in-process: the kill takes it down with them.
    flag = ['--compose'] if compose else []
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.01',
                            '--bag', 'crashed', *flag], cwd=tmp_path, stderr=subprocess.PIPE,
                           text=True)
    bag = tmp_path / 'crashed'
    wait_for_progress(run, 30)
    # A PC crash: every process of the run dies at once (the nodes first, or they would be
    # told to stop cleanly when their parent dies).
    pids = [*children(run.pid), run.pid]
    assert len(pids) == (2 if compose else 6), [cmdline(p) for p in pids]
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    run.wait()
    deadline = time.monotonic() + 10
    while any(os.path.exists(f'/proc/{p}') for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)  # the kernel releases their locks when they are gone
    crashed = bag_series(bag)
    assert not crashed.complete and 10 <= len(crashed) < 201
    out = subprocess.run([AIRSPRING, 'run', '--resume', 'crashed', '--bag', 'resumed',
                          '--json', *flag], capture_output=True, text=True, timeout=180,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary['complete'] and summary['final_state'] == 'DONE'
    resumed = bag_series(tmp_path / 'resumed')
    assert_same_trajectory(resumed, reference)
    assert resumed.parameters['resume_from'] == 'crashed'


def test_resume_refuses_case_or_a_bag_that_is_not_there(tmp_path):
    out = subprocess.run([AIRSPRING, 'run', '--resume', 'nope'], capture_output=True,
                         text=True, cwd=tmp_path, timeout=60)
    assert out.returncode == 2 and out.stderr.count('\n') == 1 and 'nope' in out.stderr


def test_a_stopped_recorder_holds_the_test_two_steps_past_its_last_committed_step(tmp_path):
    # README: the integrator sends step n + 2 only once step n is committed, so the record
    # never lags the rig by more than two steps. The recorder is stopped (SIGSTOP) for 1 s
    # mid-run, then continued: what was commanded meanwhile is in the bag afterwards (the
    # recorder takes it from DDS), by its send stamp.
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.005',
                            '--set', 'duration=1.0', '--bag', 'bag', '--json'], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_progress(run, 30)
    recorder = [p for p in children(run.pid)
                if '/lib/airspring_integrator/recorder ' in cmdline(p)]
    assert len(recorder) == 1
    os.kill(recorder[0], signal.SIGSTOP)
    stopped = time.time_ns()
    time.sleep(1.0)
    resumed = time.time_ns()
    os.kill(recorder[0], signal.SIGCONT)
    stdout, stderr = run.communicate(timeout=120)
    assert run.returncode == 0, stderr
    assert json.loads(stdout)['final_state'] == 'DONE'
    record = read_bag(tmp_path / 'bag')
    committed = max(int(m.step) for t, m in record.topic('status') if t < stopped)
    sent = [int(m.step) for _, m in record.topic('/displacement_command')
            if m.header.stamp.sec * 10**9 + m.header.stamp.nanosec < resumed]
    assert committed + 1 <= max(sent) <= committed + 2, (committed, max(sent))
    assert committed < 990  # it was stopped mid-run, with steps to go


def test_killed_recorder_is_reported_as_an_incomplete_record(tmp_path):
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.01',
                            '--bag', 'bag', '--json'], cwd=tmp_path, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    bag = tmp_path / 'bag'
    wait_for_progress(run, 30)
    recorder = [p for p in children(run.pid)
                if '/lib/airspring_integrator/recorder ' in cmdline(p)]
    assert len(recorder) == 1
    os.kill(recorder[0], signal.SIGKILL)
    stdout, stderr = run.communicate(timeout=120)  # (progress lines read so far are gone)
    assert run.returncode == 1  # README: 1 for an incomplete record
    assert 'record is incomplete' in stderr
    assert 'aborted by operator' not in stderr and 'Traceback' not in stderr
    summary = json.loads(stdout)
    assert summary['complete'] is False and summary['record_complete'] is False
    assert summary['test_finished'] is False
    assert 'the recorder exited with code -9' in summary['reason']
    series = bag_series(bag)
    assert 10 <= len(series) < 201
    np.testing.assert_array_equal(series.step, np.arange(len(series)))
    # README: `airspring report` of a bag whose record is incomplete also exits 1.
    report = subprocess.run([AIRSPRING, 'report', 'bag', '--json'], capture_output=True,
                            text=True, timeout=120, cwd=tmp_path)
    assert report.returncode == 1, report.stderr
    assert json.loads(report.stdout)['complete'] is False


def test_ctrl_c_aborts_cleanly(tmp_path):
    # 50 ms a step: about 8 s of test left when Ctrl-C comes at step 30. Started with SIGINT
    # ignored, as a script's background job is (and as it was once inherited in a full test
    # session): `airspring run` must still abort on it.
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.05',
                            '--bag', 'bag'], cwd=tmp_path, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    wait_for_progress(run, 30)
    nodes = children(run.pid)
    assert len(nodes) == 5
    run.send_signal(signal.SIGINT)
    _, stderr = run.communicate(timeout=120)
    assert run.returncode == 130
    assert 'interrupted, aborting the test' in stderr
    assert not any(os.path.exists(f'/proc/{p}') for p in nodes)  # every process stopped
    record = read_bag(tmp_path / 'bag')
    assert record.complete  # the recorder closed the bag
    last = record.topic(topology.STATUS)[-1][1]
    assert last.state == TestStatus.STATE_ABORTED and 'operator' in last.reason
    series = bag_series(tmp_path / 'bag')
    assert 30 <= len(series) < 201


def test_airspring_run_restarts_a_crashed_rig_and_finishes(tmp_path, reference):
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.01',
                            '--set', 'step_timeout=1', '--bag', 'bag', '--json'], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_progress(run, 30)
    rig = [p for p in children(run.pid) if '/lib/airspring_rig_sim/rig ' in cmdline(p)]
    assert len(rig) == 1
    os.kill(rig[0], signal.SIGKILL)
    stdout, stderr = run.communicate(timeout=180)
    assert run.returncode == 0, stderr
    assert 'rig exited with code -9; restarting it (1/3)' in stderr
    summary = json.loads(stdout)
    assert summary['restarts'] == {'rig': 1} and summary['final_state'] == 'DONE'
    assert summary['steps'] == 200
    assert_same_trajectory(bag_series(tmp_path / 'bag'), reference)


def follow(run, step: int = 30):
    """`airspring run`'s run directory and ROS domain (its first line); once it reports `step`,
    its further stderr lines, collected by a thread: (run_dir, domain, lines, thread)."""
    import threading

    first = run.stderr.readline()
    run_dir, domain = re.match(r'airspring: run directory (\S+), ROS domain (\d+),',
                               first).groups()
    wait_for_progress(run, step)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(run.stderr), daemon=True)
    reader.start()
    return run_dir, domain, lines, reader


def deactivate(node, executor, name: str) -> None:
    """Deactivate the active lifecycle node `name` (anyone may: a stop), then spin 1 s for
    `airspring run`'s monitor to take the transition event."""
    from lifecycle_msgs.msg import State, Transition
    from rostest import lifecycle

    transition, state = lifecycle(node, executor, name)
    assert state() == State.PRIMARY_STATE_ACTIVE
    assert transition(Transition.TRANSITION_DEACTIVATE)
    spin_until(executor, lambda: False, 1.0)


def test_a_rig_deactivated_during_the_test_comes_back_held_after_a_crash(tmp_path, reference):
    """A rig-side node that left the active state during the test (deactivated: anyone may)
    and then crashed is started again held (run.HELD, parameter autostart_held): configured
    and inactive until the operator's `airspring operator activate`, as it was before the
    crash; it used to come back active by its own autostart. Once activated the test finishes
    with the uninterrupted run's trajectory."""
    from lifecycle_msgs.msg import State
    from rostest import lifecycle, ros_node

    # (abort_timeout: the watchdog holds the test from the deactivation until the operator's
    # activate, which on a loaded machine can take longer than its default 30 s)
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.01',
                            '--set', 'step_timeout=1', '--set', 'abort_timeout=300', '--bag',
                            'bag', '--json'], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    run_dir, domain, lines, reader = follow(run)
    with ros_node('held_probe', domain) as (node, ex):
        deactivate(node, ex, 'rig')
        rig = [p for p in children(run.pid) if '/lib/airspring_rig_sim/rig ' in cmdline(p)]
        assert len(rig) == 1
        os.kill(rig[0], signal.SIGKILL)
        assert spin_until(ex, lambda: [p for p in children(run.pid) if p != rig[0] and
                                       '/lib/airspring_rig_sim/rig ' in cmdline(p)], 30.0)
        _, state = lifecycle(node, ex, 'rig')  # the new process's services
        assert spin_until(ex, lambda: any('held (autostart_held)' in line for line in
                                          (tmp_path / run_dir / 'logs' / 'rig.log')
                                          .read_text().splitlines()), 30.0)
        spin_until(ex, lambda: False, 2.0)
        assert state() == State.PRIMARY_STATE_INACTIVE  # held: not activated by itself
        assert run.poll() is None
        out = subprocess.run([AIRSPRING, 'operator', 'activate', '--node', 'rig', '--auth-file',
                              str(tmp_path / run_dir / 'test.secret')], capture_output=True,
                             text=True, timeout=60, cwd=tmp_path,
                             env={**os.environ, 'ROS_DOMAIN_ID': domain})
        assert (out.returncode, out.stdout, out.stderr) == (0, 'rig/activate: active\n', '')
    stdout = run.stdout.read()  # (stderr is the reader thread's alone)
    run.wait(timeout=180)
    reader.join(timeout=10)
    stderr = ''.join(lines)
    assert run.returncode == 0, stderr
    assert 'rig exited with code -9; restarting it (1/3)' in stderr
    assert 'rig had been deactivated during the test: it comes back held; release it with ' \
        'airspring operator activate --node rig --auth-file ' in stderr
    summary = json.loads(stdout)
    assert summary['restarts'] == {'rig': 1} and summary['final_state'] == 'DONE'
    assert_same_trajectory(bag_series(tmp_path / 'bag'), reference)
