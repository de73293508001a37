"""The stranger of issue 13: during a real `airspring run`, a separate process on the test's ROS
domain publishes a DisplacementCommand for a future step with a 90 mm stroke, one for the awaited
step with a forged tag, and a 1.5 MPa set-point; then answers of its own for the awaited step,
before the rig's: a ReactionMeasurement of 40 kN at 90 mm without a tag, a PressureMeasurement
with a forged tag, and a 40 kN specimen force to the rig with a forged tag. Nothing moves and nothing is computed from them: the recorded stroke never
leaves the integrator's path, the refused messages are counted and reported, the LimitEvents
name the nodes that refused them, and the report uses only the integrator's commands and the
rig side's answers.
"""

import json
import os
import pathlib
import select
import subprocess
import sys

import numpy as np
import pytest
from airspring_msgs.msg import LimitEvent

from airspring_integrator import config, run as runmod
from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import die_with_parent
from test_graph import airspring

CASE = 'paper-step-10kN'
STEPS = 200
HELPER = pathlib.Path(__file__).parent / 'helpers' / 'stranger.py'


def start_stranger(*args):
    """The stranger in a process of its own, its node and endpoints up (its 'ready' line read)
    before the caller starts the run it is to strike: its start-up is then no race with the run."""
    # (preexec_fn: it ends with this process, also when pytest-timeout ends the run)
    stranger = subprocess.Popen([sys.executable, str(HELPER), *args], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, env=dict(os.environ),
                                preexec_fn=die_with_parent)
    readable, _, _ = select.select([stranger.stdout], [], [], 60.0)
    ready = stranger.stdout.readline() if readable else ''
    if json.loads(ready or 'null') != {'ready': True}:
        stranger.kill()
        out, err = stranger.communicate()
        pytest.fail(f'the stranger did not come up: {ready!r} {out!r} {err[-2000:]!r}')
    return stranger


def finish_stranger(stranger):
    """What the stranger sent (its JSON line), once the run is over; a failure names what it saw
    if it could not strike."""
    try:
        out, err = stranger.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        stranger.kill()
        out, err = stranger.communicate()
        pytest.fail(f'the stranger did not finish within 60 s of the run: {out!r} {err[-2000:]!r}')
    assert stranger.returncode == 0, (out, err[-2000:])
    return json.loads(out)


@pytest.fixture(scope='module')
def stranger_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('stranger')
    sim = json.loads(airspring('simulate', '--case', CASE, '--json', cwd=tmp).stdout)
    # 20 ms per reaction: the test lasts several seconds, long enough to be joined mid-run.
    params = config.test_parameters(CASE, extra={'delay': 0.02})
    stranger = start_stranger('50')
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        # The run on this session's domain, where the stranger is.
        summary = runmod.run(params, bag=str(tmp / 'bag'), quiet=True,
                             extra_env={'ROS_DOMAIN_ID': os.environ['ROS_DOMAIN_ID']})
        sent = finish_stranger(stranger)
    finally:
        os.chdir(cwd)
        if stranger.poll() is None:
            stranger.kill()
            stranger.wait()
    return summary, sent, sim, tmp / 'bag'


def test_the_stroke_never_leaves_the_integrators_path(stranger_run):
    summary, sent, sim, bag = stranger_run
    assert 50 <= sent['at_step'] < STEPS  # it struck mid-run
    assert summary['exit_code'] == 0 and summary['final_state'] == 'DONE'
    rec = bag_series(bag)
    assert list(rec.step) == list(range(STEPS + 1))
    # The path of `airspring simulate`, within the few um the regulator's 1 Pa settling band
    # makes (the stranger's stroke is 90 mm).
    np.testing.assert_allclose(rec.stroke_command, sim['series']['u'], rtol=0, atol=1e-5)
    assert np.max(np.abs(np.diff(rec.stroke_command))) <= 0.01  # max_stroke_increment
    # What the actuator actually held, step by step: one move per step, the commanded one.
    held = read_bag(bag).topic('specimen/stroke')
    assert [int(m.step) for _, m in held] == list(range(STEPS + 1))
    np.testing.assert_allclose([m.stroke for _, m in held], rec.stroke_command, atol=1e-12)
    peak = max(m.stroke for _, m in held)
    assert peak == pytest.approx(max(sim['series']['u']), abs=1e-5) and peak < 0.09
    print(f'\nstranger at step {sent["at_step"]}: sent {sent["sent"]}; held stroke '
          f'{min(m.stroke for _, m in held) * 1e3:.4f}..{max(m.stroke for _, m in held) * 1e3:.4f}'
          f' mm; largest step {np.max(np.abs(np.diff(rec.stroke_command))) * 1e3:.4f} mm')


def test_refused_messages_are_counted_reported_and_recorded_apart(stranger_run):
    summary, sent, sim, bag = stranger_run
    record = read_bag(bag)
    # Two commands and a specimen force to the rig, one set-point to the pressure controller, a
    # reaction and a pressure measurement to the integrator, and that pressure to the bellows
    # (it takes the controller's, specimen_gas=imposed), each refused once.
    assert summary['rejected_messages'] == 7
    assert summary['rejected_recorded'] == 6
    events = [m for _, m in record.topic('limit_event')]
    assert sorted((e.node, e.limit, e.action) for e in events) == [
        ('bellows', 'authentication', LimitEvent.ACTION_REPORT),
        ('integrator', 'authentication', LimitEvent.ACTION_REPORT),
        ('integrator', 'authentication', LimitEvent.ACTION_REPORT),
        ('pressure_controller', 'authentication', LimitEvent.ACTION_REPORT),
        ('rig', 'authentication', LimitEvent.ACTION_REPORT),
        ('rig', 'authentication', LimitEvent.ACTION_REPORT),
        ('rig', 'authentication', LimitEvent.ACTION_REPORT)]
    reasons = sorted(e.reason for e in events)
    assert any('unauthenticated' in r for r in reasons) and any('bad tag' in r for r in reasons)
    step = sent['at_step'] + 1
    assert [r for r in reasons if r.startswith('integrator')] == [
        f'integrator: PressureMeasurement for step {step} refused: bad tag',
        f'integrator: ReactionMeasurement for step {step} refused: no test id (unauthenticated)']
    assert f'bellows: PressureMeasurement for step {step} refused: bad tag' in reasons
    assert f'rig: ReactionMeasurement for step {step} refused: bad tag' in reasons
    # The recorder kept them, apart from the integrator's commands.
    rejected = record.topic('/displacement_command_rejected')
    assert sorted(int(m.step) for _, m in rejected) == sorted(
        s for t, s in sent['sent'] if t == 'displacement_command')
    assert [m.stroke for _, m in rejected] == [0.09, 0.09]
    assert len(record.topic('/pressure_setpoint_rejected')) == 1
    assert all(m.stroke != 0.09 for _, m in record.topic('/displacement_command'))
    # ... and the answers: only the rig side's are on the answer topics, one a step.
    assert [(int(m.step), m.force) for _, m in record.topic('/reaction_rejected')] == \
        [(step, 40000.0)]
    assert [(int(m.step), m.pressure_gauge) for _, m in record.topic('/pressure_rejected')] == \
        [(step, 9.0e5)]
    assert [(int(m.step), m.force) for _, m in record.topic('/specimen/force_rejected')] == \
        [(step, 40000.0)]
    for topic in ('/reaction', '/pressure', '/specimen/force'):
        answers = record.topic(topic)
        assert [int(m.step) for _, m in answers] == list(range(STEPS + 1)), topic
        assert all(m.test_id == summary['test_id'] for _, m in answers), topic
    # The load cell's force above its reading at rest is `airspring simulate`'s restoring force
    # (within 1.5 N here: the regulator's settling band), where a taken 40 kN would be 16 kN off.
    force = np.array([m.force for _, m in record.topic('/reaction')])
    np.testing.assert_allclose(force - force[0], sim['series']['r'], rtol=0, atol=10.0)
    # The integrator's test id, from the secret file of the run directory.
    assert summary['test_id'] == json.loads(
        (bag.parent / summary['run_dir'] / 'test.secret').read_text())['test_id']
    assert all(m.test_id == summary['test_id'] for _, m in record.topic('/displacement_command'))
    # The operator's status says so too.
    assert record.topic('status')[-1][1].rejected_messages == 7
    print(f'\nrejected_messages {summary["rejected_messages"]}, recorded apart '
          f'{summary["rejected_recorded"]}: {summary["limit_events"]}')


def test_the_report_uses_only_the_integrators_commands(stranger_run):
    summary, _, sim, _ = stranger_run
    for key in ('peak_displacement', 'time_of_peak', 'k_max', 'k_min', 'peak_force'):
        assert summary[key] == pytest.approx(sim[key], rel=1e-4), key
    assert summary['steps'] == STEPS
