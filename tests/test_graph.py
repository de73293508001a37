"""The pseudo-dynamic test as a graph of real processes over real DDS, recorded to bags."""

import json
import math
import re
import subprocess
import time

import numpy as np
import pytest
from airspring_msgs.msg import PressureMeasurement, ReactionMeasurement, TestStatus

from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import executable
from airspring_core import topology
from airspring_ros import qos
from graphs import SIM_NODES, graph
from rostest import match_reports, matched, spin_until, status_probe

CASE = 'paper-step-10kN'
STEPS = 200
SUMMARY = ('peak_displacement', 'time_of_peak', 'period', 'peak_force', 'k_min', 'k_max',
           'steps')
# README: the run agrees with `airspring simulate` to 1.1e-5 (measured 1.06e-5 in the peak, 9.9e-6
# in the peak force, 1.7e-6 in the time of peak, 2.9e-7 in the period; the regulator's 1 Pa band).
CLAIMED = 1.1e-5


def airspring(*args, cwd, timeout=180):
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), *args],
                         capture_output=True, text=True, timeout=timeout, cwd=cwd)
    return out


@pytest.fixture(scope='module')
def sim_run(tmp_path_factory):
    """One `airspring run` of the paper case on the noise-free sim rig, and the simulation."""
    cwd = tmp_path_factory.mktemp('run')
    out = airspring('run', '--case', CASE, '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    run = json.loads(out.stdout)
    out = airspring('simulate', '--case', CASE, '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    sim = json.loads(out.stdout)
    return cwd, run, sim


WATCHDOG = re.compile(r'watchdog: no measurement for step (\d+)')


def watchdog_repeats(record) -> tuple:
    """The steps the integrator held and re-sent on its watchdog (its status reasons say so),
    and how many duplicate measurements those re-sends drew (the integrator ignores them)."""
    held = {int(m.group(1)) for _, s in record.topic(topology.STATUS)
            if (m := WATCHDOG.search(s.reason))}
    extra = 0
    for topic in (topology.REACTION, topology.PRESSURE):
        steps = [int(m.step) for _, m in record.topic(topic)]
        extra += len(steps) - len(set(steps))
    return held, extra


def test_run_agrees_with_simulate_to_the_claimed_tolerance(sim_run):
    cwd, run, sim = sim_run
    for key in ('peak_displacement', 'time_of_peak', 'period', 'peak_force'):
        assert run[key] == pytest.approx(sim[key], rel=CLAIMED), key
    # Noise off, the only difference is the regulator's 1 Pa settling band.
    assert run['peak_displacement'] == pytest.approx(sim['peak_displacement'], rel=CLAIMED)
    assert run['steps'] == sim['steps'] == STEPS
    # --json: the keys of `airspring simulate`, plus those of a run.
    assert set(sim) <= set(run) and {'bag', 'steps_per_second', 'ignored_messages'} <= set(run)
    assert len(run['series']['u']) == STEPS + 1
    assert run['series']['u'][STEPS] == pytest.approx(sim['series']['u'][STEPS], rel=1e-3)
    # No message is ignored, except the duplicate answers a watchdog re-send draws (a loaded
    # machine's slow start): each one is accounted for by a hold the bag records.
    held, extra = watchdog_repeats(read_bag(cwd / run['bag']))
    assert run['ignored_messages'] == extra and (extra == 0 or held), (held, extra)
    assert run['complete'] is True and run['final_state'] == 'DONE'
    assert run['steps_per_second'] > 0


def test_run_writes_bag_plot_and_summary(sim_run):
    cwd, run, _ = sim_run
    bag = cwd / run['bag']
    run_dir = bag.parent
    assert (bag / 'metadata.yaml').is_file()
    assert (run_dir / 'report.png').stat().st_size > 10_000
    saved = json.loads((run_dir / 'summary.json').read_text())
    assert saved['peak_displacement'] == run['peak_displacement']
    assert 'series' not in saved


def test_no_plot_leaves_out_report_png_and_nothing_else(sim_run, tmp_path):
    """`airspring run --no-plot` (composed here) writes no report.png; its summary is the
    module's run's, figure for figure (the sim is deterministic), and `airspring report
    BAG --plot` draws the PNG afterwards from the bag."""
    _, run, _ = sim_run
    out = airspring('run', '--case', CASE, '--compose', '--no-plot', '--json', cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    quick = json.loads(out.stdout)
    run_dir = tmp_path / quick['run_dir']
    assert not (run_dir / 'report.png').exists()
    assert json.loads((run_dir / 'summary.json').read_text())['final_state'] == 'DONE'
    keys = ('peak_displacement', 'time_of_peak', 'period', 'peak_force', 'k_min', 'k_max',
            'steps', 'final_state', 'complete', 'rejected_messages')
    assert {k: quick[k] for k in keys} == {k: run[k] for k in keys}
    later = airspring('report', str(tmp_path / quick['bag']), '--json', '--plot',
                      str(tmp_path / 'later.png'), cwd=tmp_path)
    assert later.returncode == 0, later.stderr
    assert {k: json.loads(later.stdout)[k] for k in keys} == {k: quick[k] for k in keys}
    assert (tmp_path / 'later.png').stat().st_size > 10_000


def test_bag_holds_every_step_once_in_order(sim_run):
    cwd, run, _ = sim_run
    record = read_bag(cwd / run['bag'])
    held, _ = watchdog_repeats(record)
    for topic in (topology.DISPLACEMENT_COMMAND, topology.PRESSURE_SETPOINT, topology.REACTION,
                  topology.PRESSURE, topology.SPECIMEN_STROKE, topology.SPECIMEN_FORCE):
        first = {}
        steps = []
        for _, m in record.topic(topic):
            fields = tuple(getattr(m, f, None) for f in ('stroke', 'force', 'pressure_gauge'))
            if int(m.step) in first:  # only a watchdog re-send, of the same message
                assert int(m.step) in held and first[int(m.step)] == fields, (topic, m.step)
                continue
            first[int(m.step)] = fields
            steps.append(int(m.step))
        assert steps == list(range(STEPS + 1)), topic
    status = [(int(m.step), int(m.state)) for _, m in record.topic(topology.STATUS)]
    running = [s for s, state in status if state == TestStatus.STATE_RUNNING and s > 0]
    assert sorted(set(running)) == list(range(1, STEPS))
    assert status[-1] == (STEPS, TestStatus.STATE_DONE)
    params = record.parameters
    assert params['case'] == CASE and params['mass'] == 50.0 and 'software_version' in params


def test_the_integrator_ends_once_the_recorder_has_committed_its_final_statuses(sim_run):
    """The integrator publishes DONE twice (after the last step, and as it finishes) and ends
    when recorder/final announces the stamp of the second, committed: not on the FINAL_WAIT
    fallback, which logs a warning (waiting for DDS acknowledgements instead cost about 3 s per
    test: Fast DDS's reliable readers acknowledge with its periodic heartbeat)."""
    cwd, run, _ = sim_run
    record = read_bag(cwd / run['bag'])
    done = [int(m.step) for _, m in record.topic(topology.STATUS)
            if m.state == TestStatus.STATE_DONE]
    assert done == [STEPS, STEPS]
    log = (cwd / run['run_dir'] / 'logs' / 'integrator.log').read_text()
    assert 'has not reported the final status committed' not in log
    assert f'test DONE: {STEPS} steps done' in log


def test_report_from_the_bag_equals_the_committed_states_and_simulate(sim_run):
    """The report is rebuilt from the bag alone: its series must be the integrator's committed
    states (the status messages the bag holds, one per step) and its figures those of the
    independent Newmark solution at the README's tolerance."""
    cwd, run, sim = sim_run
    out = airspring('report', run['bag'], '--json', '--plot', 'again.png', cwd=cwd)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    committed = {}
    for _, m in read_bag(cwd / run['bag']).topic(topology.STATUS):
        if m.state in (TestStatus.STATE_RUNNING, TestStatus.STATE_DONE):
            committed[int(m.step)] = (m.time, m.stroke, m.force)  # the last status of each step
    assert sorted(committed) == list(range(STEPS + 1))
    t, u, f = (np.array([committed[i][j] for i in range(STEPS + 1)]) for j in range(3))
    assert len(rep['series']['u']) == STEPS + 1 and rep['steps'] == STEPS
    np.testing.assert_allclose(rep['series']['t'], t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rep['series']['u'], u, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rep['series']['r'], f - f[0], rtol=0, atol=1e-9)
    for key in ('peak_displacement', 'time_of_peak', 'period', 'peak_force'):
        assert rep[key] == pytest.approx(sim[key], rel=CLAIMED), key
    assert rep['final_state'] == 'DONE' and rep['complete'] is True
    assert rep['ignored_messages'] == run['ignored_messages']  # (0, or the watchdog's repeats)
    assert (cwd / 'again.png').is_file()


def test_run_with_noise_stays_within_what_the_noise_explains(sim_run, tmp_path):
    _, run, sim = sim_run
    out = airspring('run', '--case', CASE, '--json', '--set', 'load_cell_noise=20',
                    '--set', 'lvdt_resolution=5e-6', '--set', 'seed=3', cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    noisy = json.loads(out.stdout)
    # 20 N of load-cell noise against ~24 kN of dynamic force is 0.1 % a sample; with seed 3 it
    # moves the peak by +0.29 % and the period by -0.084 % (seed 4: -0.074 %, +0.017 %). The
    # bounds are the effect size with margin, and the effect must stand well clear of the
    # noise-free difference (1.06e-5): at least ten times it.
    assert noisy['peak_displacement'] == pytest.approx(sim['peak_displacement'], rel=5e-3)
    assert noisy['period'] == pytest.approx(sim['period'], rel=2e-3)
    effect = abs(noisy['peak_displacement'] / sim['peak_displacement'] - 1)
    assert effect > 10 * abs(run['peak_displacement'] / sim['peak_displacement'] - 1)
    assert effect > 1e-4


def test_bag_path_is_refused_when_it_exists(tmp_path):
    (tmp_path / 'taken').mkdir()
    out = airspring('run', '--case', CASE, '--bag', 'taken', cwd=tmp_path)
    assert out.returncode == 2
    assert 'taken already exists' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def committed_strokes(bag):
    s = bag_series(bag)
    return s.step, s.stroke_command


def test_pause_and_resume_gives_the_uninterrupted_result(sim_run, tmp_path):
    """A test paused at step 50 and resumed by `airspring operator resume` with the test's
    secret gives the record of an uninterrupted run. Before that, a stranger's resume (no tag)
    and one tagged for start_test are refused and the test stays paused; after it, the same
    request as the operator's, signed before it, is refused as replayed. Each refusal is
    counted in rejected_messages."""
    from airspring_core import auth
    from airspring_integrator import operator_requests as ops

    cwd, run, _ = sim_run
    ref_steps, ref_u = committed_strokes(cwd / run['bag'])
    secret = tmp_path / 'test.secret'
    auth.write_credentials(secret, auth.new_credentials())
    signer = auth.Signer(auth.read_credentials(secret))
    with graph(tmp_path, CASE, {'pause_at_step': 50, 'auth_file': str(secret)}) as procs:
        with status_probe() as (node, executor, status):
            assert spin_until(executor, lambda: any(
                m.state == TestStatus.STATE_PAUSED for m in status), 60.0)
            paused = [m for m in status if m.state == TestStatus.STATE_PAUSED][-1]
            assert paused.step == 50
            # Paused means paused: nothing moves for 1.5 s.
            n = len(status)
            spin_until(executor, lambda: False, 1.5)
            assert all(m.step == 50 for m in status[n:])
            client = node.create_client(ops.service_type('resume_test'), 'resume_test')
            assert client.wait_for_service(timeout_sec=10.0)

            def call(request):
                future = client.call_async(request)
                assert spin_until(executor, future.done, 10.0)
                return future.result()

            for request, why in ((ops.request('resume_test', '/resume_test'),
                                  'no test id (unauthenticated)'),
                                 (ops.request('resume_test', '/start_test', signer), 'bad tag')):
                answer = call(request)
                assert (answer.success, answer.message) == (
                    False, f'integrator: resume_test refused: {why}')
            early = ops.request('resume_test', '/resume_test', signer)  # (signed, kept back)
            spin_until(executor, lambda: False, 0.5)
            assert (status[-1].state, status[-1].step, status[-1].rejected_messages) == (
                TestStatus.STATE_PAUSED, 50, 2)
            out = airspring('operator', 'resume', '--auth-file', str(secret), cwd=tmp_path,
                            timeout=60)
            assert (out.returncode, out.stdout, out.stderr) == (
                0, 'resume_test: test is RUNNING\n', '')
            answer = call(early)
            assert not answer.success and answer.message.endswith('(a replayed request)')
            assert spin_until(executor, lambda: status[-1].state == TestStatus.STATE_DONE, 60.0)
            assert status[-1].rejected_messages == 3
        assert procs['integrator'].wait(timeout=30) == 0
    steps, u = committed_strokes(tmp_path / 'bag')
    np.testing.assert_array_equal(steps, ref_steps)
    np.testing.assert_array_equal(u, ref_u)


def test_a_hold_names_the_answers_refused_when_the_rig_side_lacks_the_secret(tmp_path):
    """The integrator and the recorder have the test's secret; the sim rig, bellows and pressure
    controller were started without it (`auth_file` empty): they obey the commands and answer
    untagged, and the integrator refuses every answer. Its watchdog holds at step 0 and aborts
    after `abort_timeout`; the hold and the abort name the refused answer, where they said only
    "no measurement for step 0"."""
    from airspring_core import auth

    secret = tmp_path / 'test.secret'
    auth.write_credentials(secret, auth.new_credentials())
    without = ('-p', "auth_file:=''")
    with graph(tmp_path, CASE, {'auth_file': str(secret), 'step_timeout': 0.5,
                                'abort_timeout': 4.0},
               node_args={exe: without for _, exe in SIM_NODES}) as procs:
        with status_probe() as (node, executor, status):
            assert spin_until(executor, lambda: status and status[-1].state
                              == TestStatus.STATE_ABORTED, 60.0), [m.reason for m in status]
            holding = [m.reason for m in status if m.state == TestStatus.STATE_HOLDING]
            final = status[-1]
        assert procs['integrator'].wait(timeout=30) == 1
    assert 'no auth_file' in (tmp_path / 'rig.log').read_text()
    refused = ' (the last one refused: integrator: '
    assert holding and holding[0].startswith('watchdog: no measurement for step 0' + refused)
    assert holding[0].endswith(' for step 0 refused: no test id (unauthenticated)) in '
                               f'{holding[0].rsplit(" in ", 1)[1]}')
    assert 'Measurement for step 0 refused: no test id' in holding[0]
    assert final.reason.startswith('watchdog: no measurement for step 0' + refused)
    assert final.step == 0 and final.rejected_messages >= 2


def test_stale_duplicate_and_nan_messages_are_ignored_and_counted(tmp_path):
    sets = {'duration': 0.02, 'delay': 0.3}

    def trajectory(inject):
        sub = tmp_path / ('inject' if inject else 'clean')
        sub.mkdir()
        with graph(sub, CASE, sets) as procs:
            with status_probe() as (node, executor, status):
                reaction = node.create_publisher(ReactionMeasurement, topology.REACTION,
                                                 qos(topology.STEP_QOS))
                pressure = node.create_publisher(PressureMeasurement, topology.PRESSURE,
                                                 qos(topology.STEP_QOS))
                reports = match_reports(node)
                assert spin_until(executor, lambda: any(m.step >= 5 for m in status), 60.0)
                if inject:
                    # Both ends matched: these writers reach every reader the rig side's do,
                    # and the integrator's readers count them (by its own report).
                    assert spin_until(executor, lambda: all(
                        pub.get_subscription_count() >= matched(reports, owner, '/' + topic) > 0
                        and matched(reports, 'integrator', '/' + topic, 'subscribes') >= 2
                        for pub, owner, topic in (
                            (reaction, 'rig', topology.REACTION),
                            (pressure, 'pressure_controller', topology.PRESSURE))), 30.0), \
                        reports
                    # Awaiting step n + 1 (its reaction is delayed 0.3 s by the rig): a stale
                    # and a duplicate step, a future step, NaN for the awaited step.
                    n = status[-1].step
                    reaction.publish(ReactionMeasurement(step=n - 1, stroke=0.0, force=1e6))
                    reaction.publish(ReactionMeasurement(step=n, stroke=0.0, force=1e6))
                    reaction.publish(ReactionMeasurement(step=99, stroke=0.0, force=1e6))
                    reaction.publish(ReactionMeasurement(step=n + 1, stroke=0.0,
                                                         force=math.nan))
                    pressure.publish(PressureMeasurement(step=n + 1, pressure_gauge=math.inf))
                assert spin_until(executor, lambda: status and status[-1].state
                                  == TestStatus.STATE_DONE, 60.0)
                final = status[-1]
            assert procs['integrator'].wait(timeout=30) == 0
        return final, bag_series(sub / 'bag')

    clean_final, clean = trajectory(False)
    final, injected = trajectory(True)
    assert clean_final.ignored_messages == 0
    assert final.ignored_messages == 5
    np.testing.assert_array_equal(injected.stroke_command, clean.stroke_command)
    np.testing.assert_array_equal(injected.force, clean.force)


def test_killed_integrator_leaves_a_readable_bag_up_to_the_last_step(sim_run, tmp_path):
    cwd, run, _ = sim_run
    ref_steps, ref_u = committed_strokes(cwd / run['bag'])
    with graph(tmp_path, CASE, {'delay': 0.01}) as procs:
        with status_probe() as (node, executor, status):
            assert spin_until(executor, lambda: status and status[-1].step >= 80, 60.0)
            procs['integrator'].kill()
            last = status[-1].step
    s = bag_series(tmp_path / 'bag')
    # The status in flight when the integrator died may not have reached the recorder.
    assert s.step[-1] >= last - 1 and last >= 80
    np.testing.assert_array_equal(s.step, np.arange(s.step[-1] + 1))
    np.testing.assert_array_equal(s.stroke_command, ref_u[:s.step.size])
    assert np.isfinite(s.force).all()


def test_replay_backend_reproduces_the_recorded_trajectory(sim_run):
    cwd, run, _ = sim_run
    out = airspring('run', '--case', CASE, '--backend', 'replay', '--bag', run['bag'], '--json',
                    cwd=cwd)
    assert out.returncode == 0, out.stderr
    again = json.loads(out.stdout)
    ref_steps, ref_u = committed_strokes(cwd / run['bag'])
    steps, u = committed_strokes(cwd / again['bag'])
    np.testing.assert_array_equal(steps, ref_steps)
    np.testing.assert_allclose(u, ref_u, rtol=0, atol=1e-15)
    # And with another virtual mass, the recorded specimen gives the simulated answer.
    out = airspring('run', '--case', CASE, '--backend', 'replay', '--bag', run['bag'], '--json',
                    '--set', 'mass=60', cwd=cwd)
    heavier = json.loads(out.stdout)
    sim = json.loads(airspring('simulate', '--case', CASE, '--set', 'mass=60', '--json',
                               cwd=cwd).stdout)
    assert heavier['period'] == pytest.approx(sim['period'], rel=5e-3)
    assert heavier['period'] > run['period'] * 1.05


# rosbag2's sqlite3 layout, field by field, as rosbag2_storage_sqlite3/sqlite_storage.cpp
# (SqliteStorage::initialize, schema version 4) creates it: (column, type, NOT NULL, primary key).
# `ros2 bag` itself was not run here (no rosbag2 on this machine): this is the published layout.
ROSBAG2_SQLITE = {
    'schema': [('schema_version', 'INTEGER', 0, 1), ('ros_distro', 'TEXT', 1, 0)],
    'metadata': [('id', 'INTEGER', 0, 1), ('metadata_version', 'INTEGER', 1, 0),
                 ('metadata', 'TEXT', 1, 0)],
    'topics': [('id', 'INTEGER', 0, 1), ('name', 'TEXT', 1, 0), ('type', 'TEXT', 1, 0),
               ('serialization_format', 'TEXT', 1, 0), ('offered_qos_profiles', 'TEXT', 1, 0),
               ('type_description_hash', 'TEXT', 1, 0)],
    'message_definitions': [('id', 'INTEGER', 0, 1), ('topic_type', 'TEXT', 1, 0),
                            ('encoding', 'TEXT', 1, 0),
                            ('encoded_message_definition', 'TEXT', 1, 0),
                            ('type_description_hash', 'TEXT', 1, 0)],
    'messages': [('id', 'INTEGER', 0, 1), ('topic_id', 'INTEGER', 1, 0),
                 ('timestamp', 'INTEGER', 1, 0), ('data', 'BLOB', 1, 0)],
}
# metadata.yaml version 9, as rosbag2_storage/yaml.hpp (convert<BagMetadata>, <TopicInformation>,
# <TopicMetadata>, <FileInformation>) writes it.
ROSBAG2_METADATA = {'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                    'topics_with_message_count', 'compression_format', 'compression_mode',
                    'relative_file_paths', 'files', 'custom_data', 'ros_distro'}
ROSBAG2_TOPIC = {'name', 'type', 'serialization_format', 'offered_qos_profiles',
                 'type_description_hash'}
ROSBAG2_FILE = {'path', 'starting_time', 'duration', 'message_count'}


def test_bag_has_rosbag2s_sqlite_schema_and_version_9_metadata(sim_run):
    import sqlite3

    import yaml

    cwd, run, _ = sim_run
    bag = cwd / run['bag']
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert set(meta) == ROSBAG2_METADATA and meta['version'] == 9
    assert meta['storage_identifier'] == 'sqlite3'
    assert set(meta['duration']) == {'nanoseconds'}
    assert set(meta['starting_time']) == {'nanoseconds_since_epoch'}
    assert [f['path'] for f in meta['files']] == meta['relative_file_paths']
    for f in meta['files']:
        assert set(f) == ROSBAG2_FILE
    db = sqlite3.connect(bag / meta['relative_file_paths'][0])
    for table, columns in ROSBAG2_SQLITE.items():
        got = [(r[1], r[2], r[3], r[5]) for r in db.execute(f'PRAGMA table_info({table})')]
        assert got == columns, table
    assert db.execute('SELECT schema_version FROM schema').fetchall() == [(4,)]
    assert [r[0] for r in db.execute('SELECT metadata_version FROM metadata')] == [9]
    indexes = {r[1] for r in db.execute("PRAGMA index_list('messages')")}
    assert 'timestamp_idx' in indexes
    counts = dict(db.execute('SELECT topics.name, COUNT(*) FROM messages JOIN topics '
                             'ON messages.topic_id = topics.id GROUP BY topics.name'))
    assert sum(counts.values()) == meta['message_count']
    for info in meta['topics_with_message_count']:
        assert set(info) == {'topic_metadata', 'message_count'}
        assert set(info['topic_metadata']) == ROSBAG2_TOPIC
        assert counts.get(info['topic_metadata']['name'], 0) == info['message_count']
        assert info['topic_metadata']['type_description_hash'].startswith('RIHS01_')


def test_energy_balance_of_the_recorded_run_is_the_newmark_step_rules(sim_run):
    """The closed loop's energy balance from the bag alone (tests/test_loop_energy.py derives
    it): accelerations and velocities rebuilt from the recorded forces by equilibrium and the
    trapezoidal velocity update, the strokes the integrator commanded; the balance's residual
    must be Σ dt²/4 · ā · e_n (undamped case) with e_n the recorded force's linearisation error,
    i.e. every command was the Newmark prediction from the forces the rig measured. The peak
    error is simulate's (2.19e-5) within what the regulator's 1 Pa band moves the forces."""
    from types import SimpleNamespace
    from airspring_core.comfort import energy_balance, run_quality
    from airspring_core.experiment import StructureExperiment
    from airspring_integrator import config
    cwd, run, sim = sim_run
    rec = bag_series(cwd / run['bag'])
    p = config.resolve(config.PARAMETERS, {k: v for k, v in rec.parameters.items()
                                           if k in config.PARAMETERS})
    exp = StructureExperiment(dict(p))
    m, c, dt = p['mass'], p['damping'], p['dt']
    assert c == 0.0 and len(rec.t) == STEPS + 1
    t, u, r = rec.t, rec.stroke_command, rec.force - rec.force[0]
    f = np.array([exp.structure.force(x)[0] for x in t])
    a, v = np.empty_like(t), np.zeros_like(t)
    a[0] = (f[0] - r[0]) / m
    for n in range(STEPS):
        a[n + 1] = (f[n + 1] - r[n + 1] - c * (v[n] + dt / 2 * a[n])) / (m + c * dt / 2)
        v[n + 1] = v[n] + dt / 2 * (a[n] + a[n + 1])
    col = lambda x: x[:, None]   # noqa: E731
    recorded = SimpleNamespace(t=t, u=col(u), v=col(v), a=col(a), r=col(r), command=col(u),
                               measured=col(rec.stroke))
    error = energy_balance(exp.structure, recorded)
    w_in = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u))])
    scale = np.maximum.accumulate(np.abs(w_in))
    k = np.array([exp.stiffness([x])[0] for x in u])
    e = r[1:] - r[:-1] - k[:-1] * np.diff(u)
    predicted = np.concatenate([[0.0], np.cumsum(dt ** 2 / 4 * 0.5 * (a[1:] + a[:-1]) * e)])
    assert np.max(np.abs(error * scale - predicted)) <= 1e-9 * scale[-1]
    peak = run_quality(exp.structure, recorded)['energy_error_peak']
    assert peak == pytest.approx(2.19e-5, rel=0.01)
