"""`airspring run --compose`: the integrator and the sim nodes in one process.

The same test run twice, once as separate processes and once composed, records the same
trajectory bit for bit (the sim is deterministic) and the same topics with the same message
counts: the specimen's stroke and force still reach the bag though the nodes exchange them
in-process. A stranger's commands reach nothing in the composed process (the recorder records
them as rejected), and Ctrl-C of a composed run exits 130 with nothing left running.
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from airspring_msgs.msg import LimitEvent

from airspring_core.states import TestState
from airspring_integrator import config, run as runmod
from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import die_with_parent
from test_failures import AIRSPRING, alive, descendants
from test_stranger import HELPER, finish_stranger, start_stranger

LISTENER = HELPER.parent / 'listener.py'

CASE = 'paper-step-10kN'
STEPS = 300
SERIES = ('step', 't', 'stroke_command', 'stroke', 'force', 'pressure_setpoint', 'pressure',
          'state')


def _run(tmp, name, compose, extra=None, env=None):
    params = config.test_parameters(CASE, extra={'duration': STEPS * 1e-3, **(extra or {})})
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        return runmod.run(params, bag=str(tmp / name), quiet=True, compose=compose,
                          extra_env=env)
    finally:
        os.chdir(cwd)


@pytest.fixture(scope='module')
def both(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('compose')
    noise_free = {'lvdt_noise': 0.0, 'load_cell_noise': 0.0}
    separate = _run(tmp, 'separate', False, noise_free)
    composed = _run(tmp, 'composed', True, noise_free)
    return separate, composed, tmp


def test_composed_run_records_the_separate_runs_trajectory_bit_for_bit(both):
    separate, composed, tmp = both
    for summary in (separate, composed):
        assert summary['exit_code'] == 0 and summary['final_state'] == 'DONE', summary['reason']
        assert summary['steps'] == STEPS and summary['ignored_messages'] == 0
    a, b = bag_series(tmp / 'separate'), bag_series(tmp / 'composed')
    assert list(b.step) == list(range(STEPS + 1))
    for name in SERIES:
        assert np.array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name))), name
    # The force varies: the comparison is not of two constants (the 10 kN step rings).
    assert np.ptp(np.asarray(b.force)) > 5e3
    for key in ('peak_displacement', 'time_of_peak', 'peak_force', 'k_min', 'k_max'):
        assert composed[key] == separate[key], key
    print(f'\nsteps/s: separate {separate["steps_per_second"]:.0f}, '
          f'composed {composed["steps_per_second"]:.0f}')


def test_composed_run_records_the_same_topics_and_message_counts(both):
    _, _, tmp = both
    a, b = read_bag(tmp / 'separate'), read_bag(tmp / 'composed')
    # The status is also published once a second while the integrator waits for its peers,
    # which depends on how long they take to start: compare it from the first step on.
    def counts(record):
        return {t: len(m) for t, m in record.topics.items() if t != '/status'}

    assert counts(b) == counts(a), (counts(a), counts(b))
    assert {t: n for t, n in counts(b).items() if t != '/test_parameters'} == {
        f'/{t}': STEPS + 1 for t in ('pressure_setpoint', 'pressure', 'displacement_command',
                                     'specimen/stroke', 'specimen/force', 'reaction')}

    def steps(record):
        return [(int(m.step), int(m.state)) for _, m in record.topic('status')
                if m.state != TestState.IDLE]

    assert steps(b) == steps(a) and len(steps(b)) > STEPS
    # Every step's specimen exchange is in the bag, once, with the exchanged values.
    for topic, field in (('specimen/stroke', 'stroke'), ('specimen/force', 'force')):
        got = [(int(m.step), getattr(m, field)) for _, m in b.topic(topic)]
        assert [s for s, _ in got] == list(range(STEPS + 1)), topic
        assert got == [(int(m.step), getattr(m, field)) for _, m in a.topic(topic)], topic
    print(f'\n{sum(counts(b).values())} messages on {len(counts(b))} topics besides the '
          f'status in both bags; {len(steps(b))} step statuses')


def test_a_strangers_commands_reach_nothing_in_the_composed_process(tmp_path):
    """The composed rig and pressure controller take their commands from the integrator beside
    them, in-process: they have no DDS subscription to the command topics, so a stranger's
    commands reach neither (no refusal to report), and the integrator takes its answers from
    the nodes beside it, and the rig its specimen's force from the bellows beside it; the
    recorder beside them keeps its DDS subscriptions and records all six as rejected, and the actuator held the integrator's strokes only."""
    # The stranger waits for 2 readers of its commands (the recorder and its own sniffer) and 1
    # of its set-points and of its answers (the recorder): the composed nodes are none of them
    # (the integrator takes its answers from the nodes beside it, in-process, and the rig its
    # specimen's force).
    stranger = start_stranger('50', '2', '1', '1', '1')
    try:
        # 20 ms per reaction: long enough for the stranger to join mid-run.
        summary = _run(tmp_path, 'bag', True, {'delay': 0.02, 'duration': 0.2},
                       env={'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']})
        sent = finish_stranger(stranger)
    finally:
        if stranger.poll() is None:
            stranger.kill()
            stranger.wait()
    assert summary['exit_code'] == 0 and summary['final_state'] == 'DONE', summary['reason']
    assert summary['rejected_messages'] == 0 and summary['rejected_recorded'] == 6
    record = read_bag(tmp_path / 'bag')
    assert record.topic('limit_event') == []
    rejected = sorted((t, int(m.step)) for t in ('displacement_command', 'pressure_setpoint',
                                                 'reaction', 'pressure', 'specimen/force')
                      for _, m in record.topic(f'/{t}_rejected'))
    assert rejected == sorted((t, s) for t, s in sent['sent'])
    # The actuator held one stroke per step, the integrator's; never the stranger's 90 mm.
    held = record.topic('specimen/stroke')
    assert [int(m.step) for _, m in held] == list(range(201))
    assert max(m.stroke for _, m in held) < 0.09 - 0.005  # the 10 kN step peaks at 79 mm
    commanded = [m.stroke for _, m in record.topic('/displacement_command')]
    np.testing.assert_allclose([m.stroke for _, m in held], commanded, rtol=0, atol=1e-12)
    print(f'\nstranger at step {sent["at_step"]}: {summary["rejected_recorded"]} recorded as '
          'rejected, none heard by the composed nodes')


def test_a_reader_in_another_process_gets_every_message_and_the_bag_each_once(tmp_path):
    """With the recorder in the composed process, what no other process reads is recorded
    in-process and never written to DDS; once another process reads a topic, its messages go
    through DDS, and the recorder takes them from there. Either way the bag holds each
    message once, and the other reader gets every message from its joining on, the same."""
    topics = ('displacement_command', 'specimen/stroke', 'reaction')
    listener = subprocess.Popen([sys.executable, str(LISTENER), str(tmp_path / 'heard.json'),
                                 *topics], stdout=subprocess.PIPE, text=True,
                                env=dict(os.environ), preexec_fn=die_with_parent)
    try:
        assert listener.stdout.readline().strip() == 'ready'
        # 1,000 steps of 5 ms or more: discovery matches the listener (in up to about 2 s)
        # well before the last. (At 2 ms the rig's delayed answer was published twice now
        # and then: steps 1 and 2 twice in the bag and at the listener, before
        # lifecycle.one_shot fired only once.)
        n = 1000
        summary = _run(tmp_path, 'bag', True, {'delay': 0.005, 'duration': n * 1e-3},
                       env={'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']})
        time.sleep(0.5)
        listener.send_signal(signal.SIGTERM)
        listener.wait(timeout=30)
    finally:
        if listener.poll() is None:
            listener.kill()
            listener.wait()
    assert summary['exit_code'] == 0 and summary['final_state'] == 'DONE', summary['reason']
    heard = json.loads((tmp_path / 'heard.json').read_text())
    record = read_bag(tmp_path / 'bag')
    for topic, field in zip(topics, ('stroke', 'stroke', 'force')):
        bag = [[int(m.step), getattr(m, field)] for _, m in record.topic(f'/{topic}')]
        assert [s for s, _ in bag] == list(range(n + 1)), topic  # each once, in order
        got = [[step, fields[field]] for step, fields in heard[topic]]
        assert len(got) > n // 2, (topic, len(got))  # the listener heard most of the test
        assert got == bag[len(bag) - len(got):], topic  # and from its joining on, all of it


def test_ctrl_c_of_a_composed_run_exits_130_and_stops_everything(tmp_path):
    run = subprocess.Popen([AIRSPRING, 'run', '--compose', '--case', CASE, '--set',
                            'delay=0.02', '--bag', 'bag'], cwd=tmp_path, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    seen, lines = set(), []
    for line in run.stderr:
        lines.append(line)
        seen |= descendants(run.pid)
        words = line.split()
        if words[:1] == ['RUNNING'] and int(words[2].split('/')[0]) >= 20:
            break
    seen |= descendants(run.pid)
    run.send_signal(signal.SIGINT)
    _, rest = run.communicate(timeout=120)
    stderr = ''.join(lines) + rest
    time.sleep(0.5)
    assert run.returncode == 130, stderr
    assert 'Traceback' not in stderr and 'KeyboardInterrupt' not in stderr, stderr
    # the one composed process (recorder, integrator, rig, bellows, pressure controller)
    assert len(seen) == 1, seen
    assert [p for p in seen if alive(p)] == []
    assert read_bag(tmp_path / 'bag').complete


def test_compose_of_a_backend_without_a_composed_process_is_refused(tmp_path):
    (tmp_path / 'x').mkdir()  # a bag to replay: the refusal is the backend's, not the bag's
    out = subprocess.run([AIRSPRING, 'run', '--compose', '--backend', 'replay', '--bag', 'x',
                          '--case', CASE], capture_output=True, text=True, cwd=tmp_path,
                         timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        'airspring: error: --compose runs the nodes of the sim and hw backends in one process; '
        'the replay backend has none']
    assert not (tmp_path / 'runs').exists()


def test_status_thinning_lets_every_change_and_one_status_per_period_through():
    """With the recorder in the composed process, the statuses that go to DDS (for a monitor
    in another process): each change of state or reason at once, else one per 20 ms."""
    from types import SimpleNamespace as S
    from airspring_integrator.composed import StatusThinning

    now = [0]
    due = StatusThinning(20, clock=lambda: now[0])  # a clock in ms, exact
    sent = []
    # 1 s of a 1 kHz test: RUNNING, a hold at 0.5 s, RUNNING again at 0.6 s, DONE at the end
    for n in range(1000):
        now[0] = n
        state, reason = (3, 'watchdog') if 500 <= n < 600 else (1, '')
        if n == 999:
            state = 5
        if due(S(state=state, reason=reason)):
            sent.append((n, state))
    # 50 a second while nothing changes; every change on its own step
    assert [n for n, _ in sent][:4] == [0, 20, 40, 60]
    assert (500, 3) in sent and (600, 1) in sent and sent[-1] == (999, 5)
    assert len(sent) == 51
