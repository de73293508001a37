"""Vehicle cases through the real graph (real processes, real DDS, real bags): each corner's air
spring on its own simulated rig, bellows and pressure controller in a namespace named after it
(fl/rig, ...), one integrator committing a step when every corner's reaction and pressure are
in. The PsD run equals `airspring simulate` of the same case within 0.5 % in peak travel and RMS
body acceleration (the issue's claim; the sim regulator's settling band is the only
difference); one bag holds every corner; a killed four-corner run resumes from its bag."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from airspring_core.comfort import energy_balance
from airspring_core.experiment import StructureExperiment
from airspring_core.loop import recorded_run
from airspring_integrator import config
from airspring_integrator.bag import read_bag
from airspring_integrator.bag import specimen_series
from test_graph import airspring
from test_recovery import children, wait_for_progress

CORNERS = ('fl', 'fr', 'rl', 'rr')
# 0.3 s of the bump cases: the front wheels cross the 50 mm bump (0.06-0.18 s), the body
# pitches; 300 steps keep each run well under a minute on the 2-core build machine.
DURATION = 'duration=0.3'
VEHICLE_KEYS = ('body_acceleration_rms', 'body_acceleration_wk_rms', 'suspension_travel_rms',
                'suspension_travel_peak', 'tyre_load_rms', 'wheel_lift_fraction')


def run_case(cwd, case, *sets, bag='bag'):
    args = ['run', '--case', case, '--bag', bag, '--json']
    for item in sets:
        args += ['--set', item]
    out = airspring(*args, cwd=cwd, timeout=240)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def simulate(case, *sets):
    args = ['simulate', '--case', case, '--json']
    for item in sets:
        args += ['--set', item]
    out = airspring(*args, cwd='/tmp')
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope='module')
def full_car(tmp_path_factory):
    cwd = tmp_path_factory.mktemp('full')
    return cwd, run_case(cwd, 'full-car-bump', DURATION), simulate('full-car-bump', DURATION)


def assert_vehicle_figures_agree(run, sim, rel=0.005):
    assert run['final_state'] == 'DONE' and run['complete'] and run['steps'] == sim['steps']
    assert set(VEHICLE_KEYS) <= set(run)
    assert run['body_acceleration_rms'] == pytest.approx(sim['body_acceleration_rms'], rel=rel)
    for corner, peak in sim['suspension_travel_peak'].items():
        assert run['suspension_travel_peak'][corner] == pytest.approx(peak, rel=rel), corner


def test_quarter_car_psd_run_equals_the_simulation(tmp_path):
    run = run_case(tmp_path, 'quarter-car-iso8608-C', DURATION)
    sim = simulate('quarter-car-iso8608-C', DURATION)
    assert run['specimens'] == ['corner']
    assert_vehicle_figures_agree(run, sim)
    assert sim['body_acceleration_rms'] > 0.5          # the road moved the body
    rec = specimen_series(tmp_path / 'bag')
    assert rec.stroke_command.shape == (301, 1)


def test_full_car_psd_run_on_four_rigs_equals_the_simulation(full_car):
    _, run, sim = full_car
    assert run['specimens'] == list(CORNERS)
    assert_vehicle_figures_agree(run, sim)
    # the front corners cross the bump; the rear ones only follow the body's pitch and heave
    assert sim['suspension_travel_peak']['fl'] > 0.02
    assert sim['suspension_travel_peak']['rl'] < 0.005
    for key in ('body_acceleration_wk_rms',):
        assert run[key] == pytest.approx(sim[key], rel=0.005)
    for corner in CORNERS:
        assert run['tyre_load_rms'][corner] == pytest.approx(sim['tyre_load_rms'][corner],
                                                             rel=0.005)
        assert run['p0_gauge'][corner] == sim['p0_gauge'][corner]


def test_one_bag_holds_every_corner(full_car):
    cwd, run, _ = full_car
    record = read_bag(cwd / 'bag')
    for corner in CORNERS:
        for topic in ('displacement_command', 'pressure_setpoint', 'reaction', 'pressure',
                      'specimen/stroke', 'specimen/force'):
            steps = sorted({int(m.step) for _, m in record.topics[f'/{corner}/{topic}']})
            assert steps == list(range(301)), (corner, topic)
    assert '/displacement_command' not in record.topics   # no un-namespaced specimen
    rec = specimen_series(cwd / 'bag')
    assert rec.specimens == CORNERS and rec.stroke_command.shape == (301, 4)
    params = config.resolve(config.PARAMETERS, {k: v for k, v in rec.parameters.items()
                                                if k in config.PARAMETERS})
    exp = StructureExperiment(params)
    # step 0: each corner's bellows at its own levelled pressure carries its static load
    np.testing.assert_allclose(rec.pressure[0], exp.p0_gauge, rtol=0.0, atol=2.0)
    np.testing.assert_allclose(rec.force[0], exp.vehicle.static_spring_load, rtol=1e-5)
    assert rec.force[0, 0] != pytest.approx(rec.force[0, 2], rel=0.05)   # front != rear
    # every corner's own nodes ran in its namespace, with a log of its own
    logs = sorted(p.name for p in (cwd / run['run_dir'] / 'logs').iterdir())
    for corner in CORNERS:
        assert {f'{corner}.rig.log', f'{corner}.bellows.log',
                f'{corner}.pressure_controller.log'} <= set(logs)
    # airspring report of the bag alone gives the run's figures
    out = airspring('report', str(cwd / 'bag'), '--json', cwd=cwd)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    for key in VEHICLE_KEYS:
        assert report[key] == run[key], key
    # ... and prints them for the engineer, per corner, with units
    out = airspring('report', str(cwd / 'bag'), cwd=cwd)
    assert out.returncode == 0, out.stderr
    lines = {line.split()[0]: line for line in out.stdout.splitlines()[1:] if line.strip()}
    assert lines['body_acceleration_rms'].split()[1:] == [f'{run["body_acceleration_rms"]:.6g}',
                                                          'm/s^2']
    travel = lines['suspension_travel_peak']
    assert travel.endswith(' m') and all(
        f'{c} {run["suspension_travel_peak"][c]:.6g}' in travel for c in CORNERS), travel
    assert lines['tyre_load_rms'].endswith(' N')
    # the integrator's online figures of every step, as its status put them in the bag: the
    # energy balance error is run_quality's after the fact (the scheme replayed through the
    # recorded forces), the tracking error the largest |commanded - measured| over the corners
    replay = recorded_run(params, rec.stroke_command, rec.stroke, rec.force)
    np.testing.assert_array_equal(rec.energy_error, energy_balance(exp.structure, replay))
    np.testing.assert_array_equal(rec.tracking_error,
                                  np.max(np.abs(rec.stroke_command - rec.stroke), axis=1))
    assert report['energy_error_peak'] == float(np.max(np.abs(rec.energy_error))) > 0.0


@pytest.mark.parametrize('compose', [False, True], ids=['separate', 'composed'])
def test_a_killed_four_corner_run_resumes_from_its_bag(tmp_path, full_car, compose):
    # Composed, the whole test is one process: the resumed one takes each corner's pressure at
    # the last committed step (start_pressure_gauge) among that corner's own arguments.
    cwd, _, _ = full_car
    reference = specimen_series(cwd / 'bag')
    flag = ['--compose'] if compose else []
    run = subprocess.Popen([str(airspring_path()), 'run', '--case', 'full-car-bump', '--set',
                            DURATION, '--set', 'delay=0.01', '--bag', 'crashed', *flag],
                           cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    wait_for_progress(run, 40)
    pids = [*children(run.pid), run.pid]
    assert len(pids) == (2 if compose else 15), pids
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    run.wait()
    deadline = time.monotonic() + 10
    while any(os.path.exists(f'/proc/{p}') for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    crashed = specimen_series(tmp_path / 'crashed')
    assert not crashed.complete and 20 <= len(crashed) < 301
    out = airspring('run', '--resume', 'crashed', '--bag', 'resumed', '--json', *flag,
                    cwd=tmp_path, timeout=240)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary['final_state'] == 'DONE' and summary['complete']
    resumed = specimen_series(tmp_path / 'resumed')
    np.testing.assert_array_equal(resumed.step, reference.step)   # every step once, in order
    np.testing.assert_array_equal(resumed.stroke_command, reference.stroke_command)
    np.testing.assert_allclose(resumed.force, reference.force, rtol=1e-9)
    assert resumed.parameters['resume_from'] == 'crashed'


def airspring_path():
    from airspring_integrator.processes import executable
    return executable('airspring_integrator', 'airspring')


def test_a_limit_on_one_corner_aborts_the_four_corner_test_and_names_the_corner(tmp_path):
    # the front springs pass 20 mm on the bump (peak 30 mm), the rear ones stay below 1 mm
    out = airspring('run', '--case', 'full-car-bump', '--set', DURATION, '--set',
                    'max_stroke=0.02', '--bag', 'bag', '--json', cwd=tmp_path, timeout=240)
    assert out.returncode == 1, out.stderr
    summary = json.loads(out.stdout)
    assert summary['final_state'] == 'ABORTED'
    assert summary['reason'].startswith(('specimen fl: max_stroke exceeded at step',
                                         'specimen fr: max_stroke exceeded at step'))
    rec = specimen_series(tmp_path / 'bag')
    assert 60 < len(rec) < 301                       # it stopped during the bump
    assert np.max(np.abs(rec.stroke_command)) <= 0.02  # no offending command was sent


def test_a_killed_corner_rig_is_restarted_in_its_namespace_and_the_test_goes_on(tmp_path,
                                                                                  full_car):
    from test_recovery import cmdline
    cwd, _, _ = full_car
    reference = specimen_series(cwd / 'bag')
    run = subprocess.Popen([str(airspring_path()), 'run', '--case', 'full-car-bump', '--set',
                            DURATION, '--set', 'delay=0.01', '--set', 'step_timeout=1.0',
                            '--bag', 'bag', '--json'], cwd=tmp_path, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    wait_for_progress(run, 40)
    rig = [p for p in children(run.pid) if '/lib/airspring_rig_sim/rig ' in cmdline(p)
           and '__ns:=/rl' in cmdline(p)]
    assert len(rig) == 1
    os.kill(rig[0], signal.SIGKILL)
    stdout, stderr = run.communicate(timeout=240)
    assert run.returncode == 0, stderr
    assert 'airspring: rl/rig exited with code -9; restarting it (1/3)' in stderr
    summary = json.loads(stdout)
    assert summary['restarts'] == {'rl/rig': 1} and summary['final_state'] == 'DONE'
    rec = specimen_series(tmp_path / 'bag')
    np.testing.assert_array_equal(rec.step, reference.step)     # every step once, in order
    np.testing.assert_array_equal(rec.stroke_command, reference.stroke_command)
    np.testing.assert_allclose(rec.force, reference.force, rtol=1e-9)


def test_the_report_figure_shows_what_a_suspension_engineer_reads(full_car, tmp_path):
    # report.png of the four-corner bag: travel, body acceleration and its PSD, dynamic tyre
    # load per corner, force against stroke, pressure. The PSD drawn is the run's body
    # acceleration's (a 0.3 s bump: its periodogram): its integral up to 50 Hz is at most the
    # record's variance, and most of it.
    from airspring_integrator import report
    cwd, _, _ = full_car
    rec = specimen_series(cwd / 'bag')
    params = config.resolve(config.PARAMETERS, {k: v for k, v in rec.parameters.items()
                                                if k in config.PARAMETERS})
    exp = StructureExperiment(params)
    run = recorded_run(params, rec.stroke_command, rec.stroke, rec.force)
    drawn = report.structure_figure(exp, run, rec, {'case': 'full-car-bump'}, tmp_path / 'r.png')
    assert (tmp_path / 'r.png').stat().st_size > 20_000
    titles = {title for title, _ in drawn}
    assert {'(c) body acceleration PSD (Welch)', '(d) dynamic tyre load'} <= titles
    for corner in CORNERS:
        assert ('(d) dynamic tyre load', corner) in drawn and ('(e) force vs stroke', corner) in drawn
    f, p = drawn[('(c) body acceleration PSD (Welch)', 'run')]
    assert f[-1] <= report.PSD_MAX_FREQUENCY
    body = run.a[:, exp.vehicle.body]
    assert 0.5 * np.var(body) < np.trapezoid(p, f) <= np.var(body)


def copy_bag(source, target, keep):
    """Copy bag `source` to `target` with only the messages for which `keep(topic, msg)`."""
    import airspring_ros
    from rclpy.serialization import deserialize_message

    from airspring_core import topology
    from airspring_integrator.bag import BagWriter, read_raw
    from airspring_integrator.recorder_node import message_class

    with BagWriter(target) as writer:
        for key, value in read_bag(source).custom_data.items():
            writer.set_custom_data(key, value)
        for name, type_name, stamp, data in read_raw(source):
            if not keep(name, deserialize_message(data, message_class(type_name))):
                continue
            corner, _, rest = name.strip('/').partition('/')
            base = rest if corner in CORNERS else name.strip('/')
            writer.write(name, type_name, airspring_ros.qos(topology.TOPIC_QOS[base]), stamp,
                         data)


def test_a_bag_that_lacks_a_corners_steps_is_incomplete_and_the_report_names_them(full_car,
                                                                                  tmp_path):
    # A test's record holds every committed step of every corner. The four-corner bag, copied
    # without rl's reactions of steps 57-66 (what a restarted rig's writer that had not yet
    # matched the recorder left in a bag), is an incomplete record: `airspring report` names
    # the steps and exits 1, where the whole bag is complete and exits 0.
    from airspring_integrator.bag.specimens import missing_steps

    cwd, _, _ = full_car
    assert missing_steps(read_bag(cwd / 'bag'), CORNERS) == {}
    dropped = []

    def keep(name, msg):
        if name == '/rl/reaction' and 57 <= msg.step <= 66:
            dropped.append(msg.step)
            return False
        return True
    copy_bag(cwd / 'bag', tmp_path / 'holed', keep)
    assert sorted(set(dropped)) == list(range(57, 67))
    assert missing_steps(read_bag(tmp_path / 'holed'), CORNERS) == {'rl': list(range(57, 67))}
    ok = airspring('report', str(cwd / 'bag'), '--json', cwd=tmp_path)
    assert ok.returncode == 0 and json.loads(ok.stdout)['complete'] is True
    assert 'missing_steps' not in json.loads(ok.stdout)
    out = airspring('report', str(tmp_path / 'holed'), '--json', cwd=tmp_path)
    assert out.returncode == 1, out.stderr
    summary = json.loads(out.stdout)
    assert summary['complete'] is False and summary['missing_steps'] == {'rl': '57-66'}
    # the figures are those of the steps before the first one missing (0-56: 56 steps)
    assert summary['final_state'] == 'DONE' and summary['steps'] == 56
    assert out.stderr.strip() == ('airspring: warning: the record is incomplete (committed '
                                  'steps without a command or reaction in the bag: rl 57-66)')
    # Too few steps before the first one missing for any figure: one line that names them
    copy_bag(cwd / 'bag', tmp_path / 'early', lambda name, msg: not (
        name == '/fr/reaction' and msg.step == 2))
    out = airspring('report', str(tmp_path / 'early'), '--json', cwd=tmp_path)
    assert out.returncode == 2 and out.stderr.strip() == (
        'airspring: error: the bag lacks committed steps (fr 2): a report needs step 0 and at '
        'least two more before step 2')


def test_resume_of_a_bag_that_lacks_a_corners_step_goes_on_after_the_last_step_before_it(
        full_car, tmp_path):
    # A killed four-corner test whose bag lacks rl's reaction of step 57: `--resume` takes
    # the steps up to 56 (the replayed scheme needs every corner's force of each step).
    from airspring_integrator.run import resume_parameters
    cwd, _, _ = full_car

    def killed_at_120(name, msg):  # (a DONE status is state 5)
        return getattr(msg, 'step', 0) <= 120 and getattr(msg, 'state', None) != 5

    copy_bag(cwd / 'bag', tmp_path / 'killed', lambda name, msg: killed_at_120(name, msg)
             and not (name == '/rl/reaction' and msg.step == 57))
    _, last = resume_parameters(tmp_path / 'killed')
    assert last == 56
    copy_bag(cwd / 'bag', tmp_path / 'whole', killed_at_120)
    assert resume_parameters(tmp_path / 'whole')[1] == 120
