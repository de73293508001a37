"""`airspring run` failures: each stops in time, says its real cause, and exits with its code.

Exit codes (README): 0 the test finished and its record is complete; 1 the test aborted or its
record is incomplete; 2 bad input found before anything started; 130 Ctrl-C, at any moment.
"""

import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest

from airspring_integrator import config
from airspring_integrator.bag import bag_series, read_bag
from airspring_core.experiment import Experiment
from airspring_core.schemes.newmark import dt_max
from airspring_integrator.processes import executable
from airspring_integrator.run import BAG_BYTES_PER_STEP, expected_bag_bytes

CASE = 'paper-step-10kN'
AIRSPRING = str(executable('airspring_integrator', 'airspring'))


def airspring(*args, cwd, timeout=240, **kw):
    return subprocess.run([AIRSPRING, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout, **kw)


def one_line_error(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.startswith('airspring: error:')]
    assert len(lines) == 1 and 'Traceback' not in stderr, stderr
    return lines[0]


def descendants(pid: int) -> set:
    """Every live descendant of `pid` (children of children too)."""
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            kids = subprocess.run(['pgrep', '-P', str(p)], capture_output=True,
                                  text=True).stdout.split()
        except OSError:
            kids = []
        for k in map(int, kids):
            if k not in out:
                out.add(k)
                todo.append(k)
    return out


def alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(') ')[1][0] != 'Z'
    except OSError:
        return False


@pytest.fixture
def mount(tmp_path):
    """mount(size, ro=False) -> a fresh tmpfs directory; unmounted afterwards."""
    mounted = []

    def make(size: str, ro: bool = False) -> pathlib.Path:
        where = tmp_path / f'fs{len(mounted)}'
        where.mkdir()
        opts = f'size={size}' + (',ro' if ro else '')
        out = subprocess.run(['mount', '-t', 'tmpfs', '-o', opts, 'tmpfs', str(where)],
                             capture_output=True, text=True)
        if out.returncode != 0:
            pytest.skip(f'cannot mount a tmpfs here (needs root): {out.stderr.strip()}')
        mounted.append(where)
        return where

    yield make
    for where in mounted:
        subprocess.run(['umount', '-l', str(where)], capture_output=True)


# --- bad input before anything starts: exit 2, one line, nothing created -----------------------

def test_profile_csv_with_text_is_refused_as_simulate_refuses_it(tmp_path):
    csv = tmp_path / 'bad.csv'
    csv.write_text('time_s,force_N\n0,abc\n1,2\n')
    sets = ['--case', CASE, '--set', 'load=profile', '--set', f'profile={csv}']
    sim = airspring('simulate', *sets, cwd=tmp_path)
    run = airspring('run', *sets, '--bag', 'bag', cwd=tmp_path)
    assert sim.returncode == run.returncode == 2
    assert one_line_error(run.stderr) == one_line_error(sim.stderr)
    assert "line 2: not numbers: ['0', 'abc']" in run.stderr
    assert not (tmp_path / 'bag').exists() and not (tmp_path / 'runs').exists()


def test_dt_above_the_eq28_bound_is_refused_with_the_bound(tmp_path):
    p = config.test_parameters(CASE)
    exp = Experiment(p)
    bound = dt_max(p['mass'], exp.stiffness(p['u0']))
    # Independent of the formula: a tenth of the small-oscillation period 2 pi sqrt(M/K) of the
    # spring, its tangent measured by a finite difference of the force-stroke curve.
    h = 1e-6
    k_fd = (exp.spring.force(p['u0'] + h) - exp.spring.force(p['u0'] - h)) / (2 * h)
    assert bound == pytest.approx(0.2 * 3.141592653589793 * (p['mass'] / k_fd) ** 0.5,
                                  rel=1e-6)
    for cmd in ('run', 'simulate'):
        out = airspring(cmd, '--case', CASE, '--set', 'dt=0.02', '--bag', 'bag', cwd=tmp_path) \
            if cmd == 'run' else airspring(cmd, '--case', CASE, '--set', 'dt=0.02', cwd=tmp_path)
        assert out.returncode == 2
        line = one_line_error(out.stderr)
        assert 'dt = 0.02 s' in line and f'dt_max = {bound:.4g} s' in line and \
            'allow_coarse_dt' in line, line
    assert not (tmp_path / 'bag').exists()
    ok = airspring('simulate', '--case', CASE, '--set', 'dt=0.02', '--set',
                   'allow_coarse_dt=true', cwd=tmp_path)
    assert ok.returncode == 0 and 'warning: dt = 0.02 s exceeds dt_max' in ok.stderr


def test_read_only_bag_directory_is_refused_before_start(tmp_path, mount):
    ro = mount('64k', ro=True)
    out = airspring('run', '--case', CASE, '--bag', str(ro / 'bag'), cwd=tmp_path)
    assert out.returncode == 2
    assert 'is not writable: Read-only file system' in one_line_error(out.stderr)
    assert not (tmp_path / 'runs').exists()


def test_too_little_free_space_is_refused_with_the_figures(tmp_path, mount):
    small = mount('200k')
    out = airspring('run', '--case', CASE, '--bag', str(small / 'bag'), cwd=tmp_path)
    assert out.returncode == 2
    line = one_line_error(out.stderr)
    need = expected_bag_bytes(200)
    assert f'{need} needed (200 steps x {BAG_BYTES_PER_STEP} bytes/step' in line, line
    assert os.listdir(small) == []  # refused before the bag's lock file is made


def tree(root: pathlib.Path) -> list:
    """Every path under `root`, hidden files too, relative and sorted."""
    return sorted(str(p.relative_to(root)) for p in root.rglob('*'))


def test_a_refused_run_leaves_no_run_directory_lock_file_or_parent_directory(tmp_path):
    """Bad input found before anything started creates nothing: not the run directory, not
    the bag's lock file, not the bag's parent directories (README, exit code 2)."""
    (tmp_path / 'afile').write_text('')
    (tmp_path / 'emptydir').mkdir()
    (tmp_path / 'notabag').mkdir()
    (tmp_path / 'notabag' / 'bag.db3').write_text('not a database\n')
    before = tree(tmp_path)
    refusals = [
        (('--case', 'full-car-bump', '--backend', 'fl=hw,fr=hw,rl=hw,rr=hw', '--compose'),
         '--compose: no corner of this test is simulated'),
        (('--case', CASE, '--backend', 'replay', '--bag', 'emptydir'),
         'emptydir is not a bag'),
        (('--case', CASE, '--backend', 'replay', '--bag', 'notabag', '--run-dir', 'r'),
         'notabag/bag.db3 is unreadable'),
        (('--case', CASE, '--set', 'duration=1e6', '--set', 'dt=1e-6', '--bag', 'new/sub/bag'),
         'not enough free space for the bag in new/sub'),
        (('--case', CASE, '--set', 'duration=1e6', '--set', 'dt=1e-6'),
         'not enough free space for the bag in runs/'),
        (('--case', CASE, '--bag', 'afile'),
         'bag path (not a directory) afile already exists'),
        (('--case', CASE, '--bag', 'emptydir'), 'bag directory emptydir already exists'),
        (('--case', CASE, '--bag', ''), "--bag '' names no directory"),
    ]
    for args, reason in refusals:
        out = airspring('run', *args, cwd=tmp_path)
        assert out.returncode == 2, (args, out.stderr)
        assert reason in one_line_error(out.stderr), (args, out.stderr)
        assert tree(tmp_path) == before, (args, tree(tmp_path))


def test_a_batch_whose_bags_do_not_fit_together_is_refused_before_its_first_test(tmp_path,
                                                                                   mount):
    """`airspring batch` checks every test before the first starts, the free space of all
    their bags too: each bag is kept, and its SQLite WAL (BAG_OVERHEAD_BYTES) is there while
    it is written. One 200-step bag with its WAL, 4.35 MB, fits in 6 MB; two written at a time
    (`--jobs 2`) do not."""
    small = mount('6m')
    need = expected_bag_bytes(200)
    assert need < 6 * 2**20 < 2 * need
    one = airspring('batch', '--case', CASE, '--vary', 'damping=100,200', '--jobs', '2',
                    '--out', str(small / 'b'), cwd=tmp_path)
    assert one.returncode == 2 and one.stderr.count('\n') == 1, one.stderr
    assert f'not enough free space for the bags of the 2 tests in {small / "b"}' in one.stderr
    assert f'{2 * need} needed (400 steps in all, and the WAL of 2 bags written at a time)' \
        in one.stderr
    assert os.listdir(small) == []
    from airspring_integrator import batch  # one at a time, the two fit: one WAL at a time
    vary = batch.parse_vary(['damping=100,200'])
    batch.check(batch.plan([CASE], vary), [], vary, small / 'b', jobs=1)
    big = airspring('batch', '--case', CASE, '--set', 'duration=1e6', '--set', 'dt=1e-6',
                    '--out', 'b', cwd=tmp_path)
    assert big.returncode == 2 and big.stderr.count('\n') == 1, big.stderr
    assert 'test 001-paper-step-10kN: not enough free space for the bag' in big.stderr
    assert sorted(os.listdir(tmp_path)) == [small.name]


def test_argument_errors_are_one_line_naming_the_option_and_the_value(tmp_path):
    """argparse's own errors (a value of the wrong type, an unknown option or command, a
    missing argument) are one line with where to read the usage, exit 2; a TCP port out of
    range is one of them, where the device simulator's bind raised a traceback."""
    cases = [
        (('curve', '--stroke', 'abc'),
         "airspring curve: error: argument --stroke: invalid float value: 'abc' "
         '(airspring curve --help)'),
        (('batch', '--jobs', 'x'), "argument --jobs: invalid int value: 'x'"),
        (('run', '--live', 'abc'), "argument --live: invalid int value: 'abc'"),
        (('device-sim', '--port', '70000'),
         'airspring device-sim: error: argument --port: a TCP port must be 0..65535, got 70000'),
        (('device-sim', '--port', '-1'), 'a TCP port must be 0..65535, got -1'),
        (('replay',), 'the following arguments are required: BAG'),
        (('frobnicate',), "argument COMMAND: invalid choice: 'frobnicate'"),
        (('simulate', '--bogus'), 'unrecognized arguments: --bogus (airspring --help)'),
    ]
    for args, text in cases:
        out = airspring(*args, cwd=tmp_path)
        assert out.returncode == 2, (args, out.stderr)
        assert out.stderr.count('\n') == 1 and text in out.stderr, (args, out.stderr)
    sim = subprocess.run([str(executable('airspring_hw_bridge', 'device_sim')), '--port',
                          '65536'], capture_output=True, text=True, timeout=60)
    assert sim.returncode == 2 and sim.stderr == (
        'device_sim: error: argument --port: a TCP port must be 0..65535, got 65536 '
        '(device_sim --help)\n'), sim.stderr
    assert os.listdir(tmp_path) == []


def test_the_case_and_resume_from_are_not_parameters_to_set(tmp_path):
    """`--set case=...` only relabelled another case's test, and `--vary resume_from=...`
    passed the batch's checks and failed in the integrator: both are refused in one line."""
    out = airspring('simulate', '--case', CASE, '--set', 'case=paper-numatics', cwd=tmp_path)
    assert out.returncode == 2
    assert '--set case=paper-numatics: the case is chosen with --case' in one_line_error(
        out.stderr)
    out = airspring('batch', '--case', CASE, '--vary', 'resume_from=x', '--out', 'b',
                    cwd=tmp_path)
    assert out.returncode == 2
    assert 'resume_from=x: a test is resumed with `airspring run --resume BAG`' in \
        one_line_error(out.stderr)
    assert os.listdir(tmp_path) == []


def test_bag_bytes_per_step_is_what_a_run_writes(tmp_path):
    """The pre-flight figure against a real bag: 2000 steps of the sim backend."""
    out = airspring('run', '--case', CASE, '--set', 'duration=2', '--bag', 'bag', cwd=tmp_path,
                    timeout=600)
    assert out.returncode == 0, out.stderr
    size = sum(f.stat().st_size for f in (tmp_path / 'bag').iterdir())
    per_step = size / 2001
    print(f'\nbag of 2000 steps: {size} bytes, {per_step:.0f} bytes/step')
    assert per_step == pytest.approx(BAG_BYTES_PER_STEP, rel=0.05)


# --- the bag lock ----------------------------------------------------------------------------

def test_second_run_on_the_same_bag_is_refused_and_never_touches_it(tmp_path):
    first = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.02',
                              '--bag', 'bag', '--json'], cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        for line in first.stderr:
            if line.startswith('RUNNING'):
                break
        db = next((tmp_path / 'bag').glob('*.db3'))
        before = db.stat().st_ino
        second = airspring('run', '--case', CASE, '--bag', 'bag', cwd=tmp_path)
        assert second.returncode == 2
        assert 'is in use by another run' in one_line_error(second.stderr)
        assert db.stat().st_ino == before and not (tmp_path / 'bag' / 'metadata.yaml').exists()
        stdout, _ = first.communicate(timeout=240)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0
    summary = json.loads(stdout)
    assert summary['test_finished'] and summary['record_complete'] and summary['steps'] == 200
    assert len(bag_series(tmp_path / 'bag')) == 201
    again = airspring('run', '--case', CASE, '--bag', 'bag', cwd=tmp_path)
    assert again.returncode == 2 and 'already exists' in one_line_error(again.stderr)


# --- during the run ----------------------------------------------------------------------------

def test_recorder_that_cannot_write_holds_the_test_within_one_step(tmp_path, mount):
    # A file system with room for the bag at the start, filled by something else during the run.
    fs = mount(f'{(expected_bag_bytes(1000) + 600_000) // 1024}k')
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'duration=1',
                            '--set', 'delay=0.01', '--bag', str(fs / 'bag')], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in run.stderr:
        lines.append(line)
        words = line.split()
        if words[:1] == ['RUNNING'] and int(words[2].split('/')[0]) >= 20:
            break
    filler = fs / 'filler'
    try:  # (the bag and its write-ahead log may have filled it already)
        with open(filler, 'wb') as f:
            while True:
                f.write(b'\0' * 65536)
                f.flush()
    except OSError:
        pass
    _, rest = run.communicate(timeout=240)
    stderr = ''.join(lines) + rest
    assert run.returncode == 1, stderr
    assert 'aborted by operator' not in stderr and 'Traceback' not in stderr
    cause = re.search(r'airspring: test not finished: (.*)', stderr)
    assert cause and 'recorder: cannot write bag' in cause.group(1) and \
        'database or disk is full' in cause.group(1), stderr
    final = [ln for ln in stderr.splitlines() if ln.startswith('ABORTED')]
    assert final, stderr
    reached = int(final[-1].split()[2].split('/')[0])
    filler.unlink(missing_ok=True)
    committed = bag_series(fs / 'bag')
    last = int(committed.step[-1])
    print(f'\nrecorder failed after step {last}; the integrator stopped at step {reached}')
    assert reached - last <= 2  # the step whose commit failed, and at most one more
    assert reached < 1000


# --- what the terminal and the summary say -----------------------------------------------------

@pytest.fixture(scope='module')
def aborted_bag(tmp_path_factory):
    """A test aborted by its max_stroke limit part-way (stroke passes 30 mm near step 10)."""
    cwd = tmp_path_factory.mktemp('aborted')
    out = airspring('run', '--case', CASE, '--set', 'max_stroke=0.03', '--bag', 'bag',
                    '--json', cwd=cwd)
    return cwd / 'bag', out


def test_aborted_test_exits_1_with_the_nodes_own_reason(aborted_bag):
    bag, out = aborted_bag
    assert out.returncode == 1, out.stderr
    summary = json.loads(out.stdout)
    assert summary['final_state'] == 'ABORTED' and summary['test_finished'] is False
    assert summary['record_complete'] is True  # the bag holds every step up to the abort
    assert re.search(r'max_stroke exceeded at step \d+', summary['reason'])
    assert f'airspring: test not finished: {summary["reason"]}' in out.stderr
    assert 'aborted by operator' not in out.stderr
    series = bag_series(bag)
    assert 3 <= len(series) < 201 and max(series.stroke_command) <= 0.03


def test_the_abort_reason_is_read_from_the_bag_when_the_monitor_missed_it(aborted_bag):
    """A short test can end before discovery has matched `airspring run`'s monitor to the
    integrator's status; the run then takes the reason from the recorded statuses."""
    from airspring_integrator.run import _recorded_abort_reason
    bag, out = aborted_bag
    reason = _recorded_abort_reason(bag)
    assert re.fullmatch(r'max_stroke exceeded at step \d+.*', reason), reason
    assert reason == json.loads(out.stdout)['reason']
    assert _recorded_abort_reason(bag.parent / 'no-such-bag') == ''


def test_the_abort_reason_is_read_from_the_integrators_log_when_no_status_reached_anyone(
        aborted_bag):
    """A test aborted before discovery matched the monitor and the recorder to the integrator
    (a rig-side node that fails as it starts) has its final status nowhere but in the
    integrator's log: `airspring run` reads the reason there (topology.logged_final_reason)."""
    from airspring_core import topology
    bag, out = aborted_bag
    summary = json.loads(out.stdout)
    log = (bag.parent / summary['run_dir'] / 'logs' / 'integrator.log').read_text()
    assert topology.logged_final_reason(log) == summary['reason']
    assert re.fullmatch(r'max_stroke exceeded at step \d+.*', summary['reason'])
    assert topology.logged_final_reason(log, 'DONE') == ''
    # a reason with a '; ' of its own, and the line's optional tail
    line = ('[INFO] [1797592919.896554399] [integrator]: ' + topology.final_log_line(
        'ABORTED', 'aborted by another node: airspring run: the recorder exited with code -9; '
        'the record is incomplete', 3) + '; 2 answers kept until the recorder had them')
    assert topology.logged_final_reason(f'earlier\n{line}\nlater') == (
        'aborted by another node: airspring run: the recorder exited with code -9; the record '
        'is incomplete')
    assert topology.logged_final_reason('[INFO] [1.0] [integrator]: test started') == ''


def test_the_runs_abort_reason_is_the_monitors_then_the_bags_then_the_integrators_log(
        aborted_bag, tmp_path):
    # run._abort_reason, each source in turn, on the aborted test's own bag and log
    from airspring_integrator.run import _abort_reason
    bag, out = aborted_bag
    summary = json.loads(out.stdout)
    log = bag.parent / summary['run_dir'] / 'logs' / 'integrator.log'
    aborted = {'final_state': 'ABORTED'}
    assert _abort_reason('seen', aborted, bag, log, 1) == 'seen'
    assert _abort_reason('', aborted, bag, None, 1) == summary['reason']  # the bag's
    # no status in a bag (none written): the log's, for an integrator that exited with code 1
    none = tmp_path / 'no-bag'
    assert _abort_reason('', {'final_state': 'UNKNOWN'}, none, log, 1) == summary['reason']
    assert _abort_reason('', aborted, none, log, 1) == summary['reason']
    assert _abort_reason('', aborted, none, log, 70) == ''  # (a crash: its error is the reason)
    assert _abort_reason('', aborted, none, None, 1) == ''
    assert re.fullmatch(r'max_stroke exceeded at step \d+.*', summary['reason'])


@pytest.mark.parametrize('node', ['integrator', 'rig'])
def test_a_node_that_crashes_on_a_bug_is_named_with_its_error(tmp_path, node):
    """An uncaught exception in a node (a bug) ends its process with exit code 70, its
    traceback in its log (airspring_ros.run_nodes), and `airspring run` exits 1 naming that
    error: it is not taken for a test's abort (exit 1 of the integrator), whose reason would
    then be missing ("UNKNOWN"). The bug is injected into the node's process by a
    sitecustomize module on PYTHONPATH: its constructor raises."""
    inject = tmp_path / 'inject'
    inject.mkdir()
    module, cls = {'integrator': ('airspring_integrator.integrator_node', 'IntegratorNode'),
                   'rig': ('airspring_rig_sim.rig_node', 'RigNode')}[node]
    (inject / 'sitecustomize.py').write_text(
        'import sys\n'
        f'if sys.argv and sys.argv[0].endswith("/{node}"):\n'
        f'    from {module} import {cls}\n'
        '    def broken(self, **kw):\n'
        '        raise AttributeError("injected fault: no attribute _answer_topics")\n'
        f'    {cls}.__init__ = broken\n')
    env = {**os.environ, 'PYTHONPATH': f'{inject}:{os.environ["PYTHONPATH"]}'}
    out = airspring('run', '--case', CASE, '--bag', 'bag', '--json', '--no-plot', cwd=tmp_path,
                    env=env)
    assert out.returncode == 1, out.stderr
    summary = json.loads(out.stdout)
    error = f'{node}: AttributeError: injected fault: no attribute _answer_topics'
    # (a rig-side node's error comes as the abort `airspring run` requested, which the
    # integrator follows even when it aborts before anyone else receives its status: the reason
    # is then read from its log)
    prefix = {'integrator': '', 'rig': 'aborted by another node: airspring run: '}[node]
    assert summary['reason'] == prefix + error and summary['test_finished'] is False
    assert f'airspring: test not finished: {prefix}{error}' in out.stderr
    assert 'Traceback' not in out.stderr  # (the traceback is in the node's log)
    log = (pathlib.Path(tmp_path) / summary['run_dir'] / 'logs' / f'{node}.log').read_text()
    assert 'Traceback (most recent call last)' in log and f'File "{inject}' in log
    assert log.rstrip().endswith(f'error: AttributeError: injected fault: no attribute '
                                 f'_answer_topics')


def test_a_node_process_that_crashes_exits_70_and_one_that_refuses_a_parameter_exits_2(
        tmp_path):
    # airspring_ros.run_node: 70 for an uncaught exception (a ValueError too, once the node is
    # built and spinning), with its traceback and then one line naming it; 2 and one line for
    # a ValueError while the node is built (a bad parameter).
    template = (
        'import sys\n'
        'import airspring_ros\n'
        'from rclpy.node import Node\n'
        'class Broken(Node):\n'
        '    def __init__(self):\n'
        '        super().__init__("broken")\n'
        '        if sys.argv[1] == "build":\n'
        '            raise ValueError("parameter x must be > 0, not -1 [m]")\n'
        '        self.create_timer(0.01, self.tick)\n'
        '    def tick(self):\n'
        '        raise EXC("a bug")\n'
        'raise SystemExit(airspring_ros.run_node(Broken))\n')
    codes = {}
    for when, exc in (('build', 'ValueError'), ('spin', 'ValueError'), ('spin', 'KeyError')):
        script = tmp_path / f'{when}-{exc}.py'
        script.write_text(template.replace('EXC', exc))
        out = subprocess.run([sys.executable, str(script), when], capture_output=True,
                             text=True, timeout=60)
        codes[when, exc] = out.returncode, out.stderr.strip().splitlines()[-1]
        assert ('Traceback (most recent call last)' in out.stderr) == (when == 'spin')
    assert codes == {('build', 'ValueError'): (2, 'error: parameter x must be > 0, not -1 [m]'),
                     ('spin', 'ValueError'): (70, 'error: ValueError: a bug'),
                     ('spin', 'KeyError'): (70, "error: KeyError: 'a bug'")}


def test_report_of_an_aborted_bag_exits_1(aborted_bag, tmp_path):
    bag, _ = aborted_bag
    out = airspring('report', str(bag), '--json', cwd=tmp_path)
    assert out.returncode == 1
    summary = json.loads(out.stdout)
    assert summary['final_state'] == 'ABORTED' and summary['test_finished'] is False


def test_resume_refuses_a_finished_bag(tmp_path):
    done = airspring('run', '--case', CASE, '--bag', 'done', cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = airspring('run', '--resume', 'done', '--bag', 'again', cwd=tmp_path)
    assert out.returncode == 2
    assert 'nothing to resume' in one_line_error(out.stderr)
    assert not (tmp_path / 'again').exists()


def test_resume_refuses_a_replayed_specimen_of_another_test(aborted_bag, tmp_path):
    bag, _ = aborted_bag
    other = airspring('run', '--case', CASE, '--set', 'mass=60', '--bag', 'other', cwd=tmp_path)
    assert other.returncode == 0, other.stderr
    out = airspring('run', '--resume', str(bag), '--backend', 'replay', '--bag', 'other',
                    cwd=tmp_path)
    assert out.returncode == 2
    line = one_line_error(out.stderr)
    assert 'replays another test' in line and 'mass = 60.0 there, 50.0' in line, line


def test_typo_gets_did_you_mean_and_help_lists_every_backend(tmp_path):
    out = airspring('run', '--case', CASE, '--set', 'mas=3', cwd=tmp_path)
    assert out.returncode == 2
    assert one_line_error(out.stderr).endswith("unknown parameter 'mas' in --set "
                                               "(did you mean 'mass'?)")
    helptext = airspring('run', '--help', cwd=tmp_path).stdout
    for backend in ('sim', 'replay', 'hw'):
        assert f'{backend}:' in helptext
    version = airspring('--version', cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.strip() == 'airspring 0.1.0'


# --- Ctrl-C at any moment: 130, no traceback, nothing left running ----------------------------

def _interrupt(tmp_path, name, when, background):
    """Start a run, send SIGINT at `when` (seconds, or 'progress N'), return (code, stderr)."""
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if background else None
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.02',
                            '--bag', name], cwd=tmp_path, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, preexec_fn=pre)
    seen = set()
    lines = []
    if when == 'nodes':
        deadline = time.monotonic() + 120
        while len(descendants(run.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
        seen |= descendants(run.pid)
    elif isinstance(when, float):
        deadline = time.monotonic() + when
        while time.monotonic() < deadline:
            seen |= descendants(run.pid)
            time.sleep(0.05)
    else:
        for line in run.stderr:
            lines.append(line)
            seen |= descendants(run.pid)
            words = line.split()
            if words[:1] == ['RUNNING'] and int(words[2].split('/')[0]) >= when:
                break
    seen |= descendants(run.pid)
    run.send_signal(signal.SIGINT)
    _, rest = run.communicate(timeout=120)
    time.sleep(0.5)
    left = [p for p in seen if alive(p)]
    return run.returncode, ''.join(lines) + rest, seen, left


def _logging_fork_hook_frame():
    """The frame of logging's at-fork handler run after a fork in the parent (where a
    KeyboardInterrupt is printed as "Exception ignored", traceback and all)."""
    import logging
    import sys
    hook = getattr(logging, '_releaseLock', None) or logging._afterFork
    frames = []

    def profile(frame, event, arg):
        if event == 'call' and frame.f_code is hook.__code__:
            frames.append(frame)
    (getattr(logging, '_acquireLock', None) or logging._prepareFork)()
    sys.setprofile(profile)
    try:
        hook()
    finally:
        sys.setprofile(None)
    return frames[0]


def _fork_frame():
    """A frame seen by an at-fork handler while a real subprocess.Popen forks (its chain holds
    subprocess's _execute_child). Python runs the handlers only for a child that runs Python
    before its exec: a preexec_fn, as NodeProcess passes."""
    import sys
    frames = []
    os.register_at_fork(after_in_parent=lambda: frames.append(sys._getframe()) if
                        len(frames) == 0 else None)
    subprocess.run(['true'], check=True, preexec_fn=lambda: None)
    return frames[0]


@pytest.mark.parametrize('where', ['logging', 'popen'])
def test_a_ctrl_c_while_a_child_is_spawned_is_counted_there_and_raised_after_it(where):
    import sys
    from airspring_integrator import run
    frame = _logging_fork_hook_frame() if where == 'logging' else _fork_frame()
    assert run._spawning(frame) and not run._spawning(sys._getframe())
    before = list(run.SIGINTS)
    try:
        run._on_sigint(signal.SIGINT, frame)  # counted, not raised
        assert run.SIGINTS == [before[0] + 1, before[1]]
        with pytest.raises(KeyboardInterrupt):
            run._raise_if_interrupted()
        run._raise_if_interrupted()  # raised once only
        with pytest.raises(KeyboardInterrupt):
            run._on_sigint(signal.SIGINT, sys._getframe())  # anywhere else: raised at once
        run._raise_if_interrupted()  # and not a second time
        assert run.SIGINTS == [before[0] + 2, before[0] + 2]
    finally:
        run.SIGINTS[:] = before


@pytest.mark.parametrize('when,background', [
    (0.3, False),   # during Python's start-up and the imports
    (1.5, True),    # imports / pre-flight, started as a background job (SIGINT ignored)
    ('nodes', False),  # the node processes are starting, before step 1
    (1, False),     # the first steps
    (60, True),     # mid-run, as a background job
])
def test_ctrl_c_at_any_moment_exits_130_and_stops_everything(tmp_path, when, background):
    code, stderr, seen, left = _interrupt(tmp_path, 'bag', when, background)
    print(f'\nSIGINT at {when}: exit {code}, {len(seen)} child processes seen')
    assert code == 130, stderr
    assert 'Traceback' not in stderr and 'KeyboardInterrupt' not in stderr, stderr
    assert 'committed steps starting at step' not in stderr  # no report error instead of it
    assert left == [], left
    if when == 'nodes':
        assert len(seen) >= 3
    if isinstance(when, int) and not isinstance(when, bool):
        record = read_bag(tmp_path / 'bag')
        assert record.complete


def _import_interrupted_by_ctrl_c():
    """The exception chain of a Ctrl-C that lands while rclpy's C extension initializes (seen in
    a fresh clone's test above at 0.3 s): pybind11's ImportError caused by the KeyboardInterrupt,
    wrapped by rpyutils in another ImportError."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ctrl_c:
            raise ImportError('initialization failed') from ctrl_c
    except ImportError as failed:
        raise ImportError("The C extension '_rclpy_pybind11' isn't present on the system") \
            from failed


def test_an_import_that_a_ctrl_c_broke_is_an_interruption_and_others_are_not():
    from airspring_integrator.cli import interrupted
    with pytest.raises(ImportError) as broken:
        _import_interrupted_by_ctrl_c()
    assert interrupted(broken.value) and interrupted(KeyboardInterrupt())
    assert not interrupted(ImportError('no module named x'))
    try:
        try:
            raise ImportError('no module named x')
        except ImportError:
            raise ValueError('bad value')  # (context: an ImportError, no Ctrl-C)
    except ValueError as exc:
        assert not interrupted(exc)


def test_run_broken_by_a_ctrl_c_inside_an_import_exits_130_without_a_traceback(monkeypatch,
                                                                             capsys):
    from airspring_integrator import cli, run as runmod
    calls = []

    def broken_run(*args, **kwargs):
        calls.append(args)
        _import_interrupted_by_ctrl_c()

    monkeypatch.setattr(runmod, 'run', broken_run)
    assert cli.main(['run', '--case', CASE, '--no-plot']) == 130
    assert len(calls) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == 'airspring: interrupted' and 'Traceback' not in err
    # anything else still raises
    monkeypatch.setattr(runmod, 'run', lambda *a, **k: (_ for _ in ()).throw(ImportError('x')))
    with pytest.raises(ImportError):
        cli.main(['run', '--case', CASE, '--no-plot'])


# --- kill -9 of `airspring run` itself ---------------------------------------------------------

def _stale_fastdds(pid_files) -> dict:
    """name -> inode of those files that still exist (the same file, not one made since by a
    live participant that reuses a port number)."""
    out = {}
    for n in pid_files:
        try:
            out[n] = (pathlib.Path('/dev/shm') / n).stat().st_ino
        except FileNotFoundError:
            pass
    return out


def test_kill_9_of_run_is_reported_interrupted_and_its_shm_cleaned_by_the_next(tmp_path):
    from test_shm_cleanup import own_files

    env = dict(os.environ)
    env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)  # shared memory on, as on a stock install
    run = subprocess.Popen([AIRSPRING, 'run', '--case', CASE, '--set', 'delay=0.02',
                            '--bag', 'killed'], cwd=tmp_path, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, env=env)
    for line in run.stderr:
        if line.startswith('RUNNING'):
            break
    time.sleep(1.5)  # past the cleaner's 1 s minimum age of a lock
    own = own_files(run.pid)
    assert own, 'airspring run holds no Fast DDS shared-memory files'
    run.kill()
    run.wait()
    time.sleep(1.5)
    left = _stale_fastdds(own)
    assert left, 'the kill left nothing to clean (nothing to test)'
    report = airspring('report', 'killed', '--json', cwd=tmp_path)
    assert report.returncode == 1
    summary = json.loads(report.stdout)
    assert summary['final_state'] == 'INTERRUPTED (last status RUNNING)'
    assert summary['test_finished'] is False
    nxt = airspring('run', '--case', CASE, '--bag', 'next', cwd=tmp_path, env=env)
    assert nxt.returncode == 0, nxt.stderr
    now = _stale_fastdds(left)
    assert {n for n, ino in now.items() if ino == left[n]} == set(), now
    shutil.rmtree(tmp_path / 'next')


def test_hw_backend_with_no_device_exits_1_with_the_bridges_reason(tmp_path):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    out = airspring('run', '--case', CASE, '--backend', 'hw', '--set', f'hw.port={port}',
                    '--set', 'hw.connect_timeout=2', '--bag', 'bag', '--json', cwd=tmp_path)
    assert out.returncode == 1, out.stderr
    summary = json.loads(out.stdout)
    assert f'cannot connect to the' in summary['reason'] and \
        f'127.0.0.1:{port}' in summary['reason'] and 'Connection refused' in summary['reason']
    assert 'aborted by operator' not in out.stderr and 'restarting' not in out.stderr
    assert summary['test_finished'] is False
