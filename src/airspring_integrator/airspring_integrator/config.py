"""The parameters of a pseudo-dynamic test, case files, and `--set KEY=VALUE` (no ROS).

The same names are the `airspring --set` keys, the keys of the case files and the ROS parameters
of the nodes. Case files are ROS parameter files (`/**: ros__parameters: {...}`), so every node
also runs standalone with `--ros-args --params-file case.yaml`.
"""

import difflib
import json
import math
import importlib.resources
import pathlib
import warnings
from typing import Mapping, Sequence

import yaml

from airspring_core.loads import LOAD_CASES
from airspring_core.parameters import (GAS_PARAMETERS, Param, REGULATOR_PARAMETERS,
                                       RIG_PARAMETERS,
                                       SAFETY_PARAMETERS, SPRING_PARAMETERS, HW_PARAMETERS,
                                       ROAD_PARAMETERS, VEHICLE_PARAMETERS, check_gas, resolve,
                                       table_by_name)

TEST_PARAMETERS = (
    Param('case', '', '', 'name of the test case'),
    Param('mass', 50.0, 'kg', 'virtual mass M', low=1e-9),
    Param('damping', 0.0, 'N s/m', 'virtual viscous damping C (vehicles: the suspension damper '
          'of every corner)', low=0.0),
    Param('load', 'step', '', 'load case', choices=tuple(LOAD_CASES)),
    Param('force', 10000.0, 'N', 'step/ramp force or sine amplitude, compression positive',
          low=-1e7, high=1e7),
    Param('rise_time', 0.01, 's', 'rise time of the ramp load', low=1e-9),
    Param('frequency', 1.0, 'Hz', 'frequency of the sine load', low=1e-9),
    Param('profile', '', '', 'CSV of a force profile (time_s, force_N) or a base excitation '
          '(time_s, displacement_m)'),
    Param('base_form', 'relative', '', 'equivalent force of a base excitation',
          choices=('relative', 'absolute')),
    Param('t0', 0.0, 's', 'time at which the load starts', low=0.0),
    Param('dt', 0.001, 's', 'integration time step', low=1e-9, high=10.0),
    Param('duration', 0.2, 's', 'simulated duration of the test', low=1e-9, high=1e6),
    Param('allow_coarse_dt', False, '', 'accept a dt above the Eq. 28 accuracy bound '
          '(0.1 x the natural period; the response is then inaccurate)'),
    Param('u0', 0.0, 'm', 'initial stroke (static equilibrium), compression positive'),
    Param('stiffness_source', 'model', '', 'tangent stiffness for the Newmark predictor: the '
          'spring model or measured increments (Eq. 22)', choices=('model', 'measured')),
    Param('k_initial', 0.0, 'N/m', 'tangent stiffness of the first step; 0 = model at u0',
          low=0.0),
    Param('k_min_increment', 1e-6, 'm', 'Eq. 22 guard: smallest stroke increment used',
          low=0.0),
    Param('k_max_ratio', 10.0, '1', 'Eq. 22 guard: largest ratio between successive tangents',
          low=1.0),
    Param('step_timeout', 5.0, 's', 'watchdog: hold (and re-send the command) when no '
          'measurement arrives for the awaited step within this wall-clock time', low=1e-3),
    Param('abort_timeout', 30.0, 's', 'watchdog: abort when the awaited step is still '
          'unanswered after this wall-clock time', low=1e-3),
    Param('wait_for_nodes', 'rig,pressure_controller', '', 'comma-separated node names the '
          'integrator waits for before it starts'),
    Param('pause_at_step', 0, '', 'pause the test after this step (0 = never); resume with the '
          'resume_test service', low=0),
    Param('resume_from', '', '', 'bag of an interrupted test to continue from its last '
          'committed step (set by airspring run --resume)', read_only=True),
    Param('autostart', True, '', 'start the test as soon as the nodes are there (else wait for '
          'the start service)'),
    Param('specimen_parameters', '', '', 'parameters of one specimen\'s nodes, JSON '
          '{specimen: {name: value}}; `--set fl.hw.port=5021` sets hw.port of corner fl\'s '
          'nodes only (hw.* parameters)'),
    Param('curve_stroke', 0.05, 'm', 'largest stroke of the static force-stroke curve', low=0.0),
    Param('curve_increment', 0.005, 'm', 'stroke increment of the static curve', low=1e-9),
)

# Everything a test is made of: the integrator declares all of it (so the parameters it records
# are a complete description of the test), each simulated node declares its own table.
PARAMETERS = table_by_name(SPRING_PARAMETERS, GAS_PARAMETERS, TEST_PARAMETERS,
                           VEHICLE_PARAMETERS, ROAD_PARAMETERS, SAFETY_PARAMETERS, RIG_PARAMETERS,
                           REGULATOR_PARAMETERS, HW_PARAMETERS)


class CaseError(ValueError):
    """A case that cannot be found or read."""


def case_dir() -> pathlib.Path:
    """Directory of the installed case files."""
    return pathlib.Path(str(importlib.resources.files('airspring_integrator') / 'cases'))


def case_names() -> list:
    return sorted(p.stem for p in case_dir().glob('*.yaml'))


def case_path(name: str) -> pathlib.Path:
    """Path of case `name` (an installed case, or a path to a YAML file)."""
    path = pathlib.Path(name)
    if path.suffix in ('.yaml', '.yml'):
        if not path.is_file():
            raise CaseError(f'case file {name} is a directory, not a YAML file' if path.exists()
                            else f'case file {name} does not exist')
        return path
    path = case_dir() / f'{name}.yaml'
    if not path.is_file():
        raise CaseError(f'unknown case {name!r} (known: {", ".join(case_names())})')
    return path


def read_case(name: str) -> dict:
    """The parameter values of a case file (its `/**` or first node's ros__parameters)."""
    path = case_path(name)
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError as exc:
        raise CaseError(f'case file {path} is not UTF-8 text: byte {exc.start} is '
                        f'{exc.object[exc.start:exc.start + 1]!r}') from None
    except OSError as exc:
        raise CaseError(f'case file {path} cannot be read: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise CaseError(f'case file {path} is not valid YAML: {exc}'.splitlines()[0]) from None
    if not isinstance(data, dict) or not data:
        raise CaseError(f'case file {path} holds no ROS parameters')
    section = data.get('/**', next(iter(data.values())))
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
        raise CaseError(f'case file {path} has no ros__parameters section')
    values = dict(section['ros__parameters'])
    values.setdefault('case', path.stem)
    return values


# Parameters that a `--set` item (or a batch's `--vary`) must not give, and why.
NOT_SET = {
    'case': 'the case is chosen with --case (a name or a case YAML file); its name is not a '
            'parameter (setting it would only relabel another case\'s test)',
    'resume_from': 'a test is resumed with `airspring run --resume BAG`, which takes every '
                   'other parameter from that bag',
}


def parse_sets(items: Sequence[str]) -> dict:
    """`KEY=VALUE` strings -> typed values, checked against the parameter table."""
    out = {}
    per_specimen: dict = {}
    for item in items:
        if '=' not in item or not item.split('=', 1)[0].strip():
            raise ValueError(f'--set expects KEY=VALUE, got {item!r}')
        key, text = (s.strip() for s in item.split('=', 1))
        specimen, _, name = key.partition('.')
        if key not in PARAMETERS and name.startswith('hw.') and name in PARAMETERS:
            # one specimen's hardware bridge (its host, port, ...): run.specimen_nodes
            try:
                value = PARAMETERS[name].parse(text)
            except ValueError as exc:
                raise ValueError(f'--set {key}={text}: {exc}') from None
            per_specimen.setdefault(specimen, {})[name] = value
            continue
        if key not in PARAMETERS:
            raise ValueError(f'unknown parameter {key!r} in --set{did_you_mean(key)}')
        if key in NOT_SET:
            raise ValueError(f'--set {key}={text}: {NOT_SET[key]}')
        out[key] = PARAMETERS[key].parse(text)
    if per_specimen:
        out['specimen_parameters'] = json.dumps(per_specimen, sort_keys=True)
    return out


def specimen_parameters(params: Mapping) -> dict:
    """The test's `specimen_parameters`, {specimen: {parameter: value}}, each value checked as
    the parameter's own; a ValueError naming the parameter and its text when it is not that
    JSON (the specimens themselves are the test's: run.specimen_nodes checks the names)."""
    text = params.get('specimen_parameters') or ''
    if not text.strip():
        return {}
    shape = 'a JSON object {specimen: {parameter: value}}'
    try:
        own = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f'specimen_parameters must be {shape}, got {text!r}: {exc.msg} at '
                         f'character {exc.pos}') from None
    if not isinstance(own, dict) or not all(isinstance(v, dict) for v in own.values()):
        raise ValueError(f'specimen_parameters must be {shape}, got {text!r}')
    for name, values in own.items():
        for key, value in values.items():
            if key not in PARAMETERS:
                raise ValueError(f'specimen_parameters: unknown parameter {key!r} of specimen '
                                 f'{name!r}{did_you_mean(key)}')
            if not key.startswith('hw.'):
                # (the corner's nodes would take it, but neither the integrator's model of
                # the test nor `simulate` would: their figures were those without it)
                raise ValueError(f'specimen_parameters: specimen {name!r}: {key} is not one '
                                 f'specimen\'s own: only hw.* parameters are (every corner\'s '
                                 f'spring is the test\'s spring model)')
            try:
                PARAMETERS[key].check(value)
            except ValueError as exc:
                raise ValueError(f'specimen_parameters: specimen {name!r}: {exc}') from None
    return own


def did_you_mean(key: str) -> str:
    """' (did you mean 'x'?)' for the closest known parameter names, or a pointer to the list."""
    close = difflib.get_close_matches(key, list(PARAMETERS), n=3, cutoff=0.6)
    if close:
        return ' (did you mean ' + ' or '.join(repr(c) for c in close) + '?)'
    return f' (known: {", ".join(sorted(PARAMETERS))})'


# Above this many steps `validate_experiment(simulate=True)` checks the Eq. 28 bound at u0 only
# (the pure simulation of 100,000 steps takes ~20 s on the 2-core build VM); the integrator's
# stepper still logs an AccuracyWarning if the tangent later rises past it.
PATH_CHECK_MAX_STEPS = 20000


def validate_experiment(params: Mapping, simulate: bool = True):
    """Check a resolved test as `airspring simulate` and `airspring run` both need it: build its
    numbers (spring, load, profile file, step count) and refuse a dt above the Eq. 28 accuracy
    bound unless `allow_coarse_dt` is set (at u0, and along the pure numerical solution when
    `simulate` and the test has at most PATH_CHECK_MAX_STEPS steps). Returns the Experiment
    (the StructureExperiment of a vehicle, see validate_structure); ValueError names the
    cause."""
    from airspring_core.experiment import Experiment
    from airspring_core.schemes.newmark import AccuracyWarning, dt_max

    check_gas(params)
    specimen_parameters(params)
    if params['structure'] != 'sdof':  # a vehicle: one specimen per corner (loop, run.py)
        return validate_structure(params)
    if params['scheme'] != 'newmark':
        validate_structure(params)
        return Experiment(dict(params))
    exp = Experiment(dict(params))
    if params.get('allow_coarse_dt'):
        return exp
    k0 = exp.k_initial()
    bound = dt_max(exp.mass, k0)
    if exp.dt > bound:
        raise ValueError(f'dt = {exp.dt:g} s exceeds the Eq. 28 accuracy bound dt_max = '
                         f'{bound:.4g} s (0.1 x the natural period for M = {exp.mass:g} kg, '
                         f'K = {k0:.4g} N/m at u0); use dt <= {bound:.4g} s or set '
                         'allow_coarse_dt=true')
    if simulate and exp.n_steps <= PATH_CHECK_MAX_STEPS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', AccuracyWarning)
            exp.simulate()
        refuse_coarse(params, [str(w.message) for w in caught
                               if issubclass(w.category, AccuracyWarning)])
    return exp


def is_paper_path(params: Mapping) -> bool:
    """True for the paper's SDOF on Newmark (Experiment, the loop's path)."""
    return params['structure'] == 'sdof' and params['scheme'] == 'newmark'


def validate_structure(params: Mapping):
    """Build a case of n DOFs or another scheme (StructureExperiment) and its scheme, so a
    scheme that refuses to start (explicit_newmark above omega dt = 2) or an unbalanced case is
    refused before anything runs. Returns the StructureExperiment; ValueError names the
    cause."""
    from airspring_core.experiment import StructureExperiment
    from airspring_core.schemes.newmark import AccuracyWarning, dt_max
    exp = StructureExperiment(dict(params))
    with warnings.catch_warnings():  # the Eq. 28 bound is checked below, in one line
        warnings.simplefilter('ignore', AccuracyWarning)
        exp.scheme()
    if not params.get('allow_coarse_dt'):
        s, k0 = exp.structure, exp.k_initial()
        omega = s.omega_max(k0)
        bound = dt_max(1.0, omega ** 2)
        if exp.dt > bound:
            raise ValueError(f'dt = {exp.dt:g} s exceeds the Eq. 28 accuracy bound dt_max = '
                             f'{bound:.4g} s (0.1 x the shortest natural period of the '
                             f'{s.name}, {2 * math.pi / omega:.4g} s at u0); use dt <= '
                             f'{bound:.4g} s or set allow_coarse_dt=true')
    return exp


def refuse_coarse(params: Mapping, accuracy_warnings: Sequence[str]) -> None:
    """ValueError with the first Eq. 28 warning of a simulation, unless allow_coarse_dt."""
    if accuracy_warnings and not params.get('allow_coarse_dt'):
        raise ValueError(f'{accuracy_warnings[0]} during the test (the Eq. 28 accuracy bound); '
                         'use a smaller dt or set allow_coarse_dt=true')


def test_parameters(case: str = None, sets: Sequence[str] = (),
                    extra: Mapping = None) -> dict:
    """Every test parameter: defaults <- case file <- `--set` items <- `extra`, all checked."""
    values = read_case(case) if case else {}
    values.update(parse_sets(sets))
    values.update(extra or {})
    params = resolve(PARAMETERS, values)
    specimen_parameters(params)  # (its JSON, checked by every command that takes the test)
    return params


def write_case(params: Mapping, path: pathlib.Path) -> None:
    """Write `params` as a ROS parameter file usable with --params-file."""
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(params)}}, sort_keys=True))
