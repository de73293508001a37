"""`airspring batch`: every case times every --vary combination, each test `airspring run` in a
process and on a ROS domain of its own, checked before any starts, one table of figures."""

import csv
import json
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from airspring_integrator.bag import bag_series, read_bag
from airspring_integrator.processes import executable

CASE = 'paper-step-10kN'
STEPS = 60
# README: the run agrees with `airspring simulate` to 1.1e-5 (tests/test_graph.py)
CLAIMED = 1.1e-5
# The 6 kN step: the regulator's 1 Pa band is a larger share of its smaller pressure change
# (measured 1.9e-5 in the peak, 1.3e-5 in the peak force, 2026-12-17).
SMALLER_STEP = 2 * CLAIMED
AIRSPRING = str(executable('airspring_integrator', 'airspring'))


def airspring(*args, cwd, timeout=300):
    return subprocess.run([AIRSPRING, *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def rows(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def processes_in(cwd):
    """The pids of the processes whose working directory is `cwd` (the batch's children and
    their nodes inherit it)."""
    found = []
    for pid in os.listdir('/proc'):
        try:
            if pid.isdigit() and os.readlink(f'/proc/{pid}/cwd') == str(cwd):
                found.append(int(pid))
        except OSError:
            pass
    return found


def domains(log_text):
    return [int(d) for d in re.findall(r'ROS domain (\d+)', log_text)]


@pytest.fixture(scope='module')
def grid(tmp_path_factory):
    """A 2 x 2 batch, two at a time, and the lone `airspring run` of its first test."""
    cwd = tmp_path_factory.mktemp('batch')
    out = airspring('batch', '--case', CASE, '--set', f'duration={STEPS * 1e-3}',
                    '--vary', 'damping=0,500', '--vary', 'force=10000,6000', '--jobs', '2',
                    '--out', 'b', cwd=cwd)
    lone = airspring('run', '--case', CASE, '--set', f'duration={STEPS * 1e-3}',
                     '--set', 'damping=0', '--set', 'force=10000', '--compose', '--no-plot',
                     '--json', '--run-dir', 'lone', cwd=cwd)
    return cwd, out, lone


def test_every_combination_is_a_test_in_order_with_its_values(grid):
    cwd, out, _ = grid
    assert out.returncode == 0, out.stderr[-3000:]
    table = rows(cwd / 'b' / 'batch.csv')
    assert [(r['damping'], r['force']) for r in table] == [
        ('0', '10000'), ('0', '6000'), ('500', '10000'), ('500', '6000')]
    assert [r['test'] for r in table] == [
        f'{i:03d}-{CASE}-damping={d}-force={f}'
        for i, (d, f) in enumerate([(0, 10000), (0, 6000), (500, 10000), (500, 6000)], 1)]
    for r in table:
        assert (r['exit_code'], r['final_state'], r['record_complete']) == ('0', 'DONE', 'true')
        assert int(r['steps']) == STEPS
        assert float(r['wall_s']) > 0
    assert json.loads((cwd / 'b' / 'batch.json').read_text())[2]['damping'] == '500'
    # one progress line per test on stderr, and the table on stdout
    assert len(re.findall(r'^\[\d/4\] .*: DONE \(exit 0\)', out.stderr, re.M)) == 4
    assert out.stdout.count(' DONE ') == 4 and 'batch.csv' in out.stdout
    # the terminal table shows each test's headline figures, as batch.csv has them
    for r, line in zip(table, out.stdout.splitlines()):
        assert line.startswith(r['test'] + ' ')
        for key, unit in (('peak_displacement', 'm'), ('peak_force', 'N')):
            assert f'{key} {float(r[key]):.4g} {unit}' in line, line


def test_each_row_is_the_numerical_solution_of_its_parameters(grid):
    cwd, _, _ = grid
    table = rows(cwd / 'b' / 'batch.csv')
    for r in table:
        sim = airspring('simulate', '--case', CASE, '--set', f'duration={STEPS * 1e-3}',
                        '--set', f'damping={r["damping"]}', '--set', f'force={r["force"]}',
                        '--json', cwd=cwd)
        assert sim.returncode == 0, sim.stderr
        sim = json.loads(sim.stdout)
        for key in ('peak_displacement', 'peak_force', 'time_of_peak'):
            tol = CLAIMED if r['force'] == '10000' else SMALLER_STEP
            assert float(r[key]) == pytest.approx(sim[key], rel=tol), (r['test'], key)
    peak = {(r['damping'], r['force']): float(r['peak_displacement']) for r in table}
    # physical facts: damping lowers the overshoot, a smaller step load a smaller stroke
    assert peak[('500', '10000')] < peak[('0', '10000')]
    assert peak[('0', '6000')] < peak[('0', '10000')]


def test_tests_run_side_by_side_on_their_own_domains_with_the_lone_run_s_trajectory(grid):
    cwd, _, lone = grid
    assert lone.returncode == 0, lone.stderr[-3000:]
    logs = cwd / 'b' / 'logs'
    first = f'001-{CASE}-damping=0-force=10000'
    used = [domains((logs / f'{r["test"]}.log').read_text())
            for r in rows(cwd / 'b' / 'batch.csv')]
    assert all(len(d) == 1 for d in used), used
    # the first two started together, so they held two domains at once
    assert used[0][0] != used[1][0], used
    batch_bag = read_bag(cwd / 'b' / first / 'bag')
    lone_bag = read_bag(cwd / 'lone' / 'bag')
    a, b = bag_series(batch_bag), bag_series(lone_bag)
    for key in ('stroke_command', 'stroke', 'force', 'pressure_setpoint', 'pressure'):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key  # bit for bit
    assert len(a.stroke) == STEPS + 1
    summary = json.loads((logs / f'{first}.json').read_text())
    assert summary['run_dir'] == f'b/{first}'
    assert (cwd / 'b' / first / 'logs').is_dir()


def test_a_test_that_aborts_is_a_row_with_its_reason_and_the_batch_exits_1(tmp_path):
    out = airspring('batch', '--case', CASE, '--set', f'duration={STEPS * 1e-3}',
                    '--vary', 'max_stroke=0.2,0.03', '--out', 'b', cwd=tmp_path)
    assert out.returncode == 1, out.stderr[-3000:]
    ok, tripped = rows(tmp_path / 'b' / 'batch.csv')
    assert (ok['exit_code'], ok['final_state']) == ('0', 'DONE')
    assert (tripped['exit_code'], tripped['final_state']) == ('1', 'ABORTED')
    assert 'stroke' in tripped['reason'] and '0.03' in tripped['reason'], tripped['reason']
    assert '1 of 2 tests did not finish with a complete record' in out.stderr
    assert 'Traceback' not in out.stderr


@pytest.mark.parametrize('args, words', [
    (('--vary', 'damping='), '--vary damping: an empty value'),
    (('--vary', 'dampng=1,2'), "unknown parameter 'dampng'"),
    (('--vary', 'damping=1,abc'), "--vary damping: damping must be a number [N s/m], got 'abc'"),
    (('--vary', 'damping=1', '--vary', 'damping=2'), '--vary damping is given twice'),
    (('--set', 'damping=1', '--vary', 'damping=2,3'), 'damping is given in both --set and'),
    (('--vary', 'dt=0.001,0.5'), f'test 002-{CASE}-dt=0.5:'),
    (('--jobs', '0'), '--jobs 0: the tests run at a time must be 1..64'),
    (('--vary', 'damping'), '--vary expects KEY=V1,V2,..., got'),
])
def test_bad_input_is_one_line_exit_2_and_nothing_is_created(tmp_path, args, words):
    out = airspring('batch', '--case', CASE, *args, '--out', 'b', cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert out.stderr.count('\n') == 1 and 'Traceback' not in out.stderr, out.stderr
    assert words in out.stderr, out.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_existing_batch_or_run_directory_is_refused(tmp_path):
    (tmp_path / 'b').mkdir()
    out = airspring('batch', '--case', CASE, '--out', 'b', cwd=tmp_path)
    assert out.returncode == 2 and 'batch directory b already exists' in out.stderr, out.stderr
    out = airspring('run', '--case', CASE, '--run-dir', 'b', cwd=tmp_path)
    assert out.returncode == 2 and 'run directory b already exists' in out.stderr, out.stderr
    assert [p.name for p in tmp_path.iterdir()] == ['b'] and not any((tmp_path / 'b').iterdir())


def test_ctrl_c_stops_the_running_test_keeps_its_bag_and_lists_the_rest(tmp_path):
    proc = subprocess.Popen([AIRSPRING, 'batch', '--case', CASE, '--set', 'duration=30',
                             '--vary', 'damping=0,100,200', '--jobs', '1', '--out', 'b'],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    log = tmp_path / 'b' / 'logs' / f'001-{CASE}-damping=0.log'
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and 'RUNNING' not in (
            log.read_text() if log.exists() else ''):
        time.sleep(0.2)
    assert 'RUNNING' in log.read_text()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-3000:]
    assert 'Traceback' not in stderr
    first, *rest = rows(tmp_path / 'b' / 'batch.csv')
    assert first['exit_code'] == '130' and first['final_state'] == 'ABORTED', first
    assert [r['final_state'] for r in rest] == ['NOT_STARTED', 'NOT_STARTED']
    assert not (tmp_path / 'b' / f'002-{CASE}-damping=100').exists()
    steps = int(first['steps'])
    assert 0 < steps < 30000
    record = read_bag(tmp_path / 'b' / f'001-{CASE}-damping=0' / 'bag')
    assert len(bag_series(record).stroke) == steps + 1
    # nothing of the batch is left running
    summary = json.loads((tmp_path / 'b' / 'logs' / f'001-{CASE}-damping=0.json').read_text())
    assert summary['final_state'] == first['final_state']
    assert processes_in(tmp_path) == []
    assert os.path.exists(tmp_path / 'b' / 'batch.json')
