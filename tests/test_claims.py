"""README claims that had no test of their own (docs/claims.md lists every claim and its test)."""

from test_failures import airspring, one_line_error


def test_table_file_is_refused_by_run_exactly_as_simulate_refuses_it(tmp_path):
    """README, exit code 2: "a parameter, a profile or table file (checked exactly as `simulate`
    checks it)". The profile has its test in tests/test_failures.py; this is the table's."""
    csv = tmp_path / 'bad.csv'
    csv.write_text('stroke_m,volume_m3\n-0.01,0.007\n0.0,abc\n0.01,0.005\n')
    sets = ['--case', 'paper-numatics', '--set', f'table={csv}']
    sim = airspring('simulate', *sets, cwd=tmp_path)
    run = airspring('run', *sets, '--bag', 'bag', cwd=tmp_path)
    assert sim.returncode == run.returncode == 2
    assert one_line_error(run.stderr) == one_line_error(sim.stderr)
    assert "'abc'" in one_line_error(run.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bad.csv']  # no bag, no run directory


def test_a_reaction_the_recorder_missed_is_the_force_the_integrators_status_committed(tmp_path):
    """README, "Crashes": should a bag still lack a step's reaction, the
    force of those steps is taken from the integrator's status, which carries the force it
    committed (the measured stroke of those steps is unknown: NaN)."""
    import math

    import airspring_ros
    from airspring_msgs.msg import DisplacementCommand, ReactionMeasurement
    from airspring_msgs.msg import TestStatus as Status  # not "Test*": pytest would collect it
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from airspring_core import topology
    from airspring_integrator.bag import BagWriter, bag_series

    stamps = iter(range(10**18, 10**18 + 1000))
    with BagWriter(tmp_path / 'bag') as writer:
        def put(name, msg):
            type_name = topology.TOPIC_TYPES[name]
            writer.write('/' + name, type_name, airspring_ros.qos(topology.TOPIC_QOS[name]),
                         next(stamps), serialize_message(msg))
        put('test_parameters', String(data='{"dt": 0.001}'))
        for n in range(5):
            put('displacement_command', DisplacementCommand(step=n, time=1e-3 * n,
                                                            stroke=n * 1e-3))
            if n not in (2, 3):  # the recorder missed the reactions of steps 2 and 3
                put('reaction', ReactionMeasurement(step=n, stroke=n * 1e-3, force=100.0 * n))
            put('status', Status(state=Status.STATE_RUNNING, step=n, stroke=n * 1e-3,
                                 force=100.0 * n + 0.25 * (n in (2, 3))))
    series = bag_series(tmp_path / 'bag')
    assert series.step.tolist() == [0, 1, 2, 3, 4]
    assert series.force.tolist() == [0.0, 100.0, 200.25, 300.25, 400.0]
    assert [math.isnan(s) for s in series.stroke] == [False, False, True, True, False]
    # ... and the record is incomplete: its report names the steps
    from airspring_integrator.bag import read_bag
    from airspring_integrator.bag.specimens import missing_steps, step_ranges
    assert missing_steps(read_bag(tmp_path / 'bag')) == {'': [2, 3]}
    assert step_ranges([2, 3]) == '2-3' and step_ranges([0, 4, 5, 9]) == '0, 4-5, 9'
    # what a report replays, or a resume goes on from: the steps before the first missing one
    from airspring_integrator.bag.specimens import before_missing, specimen_series
    whole = specimen_series(read_bag(tmp_path / 'bag'), ('',))
    assert whole.step.tolist() == [0, 1, 2, 3, 4]
    cut = before_missing(whole, missing_steps(read_bag(tmp_path / 'bag')))
    assert cut.step.tolist() == [0, 1] and cut.force[:, 0].tolist() == [0.0, 100.0]
    assert before_missing(whole, {}) is whole
    # The start's status (RUNNING, sent with the first command) carries step 0 before step 0 is
    # answered: a test aborted then lacks no committed step.
    with BagWriter(tmp_path / 'aborted') as writer:
        put('test_parameters', String(data='{"dt": 0.001}'))
        put('status', Status(state=Status.STATE_IDLE, step=0))
        put('displacement_command', DisplacementCommand(step=0, time=0.0, stroke=0.0))
        put('status', Status(state=Status.STATE_RUNNING, step=0))
        put('status', Status(state=Status.STATE_ABORTED, step=0, reason='max_stroke exceeded'))
    assert missing_steps(read_bag(tmp_path / 'aborted')) == {}


def test_a_step_committed_before_a_limits_hold_or_abort_is_checked_in_a_namespace_too(tmp_path):
    """README, exit code 1: "the bag lacks a committed step's command or reaction". The step
    committed last before a limit's HOLDING or ABORTED status (a trip on the next step's
    proposal, or on the energy balance after the step) has no RUNNING status of its own: the
    limit's status carries it. A force over its limit leaves its step uncommitted, and the
    status carries the step before. A graph run in a namespace (``__ns:=/cell2``) records its
    topics there, and is checked as the root namespace is."""
    import airspring_ros
    from airspring_msgs.msg import DisplacementCommand, ReactionMeasurement
    from airspring_msgs.msg import TestStatus as Status  # not "Test*": pytest would collect it
    from rclpy.serialization import serialize_message

    from airspring_core import topology
    from airspring_integrator.bag import BagWriter, read_bag
    from airspring_integrator.bag.specimens import missing_steps

    stamps = iter(range(10**18, 10**18 + 1000))

    def bag(name, namespace, end, lost):
        """Steps 0..5 answered, a RUNNING status for steps 0..4 (sent with the next step's
        command), then `end` (state, step); the reaction of step `lost` not recorded."""
        with BagWriter(tmp_path / name) as writer:
            def put(topic, msg):
                writer.write(f'{namespace}/{topic}', topology.TOPIC_TYPES[topic],
                             airspring_ros.qos(topology.TOPIC_QOS[topic]), next(stamps),
                             serialize_message(msg))
            for n in range(6):
                put('displacement_command', DisplacementCommand(step=n, stroke=n * 1e-3))
                if n:
                    put('status', Status(state=Status.STATE_RUNNING, step=n - 1))
                if n != lost:
                    put('reaction', ReactionMeasurement(step=n, stroke=n * 1e-3, force=1.0))
            put('status', Status(state=end[0], step=end[1], reason='a limit'))
        return missing_steps(read_bag(tmp_path / name))

    held, aborted = (Status.STATE_HOLDING, 5), (Status.STATE_ABORTED, 5)
    for namespace in ('', '/cell2'):
        tag = namespace.strip('/') or 'root'
        # step 5 committed, then a trip on step 6's proposal: its reaction is missing
        assert bag(f'{tag}-held', namespace, held, lost=5) == {'': [5]}
        assert bag(f'{tag}-aborted', namespace, aborted, lost=5) == {'': [5]}
        # an earlier step's hole, found in the namespace as at the root
        assert bag(f'{tag}-hole', namespace, aborted, lost=2) == {'': [2]}
        # step 5's force over its limit: step 5 not committed, the status carries step 4
        assert bag(f'{tag}-force', namespace, (Status.STATE_ABORTED, 4), lost=5) == {}
        assert bag(f'{tag}-whole', namespace, held, lost=None) == {}


def test_live_view_sends_non_finite_floats_as_null():
    """docs/live-view.md: "Non-finite floats are sent as `null`" (the channels' JSON)."""
    import json
    import math

    from airspring_msgs.msg import ReactionMeasurement

    from airspring_integrator.live import to_dict

    msg = ReactionMeasurement(step=7, stroke=math.nan, force=math.inf)
    text = json.dumps(to_dict(msg), allow_nan=False)  # strict JSON: no NaN/Infinity tokens
    data = json.loads(text)
    assert data['step'] == 7 and data['stroke'] is None and data['force'] is None
    assert to_dict(ReactionMeasurement(step=1, stroke=0.25, force=-3.5))['force'] == -3.5


def test_make_says_how_to_install_whichever_tool_is_missing(tmp_path):
    """README: `make` needs python3.11 with its headers, cmake and a C/C++ compiler, "and says
    how to install whichever is missing" (its `tools` target, the first thing it runs)."""
    import pathlib
    import shutil
    import subprocess
    import sys

    root = pathlib.Path(__file__).resolve().parents[1]

    make_bin = shutil.which('make')

    def make(path, python='python3.11'):
        return subprocess.run([make_bin, '--no-print-directory', '-C', str(root), 'tools',
                               f'PYTHON={python}'], capture_output=True, text=True, timeout=60,
                              env={'PATH': path, 'HOME': str(tmp_path)})

    missing = make(str(pathlib.Path(make_bin).parent), python='/nonexistent/python3.11')
    assert missing.returncode != 0
    assert 'make: /nonexistent/python3.11 not found. Install Python 3.11' in missing.stderr
    # Python 3.11 there, cmake not: a PATH that holds only python3.11 (the venv's real one).
    only = tmp_path / 'bin'
    only.mkdir()
    real = pathlib.Path(sys.executable).resolve()
    assert real.name.startswith('python3.11')
    (only / 'python3.11').symlink_to(real)
    no_cmake = make(str(only))
    if 'Python.h' in no_cmake.stderr:  # an interpreter without headers: that is the message
        assert 'Install python3.11-dev' in no_cmake.stderr
    else:
        assert no_cmake.returncode != 0
        assert 'make: cmake not found. Install it: apt-get install cmake' in no_cmake.stderr


def test_a_rig_started_without_auth_file_warns_that_it_obeys_unauthenticated_commands(tmp_path):
    """docs/safety.md: a node started without `auth_file` does not authenticate, and says so in
    its log at start (it then obeys any command that passes its limits and sequence checks:
    tests/test_sim_lifecycle.py drives such a rig)."""
    import time

    from airspring_core import interlock
    from airspring_integrator.processes import NodeProcess

    with open(tmp_path / 'rig.log', 'w') as log:
        proc = NodeProcess('airspring_rig_sim', 'rig', log=log)
        try:
            deadline = time.monotonic() + 60.0
            while time.monotonic() < deadline and 'active' not in (tmp_path / 'rig.log').read_text():
                time.sleep(0.1)
        finally:
            proc.stop()
    text = (tmp_path / 'rig.log').read_text()
    assert 'active: serving commands' in text, text
    assert interlock.UNAUTHENTICATED in ' '.join(text.split()), text


def test_a_rig_that_keeps_crashing_is_restarted_three_times_then_the_test_aborts(tmp_path):
    """README, "Crashes": `airspring run` restarts a dead rig-side node up to 3 times; a fourth
    crash ends the run with exit 1 and that reason."""
    import json
    import os
    import signal
    import subprocess
    import time

    from test_recovery import AIRSPRING, children, cmdline, wait_for_progress

    run = subprocess.Popen([AIRSPRING, 'run', '--case', 'paper-step-10kN', '--set', 'delay=0.05',
                            '--set', 'step_timeout=1', '--bag', 'bag', '--json'], cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        wait_for_progress(run, 10)
        killed = set()
        for crash in range(4):
            deadline = time.monotonic() + 60.0
            rig = []
            while not rig and time.monotonic() < deadline:
                rig = [p for p in children(run.pid) if '/lib/airspring_rig_sim/rig ' in cmdline(p)
                       and p not in killed]
                time.sleep(0.05)
            assert rig, f'no rig to kill at crash {crash + 1}'
            os.kill(rig[0], signal.SIGKILL)
            killed.add(rig[0])
            if crash < 3:
                for line in run.stderr:
                    lines.append(line)
                    if f'restarting it ({crash + 1}/3)' in line:
                        break
        stdout, rest = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    stderr = ''.join(lines) + rest
    assert run.returncode == 1, stderr
    for n in (1, 2, 3):
        assert f'rig exited with code -9; restarting it ({n}/3)' in stderr
    assert 'restarting it (4/3)' not in stderr
    assert 'rig exited with code -9 again after 3 restarts' in stderr, stderr
    assert 'Traceback' not in stderr
    if stdout.strip():
        assert json.loads(stdout)['final_state'] != 'DONE'


def printed_eq27_peak(mass, damping, stiffness, force, dt, duration) -> float:
    """Peak stroke [m] of a linear spring (R = K u, Eq. 24) under a step force, integrated with
    De Melo et al.'s Eq. 27 *as printed* and their Eq. 26 updates, from rest with a0 = F/M:

        (M + 0.25 dt² K) a1 = F - R0 - (C + dt K) v0 - 0.25 dt² M a0
        v1 = v0 + 0.5 dt (a1 + a0),   u1 = u0 + 0.5 dt (v1 + v0)

    The paper's equation transcribed as data, not the code's (corrected) scheme."""
    u, v, a, peak = 0.0, 0.0, force / mass, 0.0
    for _ in range(round(duration / dt)):
        a1 = ((force - stiffness * u - (damping + dt * stiffness) * v - 0.25 * dt ** 2 * mass * a)
              / (mass + 0.25 * dt ** 2 * stiffness))
        v1 = v + 0.5 * dt * (a1 + a)
        u, v, a = u + 0.5 * dt * (v1 + v), v1, a1
        peak = max(peak, u)
    return peak


def step_response_peak(mass, damping, stiffness, force) -> float:
    """Closed-form peak stroke [m] of an underdamped linear oscillator from rest under a step
    force: F/K (1 + exp(-zeta pi / sqrt(1 - zeta²))), zeta = C / (2 sqrt(K M))."""
    import math
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    return force / stiffness * (1.0 + math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta ** 2)))


def test_the_printed_eq27_misses_the_damped_peak_that_the_corrected_form_hits():
    """docs/newmark-derivation.md, "What the printed Eq. 27 gets wrong": on the damped Malmedahl
    case (dt = 1 ms) the code's corrected form (4) gives the closed-form peak to the printed
    0.001 mm, and the printed equation does not (it drops the C dt/2 terms)."""
    from airspring_core.experiment import Experiment
    from airspring_integrator import config

    p = config.test_parameters('paper-malmedahl')
    args = p['mass'], p['damping'], p['stiffness'], p['force']
    exact = step_response_peak(*args)
    code = float(Experiment(p).simulate().u.max())
    printed_form = printed_eq27_peak(*args, p['dt'], p['duration'])
    assert p['dt'] == 1e-3 and p['duration'] >= 0.5  # the peak is at pi/omega_d = 0.35 s
    assert abs(code - exact) < 0.5e-6
    assert exact - printed_form > 0.1e-3  # the printed form's peak is short by over 0.1 mm
    # With C = 0 the printed form differs from (4) only in the 0.25 dt² term (M for K); on the
    # same spring and mass, undamped, it too hits the closed-form peak to 0.001 mm: the 0.12 mm
    # above are the missing damping terms.
    undamped = args[0], 0.0, args[2], args[3]
    assert abs(printed_eq27_peak(*undamped, p['dt'], p['duration'])
               - step_response_peak(*undamped)) < 0.5e-6
