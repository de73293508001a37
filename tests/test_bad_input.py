"""Bad input never crashes and is never applied: message handlers, parameters, the CLI.

Property-based (hypothesis) for the loop's message handlers and for every parameter of
config.PARAMETERS; the `airspring` executable for bad command lines (one line on stderr, exit 2).
"""

import json
import math
import os
import re
import string
import shutil
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from airspring_core import loop
from airspring_integrator import config
from airspring_core.experiment import spring_from

SETTINGS = settings(max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
PARAMS = config.test_parameters('paper-step-10kN', extra={'duration': 0.05})
SPRING = spring_from(PARAMS)

NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
STEPS = st.integers(min_value=-2**63, max_value=2**63 - 1)


# --- the loop's message handlers ---------------------------------------------------------------

def answer(lp, cmd, reaction=True, pressure=True):
    """The rig's correct answers to `cmd` (noise-free spring model)."""
    out = None
    if reaction:
        out = lp.on_reaction(cmd.step, cmd.stroke, float(SPRING.force(cmd.stroke)))
    if pressure:
        out = lp.on_pressure(cmd.step, cmd.pressure_gauge, True)
    return out


def loop_at(step: int, half: str = ''):
    """A running loop awaiting `step`; `half` = 'reaction' or 'pressure': that half answered."""
    lp = loop.PseudoDynamicLoop(PARAMS)
    cmd = lp.start()
    for _ in range(step):
        cmd = answer(lp, cmd)
    assert cmd.step == step and lp.state == loop.RUNNING
    if half:
        answer(lp, cmd, reaction=half == 'reaction', pressure=half == 'pressure')
    return lp, cmd


def snapshot(lp) -> tuple:
    stepper = None if lp.stepper is None else repr(vars(lp.stepper.state))
    return (lp.state, lp.reason, repr(lp.command), repr(lp.last), repr(lp._awaited),
            lp.reference_force, lp.unsettled, repr(lp.trip), stepper)


def deliver(lp, kind, step, a, b):
    if kind == 'reaction':
        return lp.on_reaction(step, a, b)
    return lp.on_pressure(step, a, bool(b))


def assert_ignored(lp, kind, step, a, b):
    before, ignored = snapshot(lp), lp.ignored
    assert deliver(lp, kind, step, a, b) is None
    assert lp.ignored == ignored + 1
    assert snapshot(lp) == before


@SETTINGS
@given(at=st.integers(0, 49), half=st.sampled_from(['', 'reaction', 'pressure']),
       kind=st.sampled_from(['reaction', 'pressure']), a=ANY_FLOAT, b=ANY_FLOAT,
       bad=NON_FINITE, which=st.integers(0, 1))
def test_non_finite_measurement_of_the_awaited_step_is_ignored_and_counted(at, half, kind, a, b,
                                                                           bad, which):
    lp, cmd = loop_at(at, half)
    if kind == 'pressure' or which == 0:
        a = bad
    else:
        b = bad
    assert_ignored(lp, kind, cmd.step, a, b)


@SETTINGS
@given(at=st.integers(0, 49), half=st.sampled_from(['', 'reaction', 'pressure']),
       kind=st.sampled_from(['reaction', 'pressure']), step=STEPS,
       a=st.floats(-1e300, 1e300), b=st.floats(-1e300, 1e300))
def test_measurement_of_any_other_step_is_ignored_and_counted(at, half, kind, step, a, b):
    lp, cmd = loop_at(at, half)
    if step == cmd.step:
        step = cmd.step + 1
    assert_ignored(lp, kind, step, a, b)  # stale (earlier), future, negative, huge


@SETTINGS
@given(at=st.integers(0, 49), kind=st.sampled_from(['reaction', 'pressure']),
       a=ANY_FLOAT, b=ANY_FLOAT)
def test_duplicate_of_an_answered_half_is_ignored_and_counted(at, kind, a, b):
    lp, cmd = loop_at(at, half=kind)
    assert_ignored(lp, kind, cmd.step, a, b)


@SETTINGS
@given(at=st.integers(0, 49), kind=st.sampled_from(['reaction', 'pressure']),
       a=st.floats(-1e6, 1e6), b=st.floats(-1e6, 1e6))
def test_duplicate_of_a_committed_step_is_ignored_and_counted(at, kind, a, b):
    lp, cmd = loop_at(at + 1)
    assert_ignored(lp, kind, at, a, b)  # the step just committed, answered again


@SETTINGS
@given(state=st.sampled_from(['idle', 'paused', 'aborted', 'done']),
       kind=st.sampled_from(['reaction', 'pressure']), step=st.integers(-5, 60),
       a=ANY_FLOAT, b=ANY_FLOAT)
def test_measurements_outside_a_running_test_are_ignored_and_counted(state, kind, step, a, b):
    if state == 'idle':
        lp = loop.PseudoDynamicLoop(PARAMS)
    elif state == 'paused':
        lp = loop.PseudoDynamicLoop({**PARAMS, 'pause_at_step': 3})
        cmd = lp.start()
        for _ in range(4):
            cmd = answer(lp, cmd)
        assert lp.state == loop.PAUSED and cmd is None
    elif state == 'aborted':
        lp, _ = loop_at(5)
        lp.abort('operator')
    else:
        lp, cmd = loop_at(50)
        assert answer(lp, cmd) is None
        assert lp.state == loop.DONE
    assert_ignored(lp, kind, step, a, b)


@SETTINGS
@given(at=st.integers(1, 49),
       force=st.floats(PARAMS['max_force'], 1e300, exclude_min=True).flatmap(
           lambda f: st.sampled_from([f, -f])))
def test_huge_force_stops_the_loop_with_a_reason_and_no_next_command(at, force):
    lp, cmd = loop_at(at)
    assert lp.on_reaction(cmd.step, cmd.stroke, force) is None
    assert lp.on_pressure(cmd.step, cmd.pressure_gauge, True) is None
    assert lp.state == loop.ABORTED
    assert lp.trip.limit == 'max_force' and 'max_force exceeded' in lp.reason
    assert lp.command.step == cmd.step  # nothing new was commanded
    assert_ignored(lp, 'reaction', cmd.step + 1, 0.0, 0.0)


@SETTINGS
@given(at=st.integers(0, 49), stroke=st.floats(-1e3, 1e3), pressure=st.floats(-1e7, 1e7))
def test_any_finite_measured_stroke_and_pressure_is_recorded_not_integrated(at, stroke,
                                                                            pressure):
    # The integrator integrates the commanded stroke and the measured force; a negative, zero
    # or huge LVDT reading or pressure is recorded as measured and never moves the trajectory.
    lp, cmd = loop_at(at)
    ref, ref_cmd = loop_at(at)
    lp.on_reaction(cmd.step, stroke, float(SPRING.force(cmd.stroke)))
    nxt = lp.on_pressure(cmd.step, pressure, True)
    ref_next = answer(ref, ref_cmd)
    assert lp.last.measured_stroke == stroke and lp.last.pressure == pressure
    assert repr(nxt) == repr(ref_next)


# --- every parameter ---------------------------------------------------------------------------

ALL = sorted(config.PARAMETERS)


def kind_of(p):
    if isinstance(p.default, bool):
        return 'bool'
    if isinstance(p.default, int):
        return 'int'
    if isinstance(p.default, float):
        return 'float'
    return 'choice' if p.choices is not None else 'str'


def numeric(kind):
    return [n for n in ALL if kind_of(config.PARAMETERS[n]) == kind]


def valid_values(p):
    k = kind_of(p)
    if k == 'bool':
        return st.booleans()
    if k == 'choice':
        return st.sampled_from(list(p.choices))
    if k == 'str':
        return st.text(max_size=20)
    low = p.low if p.low is not None else -1e12
    high = p.high if p.high is not None else 1e12
    if k == 'int':
        return st.integers(int(math.ceil(low)), int(math.floor(high)))
    return st.floats(low, high, allow_nan=False, allow_infinity=False)


def to_text(p, value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return repr(value) if isinstance(value, float) else str(value)


def raises_naming(p, fn, *args):
    with pytest.raises(ValueError) as info:
        fn(*args)
    assert p.name in str(info.value), str(info.value)
    assert '\n' not in str(info.value)
    return str(info.value)


@SETTINGS
@given(data=st.data(), name=st.sampled_from(ALL))
def test_valid_values_round_trip_through_check_parse_and_set(data, name):
    p = config.PARAMETERS[name]
    value = data.draw(valid_values(p).filter(lambda v: '=' not in str(v) or kind_of(p) != 'str'))
    assert p.check(value) == value
    text = to_text(p, value)
    if kind_of(p) == 'str':
        assert p.parse(text) == text
        return  # --set strips surrounding blanks of free text
    assert p.parse(text) == value
    assert config.parse_sets([f'{name}={text}']) == {name: value}


@pytest.mark.parametrize('name', numeric('float') + numeric('int'))
def test_non_finite_numbers_are_refused_naming_the_parameter(name):
    p = config.PARAMETERS[name]
    for bad in (math.nan, math.inf, -math.inf):
        raises_naming(p, p.check, bad)
    for text in ('nan', 'inf', '-inf', 'NaN', 'Infinity'):
        msg = raises_naming(p, p.parse, text)
        msg2 = raises_naming(p, config.parse_sets, [f'{name}={text}'])
        assert msg2 == msg


@SETTINGS
@given(data=st.data(), name=st.sampled_from([n for n in numeric('float') + numeric('int')
                                             if config.PARAMETERS[n].low is not None
                                             or config.PARAMETERS[n].high is not None]))
def test_out_of_range_numbers_are_refused_naming_the_parameter(data, name):
    p = config.PARAMETERS[name]
    sides = [s for s, bound in (('low', p.low), ('high', p.high)) if bound is not None]
    side = data.draw(st.sampled_from(sides))
    if side == 'low':
        value = data.draw(st.floats(-1e300, p.low, exclude_max=True))
        if kind_of(p) == 'int':
            value = int(math.floor(value)) if math.floor(value) < p.low else int(p.low) - 1
    else:
        value = data.draw(st.floats(p.high, 1e300, exclude_min=True))
        if kind_of(p) == 'int':
            value = int(math.ceil(value)) if math.ceil(value) > p.high else int(p.high) + 1
    msg = raises_naming(p, p.check, value)
    assert ('>=' if side == 'low' else '<=') in msg
    raises_naming(p, p.parse, to_text(p, value))
    raises_naming(p, config.parse_sets, [f'{name}={to_text(p, value)}'])


WRONG_TYPES = st.one_of(st.none(), st.lists(st.integers(), max_size=2),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
                        st.text(max_size=10), st.binary(max_size=4))


@SETTINGS
@given(name=st.sampled_from([n for n in ALL if kind_of(config.PARAMETERS[n]) != 'str']),
       value=WRONG_TYPES)
def test_wrong_types_are_refused_naming_the_parameter(name, value):
    p = config.PARAMETERS[name]
    if kind_of(p) == 'choice' and value in p.choices:
        return
    raises_naming(p, p.check, value)
    if kind_of(p) in ('int', 'float'):
        raises_naming(p, p.check, True)  # a bool is not a number


@pytest.mark.parametrize('name', [n for n in ALL if kind_of(config.PARAMETERS[n]) == 'str'])
def test_wrong_types_for_free_text_parameters_are_refused(name):
    p = config.PARAMETERS[name]
    for bad in (None, 3, 2.5, [1], {'a': 1}):
        raises_naming(p, p.check, bad)


_DIGITS = r'\d(?:_?\d)*'
LITERAL = {  # what a number or a flag looks like, written out independently of the parser
    'int': re.compile(rf'\s*[+-]?{_DIGITS}\s*', re.A),
    'float': re.compile(rf'\s*[+-]?(?:(?:{_DIGITS}(?:\.(?:{_DIGITS})?)?|\.{_DIGITS})'
                        rf'(?:[eE][+-]?{_DIGITS})?|inf|infinity|nan)\s*', re.A | re.I),
    'bool': re.compile(r'\s*(?:true|false|1|0|yes|no)\s*', re.A | re.I),
}
LITERAL['choice'] = None


@SETTINGS
@given(name=st.sampled_from([n for n in ALL if kind_of(config.PARAMETERS[n]) in LITERAL]),
       text=st.one_of(st.text(alphabet=string.printable, max_size=12),
                      st.integers(-10**6, 10**6).map(str), st.floats().map(repr),
                      st.sampled_from(['true', ' No', 'YES ', '0', '1e3', '-inf', '.5', '1_0'])))
def test_unparsable_text_is_refused_naming_the_parameter(name, text):
    """Text that is not a literal of the parameter's kind is refused naming the parameter; a
    literal is accepted exactly when its value passes the parameter's check."""
    p = config.PARAMETERS[name]
    kind = kind_of(p)
    if kind == 'choice':
        if text in p.choices:
            assert p.parse(text) == text
        else:
            raises_naming(p, p.parse, text)
        return
    if not LITERAL[kind].fullmatch(text):
        raises_naming(p, p.parse, text)
        return
    value = {'int': int, 'float': float,
             'bool': lambda t: t.strip().lower() in ('true', '1', 'yes')}[kind](text)
    try:
        expected = p.check(value)
    except ValueError:
        raises_naming(p, p.parse, text)
        return
    got = p.parse(text)
    assert got == expected or (got != got and expected != expected)


@pytest.mark.parametrize('name', [n for n in ALL if kind_of(config.PARAMETERS[n]) != 'str'])
def test_empty_and_blank_strings_are_refused_naming_the_parameter(name):
    p = config.PARAMETERS[name]
    for text in ('', ' ', '\t'):
        raises_naming(p, p.parse, text)
        raises_naming(p, config.parse_sets, [f'{name}={text}'])


@SETTINGS
@given(item=st.text(max_size=20).filter(lambda s: '=' not in s or not s.split('=', 1)[0].strip()))
def test_malformed_set_items_are_refused(item):
    with pytest.raises(ValueError, match='--set expects KEY=VALUE'):
        config.parse_sets([item])


@SETTINGS
@given(key=st.text(min_size=1, max_size=20).filter(
    lambda s: s.strip() and '=' not in s and s.strip() not in config.PARAMETERS))
def test_unknown_parameters_are_refused_by_name(key):
    with pytest.raises(ValueError, match='unknown parameter') as info:
        config.parse_sets([f'{key}=1'])
    assert repr(key.strip()) in str(info.value)


# --- the command line --------------------------------------------------------------------------

def airspring(*args, cwd):
    from airspring_integrator.processes import executable

    return subprocess.run([str(executable('airspring_integrator', 'airspring')), *args],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


def good_bag(path):
    """A small real bag (two topics, parameters in custom_data) written with bag.BagWriter."""
    from airspring_msgs.msg import DisplacementCommand, ReactionMeasurement, TestStatus
    from rclpy.serialization import serialize_message

    from airspring_integrator.bag import KEY_TEST_PARAMETERS, BagWriter
    from airspring_core import topology
    from airspring_ros import qos

    with BagWriter(path) as w:
        w.set_custom_data(KEY_TEST_PARAMETERS, json.dumps(PARAMS))
        for n in range(3):
            w.write('/' + topology.DISPLACEMENT_COMMAND, 'airspring_msgs/msg/DisplacementCommand',
                    qos(topology.STEP_QOS), n, serialize_message(DisplacementCommand(step=n)))
            w.write('/' + topology.REACTION, 'airspring_msgs/msg/ReactionMeasurement',
                    qos(topology.STEP_QOS), n, serialize_message(ReactionMeasurement(step=n)))
            w.write('/' + topology.STATUS, 'airspring_msgs/msg/TestStatus', qos(topology.STATUS_QOS), n,
                    serialize_message(TestStatus(step=n, state=TestStatus.STATE_DONE if n == 2
                                                 else TestStatus.STATE_RUNNING)))
    return path


def corrupt_bags(tmp):
    """Bags broken in the ways a lab sees: (label, path)."""
    out = []
    d = tmp / 'garbage-db'
    d.mkdir()
    (d / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    (d / 'garbage-db_0.db3').write_bytes(b'not a database' * 100)
    out.append(('garbage metadata and database', d))
    bag = good_bag(tmp / 'truncated')
    db = next(bag.glob('*.db3'))
    db.write_bytes(db.read_bytes()[:1000])
    out.append(('truncated database', bag))
    bag = good_bag(tmp / 'bad-metadata')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: [1, 2\n')
    out.append(('unparsable metadata.yaml', bag))
    bag = good_bag(tmp / 'wrong-metadata')
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9}\n')
    out.append(('metadata.yaml without fields', bag))
    bag = good_bag(tmp / 'empty-db')
    next(bag.glob('*.db3')).write_bytes(b'')
    out.append(('empty database', bag))
    d = tmp / 'empty-dir'
    d.mkdir()
    out.append(('empty directory', d))
    f = tmp / 'a-file'
    f.write_text('hello')
    out.append(('a plain file', f))
    return out


def assert_one_line_exit_2(out, *expect):
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2, out.stderr
    assert len(lines) == 1, out.stderr
    assert 'Traceback' not in out.stderr
    assert lines[0].startswith('airspring: error: '), lines[0]
    for text in expect:
        assert text in lines[0], lines[0]


@pytest.mark.parametrize('args, expect', [
    (('simulate', '--case', 'no-such-case'), ('unknown case',)),
    (('curve', '--case', 'missing.yaml'), ('does not exist',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'mass'), ('KEY=VALUE',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', '=5'), ('KEY=VALUE',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'mass=heavy'), ('mass',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'mass='), ('mass',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'mass=nan'), ('mass', 'finite')),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'dt=-1'), ('dt',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'load=hammer'), ('load',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'no_such=1'), ('unknown parameter',)),
    (('run', '--case', 'paper-step-10kN', '--set', 'no_such=1'), ('unknown parameter',)),
    (('report', 'no-such-bag'), ('no-such-bag',)),
    (('run', '--case', 'paper-step-10kN', '--backend', 'replay', '--bag', 'no-such-bag'),
     ('no-such-bag',)),
    (('run', '--case', 'paper-step-10kN', '--backend', 'replay'), ('--bag',)),
    (('run', '--case', 'paper-step-10kN', '--backend', 'nope'), ('backend',)),
    (('curve', '--case', 'paper-fig5-adiabatic', '--stroke', '0.2'),
     ("--stroke 0.2 m is beyond the membrane model's largest stroke, 0.1 m",)),
    (('curve', '--case', 'paper-fig5-adiabatic', '--set', 'curve_stroke=10'),
     ('curve_stroke = 10 m is beyond',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'specimen_parameters={bad json'),
     ("specimen_parameters must be a JSON object {specimen: {parameter: value}}, got "
      "'{bad json'",)),
    (('run', '--case', 'paper-step-10kN', '--set', 'specimen_parameters=[1]', '--bag', 'b'),
     ("specimen_parameters must be a JSON object {specimen: {parameter: value}}, got '[1]'",)),
    (('simulate', '--case', 'full-car-bump', '--set',
      'specimen_parameters={"fl": {"hw.port": 70000}}'),
     ("specimen_parameters: specimen 'fl': hw.port must be <= 65535, got 70000",)),
    # (a spring's parameter would reach the corner's nodes only: simulate ignored it, exit 0)
    (('simulate', '--case', 'full-car-bump', '--set',
      'specimen_parameters={"fl": {"v0": 0.004}}'),
     ("specimen_parameters: specimen 'fl': v0 is not one specimen's own: only hw.* parameters "
      "are (every corner's spring is the test's spring model)",)),
    (('run', '--case', 'full-car-bump', '--set',
      'specimen_parameters={"fl": {"v0": 0.004}}', '--bag', 'b'),
     ("specimen_parameters: specimen 'fl': v0 is not one specimen's own",)),
    (('simulate', '--case', 'full-car-bump', '--set', 'fl.hw.port=70000'),
     ('--set fl.hw.port=70000: hw.port must be <= 65535, got 70000',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'pause_at_step=1.5'),
     ("pause_at_step must be an integer, got '1.5'",)),
    (('simulate', '--case', 'paper-step-10kN', '--csv', '/nonexistent/x.csv'),
     ('--csv /nonexistent/x.csv: directory /nonexistent does not exist',)),
    (('simulate', '--case', 'paper-step-10kN', '--plot', 'x.txt'),
     ('--plot x.txt: .txt is not a plot format (give one of .eps,',)),
    (('curve', '--case', 'paper-fig5-adiabatic', '--csv', '.'),
     ('--csv .: is a directory, not a file',)),
    (('operator', 'resume', '--timeout', '0'),
     ('--timeout must be a finite number > 0 [s], got 0.0',)),
    (('operator', 'resume', '--auth-file', 'no-such.secret'),
     ('auth_file no-such.secret: cannot open: No such file or directory',)),
    (('operator', 'resume', '--namespace', 'cell 2'), ("--namespace 'cell 2' is not a ROS",)),
    # (a command-line mistake found by the command's code points to its --help, as argparse's)
    (('operator', 'activate'), ('activate needs --node NODE (the rig-side node: rig, fl/rig) '
                                '(airspring operator --help)',)),
    (('operator', 'resume', '--node', 'rig'),
     ('--node is for activate only (the integrator answers resume)',)),
    (('operator', 'activate', '--node', '/fl/rig'), ("--node '/fl/rig' is not a node name",)),
    # A register map that is not there: the bridge failed at start, after the run directory.
    (('run', '--case', 'paper-step-10kN', '--backend', 'hw', '--set', 'hw.map=nofile.yaml',
      '--bag', 'b'), ('hw.map nofile.yaml: the register map does not exist',)),
    (('run', '--case', 'full-car-bump', '--backend', 'fl=hw,fr=sim,rl=sim,rr=sim', '--set',
      'fl.hw.map=/tmp', '--bag', 'b'), ('fl.hw.map /tmp: the register map is a directory',)),
    # More steps than a simulation holds in memory (it was numpy's MemoryError traceback), on
    # the paper's path and on another scheme's.
    (('simulate', '--case', 'paper-step-10kN', '--set', 'duration=1e6', '--set', 'dt=1e-9'),
     ('duration 1e+06 s / dt 1e-09 s is 1e+15 steps; a simulation keeps at most 1e+08 in '
      'memory: shorten duration or raise dt',)),
    (('simulate', '--case', 'paper-step-10kN', '--set', 'scheme=alpha_os', '--set',
      'duration=1e6', '--set', 'dt=1e-9'), ('is 1e+15 steps; a simulation keeps at most',)),
    # Two outputs in one file (the plot overwrote the CSV, exit 0).
    (('simulate', '--case', 'paper-step-10kN', '--csv', 'same.png', '--plot', 'same.png'),
     ('--csv and --plot name the same file, same.png',)),
    (('curve', '--case', 'paper-numatics', '--csv', './c.png', '--plot', 'c.png'),
     ('--csv and --plot name the same file, ./c.png',)),
])
def test_bad_command_lines_are_one_line_and_exit_2(tmp_path, args, expect):
    assert_one_line_exit_2(airspring(*args, cwd=tmp_path), *expect)
    assert os.listdir(tmp_path) == []  # nothing written, not even half an output


@pytest.mark.skipif(shutil.which('xelatex') is not None, reason='xelatex is installed: a .pgf '
                    'plot can be written here')
def test_a_pgf_plot_without_xelatex_is_refused_before_anything_is_written(tmp_path):
    # (it wrote the CSV, then gave matplotlib's traceback: 'xelatex' not found, exit 1)
    assert_one_line_exit_2(airspring('simulate', '--case', 'paper-step-10kN', '--csv', 'y.csv',
                                     '--plot', 'x.pgf', cwd=tmp_path),
                           "--plot x.pgf: the .pgf format needs xelatex (matplotlib's "
                           'pgf.texsystem), which is not installed here; give .pdf or .svg')
    assert os.listdir(tmp_path) == []


def test_a_case_file_that_sets_resume_from_is_refused_by_run(tmp_path):
    # (a resumed run's case.yaml given as --case: it passed the --set refusal and failed in the
    # integrator, exit 1, leaving the run directory)
    case = tmp_path / 'resumed.yaml'
    case.write_text("/**:\n  ros__parameters:\n    case: paper-step-10kN\n"
                    "    resume_from: /nowhere/bag\n")
    assert_one_line_exit_2(airspring('run', '--case', str(case), '--run-dir', 'r',
                                     cwd=tmp_path),
                           "resume_from is set, to /nowhere/bag (a resumed run's case file?): "
                           'a test is resumed with `airspring run --resume BAG`, which takes '
                           'every other parameter from that bag')
    assert os.listdir(tmp_path) == ['resumed.yaml']
    # The other commands take the test it describes (the bag it was resumed from is run's).
    out = airspring('simulate', '--case', str(case), '--json', cwd=tmp_path)
    assert out.returncode == 0 and json.loads(out.stdout)['steps'] == 200, out.stderr


def test_an_output_file_that_exists_is_written_in_place(tmp_path):
    """The output files' check refuses a directory that cannot be written, not a file that
    can: `--csv /dev/stdout` prints the curve."""
    out = airspring('curve', '--case', 'paper-fig5-adiabatic', '--csv', '/dev/stdout',
                    cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith('stroke_m,force_N,stiffness_N_per_m,pressure_gauge_Pa,'), \
        out.stdout[:200]


def test_bad_input_files_are_named_with_what_is_wrong_with_them(tmp_path):
    """A file where a directory is wanted, a directory where a file is, a case file that is
    not text, a bag's metadata.yaml with no database: each message says which."""
    (tmp_path / 'a-file').write_text('hello')
    (tmp_path / 'dir.yaml').mkdir()
    (tmp_path / 'bin.yaml').write_bytes(b'\xff\xfe')
    (tmp_path / 'meta-only').mkdir()
    (tmp_path / 'meta-only' / 'metadata.yaml').write_text('not: a bag\n')
    before = sorted(os.listdir(tmp_path))
    for args, text in (
            (('run', '--resume', 'a-file'), 'bag a-file is a file, not a bag directory'),
            (('run', '--case', 'paper-step-10kN', '--backend', 'replay', '--bag', 'a-file'),
             'bag a-file is a file, not a bag directory'),
            (('simulate', '--case', 'dir.yaml'), 'case file dir.yaml is a directory'),
            (('simulate', '--case', 'bin.yaml'),
             "case file bin.yaml is not UTF-8 text: byte 0 is b'\\xff'"),
            (('report', 'meta-only'),
             'meta-only is not a readable bag: it has a metadata.yaml but no .db3 or .mcap')):
        assert_one_line_exit_2(airspring(*args, cwd=tmp_path), text)
        assert sorted(os.listdir(tmp_path)) == before, args


def test_a_bad_table_csv_is_one_line_naming_the_file_and_exit_2(tmp_path):
    table = tmp_path / 'volume.csv'
    for rows, error in (('0,abc', "line 3: volume_m3 must be a number, got 'abc'"),
                        ('0', 'line 3 must have 2 values (stroke_m,volume_m3), got 1')):
        table.write_text(f'stroke_m,volume_m3\n-0.02,0.0106\n{rows}\n0.02,0.0094\n')
        out = airspring('run', '--case', 'paper-step-10kN', '--set', 'model=table', '--set',
                        f'table={table}', cwd=tmp_path)
        assert_one_line_exit_2(out)
        assert out.stderr.strip() == f'airspring: error: table {str(table)!r} {error}'


def test_corrupt_bags_are_one_line_and_exit_2_for_report_and_replay(tmp_path):
    assert airspring('report', str(good_bag(tmp_path / 'good')), cwd=tmp_path).returncode == 0
    for label, bag in corrupt_bags(tmp_path):
        for args in (('report', str(bag)), ('replay', str(bag)),
                     ('run', '--case', 'paper-step-10kN', '--backend', 'replay', '--bag',
                      str(bag))):
            out = airspring(*args, cwd=tmp_path)
            try:
                assert_one_line_exit_2(out)
            except AssertionError as exc:
                raise AssertionError(f'{label}: {" ".join(args[:1])}: {exc}') from None


def test_an_operator_request_with_no_integrator_is_one_line_and_exit_1(tmp_path):
    """`airspring operator` with no test running (no integrator on the domain): one line that
    names the service and the wait, exit 1, nothing else."""
    out = airspring('operator', 'pause', '--namespace', 'nobody_here', '--timeout', '0.5',
                    cwd=tmp_path)
    assert (out.returncode, out.stdout) == (1, '')
    assert out.stderr == ('airspring: pause_test: no integrator answers /nobody_here/pause_test '
                          'within 0.5 s\n')
    out = airspring('operator', 'activate', '--node', 'fl/rig', '--namespace', 'nobody_here',
                    '--timeout', '0.5', cwd=tmp_path)
    assert (out.returncode, out.stdout, out.stderr) == (
        1, '', 'airspring: fl/rig/activate: no node answers /nobody_here/fl/rig/activate within '
        '0.5 s\n')


def test_replay_names_itself_in_its_errors_as_airspring_replay_and_as_its_own_command(tmp_path):
    from airspring_integrator.processes import executable
    missing = str(tmp_path / 'no-bag')
    assert_one_line_exit_2(airspring('replay', missing, cwd=tmp_path), f'no bag at {missing}')
    out = subprocess.run([str(executable('airspring_integrator', 'replay')), missing],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert (out.returncode, out.stderr) == (2, f'replay: error: no bag at {missing}\n')


@pytest.mark.skipif(not os.path.exists('/dev/full'), reason='needs /dev/full (Linux)')
def test_an_output_that_fails_as_it_is_written_names_its_option(tmp_path):
    out = airspring('simulate', '--case', 'paper-step-10kN', '--set', 'duration=0.05', '--csv',
                    '/dev/full', cwd=tmp_path)
    assert_one_line_exit_2(out, '--csv /dev/full: cannot write: No space left on device')


def test_a_plot_that_cannot_be_written_names_its_file_and_closes_the_figure(tmp_path):
    from airspring_integrator import plots
    fig = plots.plt.figure()
    path = tmp_path / 'gone' / 'x.png'  # (its directory removed after the options' check)
    with pytest.raises(OSError, match=rf'^plot {re.escape(str(path))}: cannot write: No such '
                                      r'file or directory$'):
        plots.save(fig, path, dpi=80)
    assert fig.number not in plots.plt.get_fignums()


def test_a_reader_that_goes_away_ends_the_command_quietly_with_141(tmp_path):
    """`airspring report BAG | head`: once head has gone, writing raises EPIPE; the command
    ends as a shell reports a command that SIGPIPE ended (128 + 13), with nothing on stderr."""
    from airspring_integrator.processes import executable
    bag = good_bag(tmp_path / 'bag')
    plain = {k: v for k, v in os.environ.items() if k != 'PYTHONUNBUFFERED'}
    for args, env in ((('report', str(bag)), plain), (('report', str(bag), '--json'), plain),
                      (('report', str(bag)), {**plain, 'PYTHONUNBUFFERED': '1'})):
        # (buffered, the output goes out at the command's end; unbuffered, with each line)
        proc = subprocess.Popen([str(executable('airspring_integrator', 'airspring')), *args],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                cwd=tmp_path, env=env)
        proc.stdout.close()  # the reader is gone before the first line
        err = proc.stderr.read()
        assert (proc.wait(timeout=120), err) == (141, ''), args


def test_compare_of_records_without_a_peak_or_a_period_prints_dashes_not_nan(tmp_path):
    """A record that never moved (all strokes 0) has no period and no peak to be relative to:
    the table prints "-" and the JSON null (before: a ZeroDivisionError's traceback; and a
    record too short for a period printed "nan +nan%")."""
    bag = good_bag(tmp_path / 'still')
    out = airspring('compare', str(bag), str(bag), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[2:] == [
        '     0.000        -           -        -         0.000  run still'] * 2
    curves = json.loads(airspring('compare', str(bag), str(bag), '--json',
                                  cwd=tmp_path).stdout)['curves']
    assert [(c['period'], c['peak_displacement_deviation'], c['period_deviation'],
             c['max_stroke_difference_relative']) for c in curves] == [(None,) * 4] * 2
