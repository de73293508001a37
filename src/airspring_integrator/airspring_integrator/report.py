"""Summary and plots of a recorded test, rebuilt from its bag alone (no ROS)."""

import json
import math

import numpy as np

from airspring_core import topology
from airspring_core.experiment import Experiment
from airspring_core.response import response_figures
from airspring_core.simulation import Series
from airspring_core.states import TestState
from airspring_core.stiffness import StiffnessEstimator
from airspring_integrator import bag as bagmod
from airspring_integrator.bag.specimens import before_missing, missing_steps, step_ranges
from airspring_integrator import config

def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(data, indent=None) -> str:
    """JSON of `data` with numpy values converted and NaN/inf written as null."""
    def fix(obj):
        if isinstance(obj, dict):
            return {k: fix(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [fix(v) for v in obj]
        if isinstance(obj, np.ndarray):
            return [fix(float(v)) for v in obj]
        if isinstance(obj, (np.floating,)):
            return _jsonable(float(obj))
        if isinstance(obj, (np.integer,)):
            return int(obj)
        return _jsonable(obj)
    return json.dumps(fix(data), indent=indent, sort_keys=indent is not None)


# Keys of a run summary beyond those of `airspring simulate`.
RUN_KEYS = ('bag', 'steps_per_second', 'ignored_messages', 'rejected_messages', 'complete',
            'final_state')


class TooFewSteps(ValueError):
    """A bag that holds too few committed steps for a report (its one line names the bag and
    how its test ended); `finished`: whether that test ended DONE (else the report exits 1, as
    for any test that did not finish)."""

    def __init__(self, text: str, finished: bool = False):
        super().__init__(text)
        self.finished = finished


def _reportable(record) -> dict:
    """The resolved parameters of a record that holds step 0 and at least two more steps
    (else TooFewSteps: `too_few` names the bag and how its test ended)."""
    if len(record) < 3 or record.step[0] != 0:
        raise TooFewSteps(f'it holds {len(record)} committed steps starting at step '
                          f'{record.step[0] if len(record) else "-"}, where step 0 and at least '
                          'two more are needed')
    return config.resolve(config.PARAMETERS, {k: v for k, v in record.parameters.items()
                                              if k in config.PARAMETERS})


def series_from_bag(record: 'bagmod.BagSeries') -> Series:
    """The run as a Newmark-like series: t, u (commanded stroke), r (measured force relative to
    step 0, the static preload), k (tangent the integrator used, recomputed)."""
    params = _reportable(record)
    exp = Experiment(params)
    t, u = record.t, record.stroke_command
    r = record.force - record.force[0]
    if params['stiffness_source'] == 'model':
        k = np.asarray(exp.stiffness(u), dtype=float)
    else:
        est = StiffnessEstimator(params['k_min_increment'], params['k_max_ratio'])
        k = np.empty_like(u)
        k[0] = exp.k_initial()
        for i in range(1, u.size):
            k[i] = est.estimate(u[i - 1], r[i - 1], u[i], r[i], k[i - 1])
    nan = np.full_like(u, np.nan)
    return Series(t, u, nan, nan, r, k)


def recorded_quality(record) -> dict:
    """How good the recorded SDOF test was (comfort.quality_figures): the energy balance error
    as the integrator computed and published it each step, and the tracking error of the
    recorded commanded and measured strokes, the one specimen named as the structure names
    it ('spring')."""
    from airspring_core.comfort import quality_figures
    from airspring_core.structures import sdof

    def col(a):
        return np.asarray(a, dtype=float).reshape(-1, 1)
    return quality_figures(record.energy_error, col(record.stroke_command), col(record.stroke),
                           sdof().specimens)


def report_bag(path, plot: str = None) -> dict:
    """Summary of the bag at `path` (same keys as `airspring simulate`, plus RUN_KEYS). The bag
    is read once."""
    bag = bagmod.read_bag(path)
    if bag.parameters.get('structure', 'sdof') != 'sdof':
        return report_structure(bag, plot)
    record = bagmod.bag_series(bag)
    try:
        series = series_from_bag(record)
    except TooFewSteps as exc:
        raise too_few(bag, exc) from None
    out = response_figures(series)
    out.update(recorded_quality(record))
    out['case'] = record.parameters.get('case', '')
    out['series'] = {'t': series.t, 'u': series.u, 'r': series.r, 'k': series.k,
                     'pressure': record.pressure}
    out['bag'] = str(path)
    out['complete'] = bool(record.complete)
    _mark_missing(out, missing_steps(bag, ('',)))
    out['final_state'] = final_state(record.state)
    out['test_finished'] = out['final_state'] == 'DONE'
    out.update(_rates(bag))
    if plot:
        report_figure(record, series, out, plot)
    return out


def _mark_missing(out: dict, missing: dict) -> None:
    """A record that lacks a committed step's command or reaction of a specimen (`missing`,
    from bag.specimens.missing_steps) is incomplete: `complete` False, and `missing_steps` {specimen:
    'steps as ranges'} (the SDOF's one specimen named '')."""
    if missing:
        out['complete'] = False
        out['missing_steps'] = {s: step_ranges(steps) for s, steps in missing.items()}


def too_few(bag, exc: TooFewSteps) -> TooFewSteps:
    """`exc` of the record of `bag` (a BagRecord), naming the bag and the state of the last
    status it holds (a test that aborted before its first steps)."""
    states = [int(msg.state) for _, msg in bag.topic(topology.STATUS)]
    final = final_state(states) if states else 'UNKNOWN (no status)'
    return TooFewSteps(f'bag {bag.path}: {exc} (the test ended {final})', final == 'DONE')


def final_state(states) -> str:
    """The test's final state from its recorded statuses' states (bag.STATE_NONE ignored):
    the last one's name, "INTERRUPTED (last status …)" if that one is not final, "UNKNOWN"
    if there is none."""
    states = [s for s in states if s != bagmod.STATE_NONE]
    final = TestState(states[-1]).name if states else 'UNKNOWN'
    if states and not TestState(states[-1]).final:
        # The last status said the test was going on and none followed: the run was killed
        # there (its recorder may still have closed the bag on the SIGTERM it got).
        final = f'INTERRUPTED (last status {final})'
    return final


def report_structure(path, plot: str = None) -> dict:
    """Summary of a recorded test of n DOFs and k specimens (a vehicle), from its bag alone:
    the scheme is replayed through the recorded forces (loop.recorded_run) and the figures are
    those of `airspring simulate` of the case (StructureExperiment.figures: body acceleration,
    travel and tyre load per corner, energy and tracking errors), plus RUN_KEYS."""
    from airspring_core.experiment import StructureExperiment
    from airspring_core.loop import recorded_run
    from airspring_integrator.bag import specimen_series

    bag = bagmod.as_record(path)
    record = specimen_series(bag)
    final = final_state(record.state)
    missing = missing_steps(bag, record.specimens)
    # The scheme is replayed through the recorded forces: only up to the first step missing
    record = before_missing(record, missing)
    if missing and len(record) < 3:
        first = min(int(steps[0]) for steps in missing.values())
        raise ValueError('the bag lacks committed steps ('
                         + '; '.join(f'{s} {step_ranges(v)}' for s, v in missing.items())
                         + f'): a report needs step 0 and at least two more before step '
                         f'{first}')
    try:
        params = _reportable(record)
    except TooFewSteps as exc:
        raise too_few(bag, exc) from None
    exp = StructureExperiment(params)
    run = recorded_run(params, record.stroke_command, record.stroke, record.force)
    out = exp.figures(run)
    out['case'] = record.parameters.get('case', '')
    out['specimens'] = list(record.specimens)
    out['bag'] = bag.path
    out['complete'] = bool(record.complete)
    _mark_missing(out, missing)
    out['final_state'] = final
    out['test_finished'] = out['final_state'] == 'DONE'
    out.update(_rates(bag))
    if plot:
        structure_figure(exp, run, record, out, plot)
    return out


PSD_MAX_FREQUENCY = 50.0  # [Hz] the PSD panel's range: body and wheel-hop modes, ISO 2631's band


def structure_figure(exp, run, record, summary: dict, path) -> dict:
    """report.png of a recorded vehicle test: suspension travel per corner (run and the pure
    simulation of the case), body acceleration against time and its PSD, dynamic tyre load
    per corner, force against stroke and pressure per corner, and the summary's body figures."""
    from airspring_integrator.plots import report_plot

    sim = exp.simulate()
    names = list(record.specimens)
    travel = [(f'{n} run', run.t, run.command[:, j] * 1e3) for j, n in enumerate(names)]
    travel += [(f'{n} simulate', sim.t, sim.command[:, j] * 1e3) for j, n in enumerate(names)]
    body = exp.vehicle.body if exp.vehicle is not None else 0
    panels = [
        ('(a) spring stroke from static equilibrium', 'time t [s]', 'stroke, compression + [mm]',
         travel),
        ('(b) body acceleration', 'time t [s]', 'acceleration [m/s^2]',
         [('run', run.t, run.a[:, body]), ('simulate', sim.t, sim.a[:, body])]),
    ]
    if exp.vehicle is not None:
        from airspring_core.comfort import acceleration_psd

        def psd(r):
            f, p = acceleration_psd(r.a[:, body], exp.dt)
            keep = f <= PSD_MAX_FREQUENCY
            return f[keep], p[keep]
        tyre = exp.vehicle.tyre_load(run.t, run.u, run.v)
        panels += [
            ('(c) body acceleration PSD (Welch)', 'frequency f [Hz]', 'PSD [(m/s^2)^2/Hz]',
             [('run', *psd(run)), ('simulate', *psd(sim))]),
            ('(d) dynamic tyre load', 'time t [s]', 'tyre load - static [kN]',
             [(n, run.t, tyre[:, exp.vehicle.corners[n]] * 1e-3) for n in names]),
        ]
    panels += [
        ('(e) force vs stroke', 'stroke [mm]', 'force - static [kN]',
         [(n, run.command[:, j] * 1e3, run.force[:, j] * 1e-3) for j, n in enumerate(names)]),
        ('(f) bellows pressure (measured)', 'time t [s]', 'pressure, gauge [bar]',
         [(n, record.t, record.pressure[:, j] * 1e-5) for j, n in enumerate(names)]),
    ]
    keys = ('body_acceleration_rms', 'body_acceleration_wk_rms', 'energy_error_nrms', 'steps',
            'steps_per_second', 'final_state')
    text = '\n'.join(['summary'] + [f'  {k:<26} {summary[k]:.6g}' if isinstance(summary[k], float)
                                     else f'  {k:<26} {summary[k]}' for k in keys if k in summary])
    return report_plot(panels, text, path, title=f'{summary.get("case", "")}: recorded test of '
                                                 f'{len(names)} specimens')


# Keys of the parameters shown in the report's text box, in order (those the case has).
KEY_PARAMETERS = ('mass', 'damping', 'dt', 'duration', 'model', 'p0_gauge', 'v0', 'gamma',
                  'stiffness_source', 'load', 'force')
# The load's own parameters beyond `force`, by load case.
LOAD_KEYS = {'ramp': ('rise_time',), 'sine': ('frequency',), 'profile': ('profile',),
             'base': ('profile', 'base_form')}
SUMMARY_KEYS = ('peak_displacement', 'time_of_peak', 'period', 'peak_force', 'k_min', 'k_max',
                'steps', 'steps_per_second', 'final_state', 'ignored_messages',
                'rejected_messages', 'rejected_recorded')


def _numerical(params: dict):
    """The pure numerical solution of the same case (airspring_core's Newmark with the spring
    model as the specimen) and its applied load: (Series, load callable), or (None, load) /
    (None, None) with the reason, when the case cannot be simulated."""
    try:
        exp = Experiment(params)
    except (ValueError, OSError) as exc:
        return None, None, str(exc)
    try:
        return exp.simulate(), exp.load, ''
    except (ValueError, OSError, ArithmeticError) as exc:
        return None, exp.load, str(exc)


def _text(summary: dict, params: dict, note: str) -> str:
    def fmt(v):
        if isinstance(v, float):
            return f'{v:.6g}'
        return str(v)
    units = {'peak_displacement': 'm', 'time_of_peak': 's', 'period': 's', 'peak_force': 'N',
             'k_min': 'N/m', 'k_max': 'N/m', 'steps_per_second': '1/s', 'mass': 'kg',
             'damping': 'N s/m', 'dt': 's', 'duration': 's', 'p0_gauge': 'Pa gauge',
             'v0': 'm^3', 'force': 'N', 'rise_time': 's', 'frequency': 'Hz'}
    lines = ['summary (peak_force = R(u) - R(u0))']
    for k in SUMMARY_KEYS:
        if k in summary:
            lines.append(f'  {k:<18} {fmt(summary[k])} {units.get(k, "")}'.rstrip())
    lines.append('key parameters')
    for k in KEY_PARAMETERS + LOAD_KEYS.get(params.get('load'), ()):
        if k in params and params[k] not in ('', None):
            lines.append(f'  {k:<18} {fmt(params[k])} {units.get(k, "")}'.rstrip())
    if note:
        lines.append(f'no numerical overlay: {note[:60]}')
    return '\n'.join(lines)


def report_figure(record: 'bagmod.BagSeries', series: Series, summary: dict, path) -> dict:
    """report.png of a recorded test: stroke (run and the pure numerical solution) and their
    residual, restoring force and applied load F(t), bellows pressure (set-point and measured,
    gauge), force against stroke, and the summary figures with the key parameters.

    :returns: the lines as drawn (plots.report_plot), with 'residual' [m] added: run - simulate
        stroke per recorded step (NaN where the simulation has no such step).
    """
    from airspring_integrator.plots import report_plot

    params = config.resolve(config.PARAMETERS, {k: v for k, v in record.parameters.items()
                                                if k in config.PARAMETERS})
    sim, load, note = _numerical(params)
    t, u, r = series.t, series.u, series.r
    stroke = [('run (commanded stroke)', t, u * 1e3)]
    force = [('run: R(u) - R(u0)', t, r * 1e-3)]
    loop = [('run', u * 1e3, r * 1e-3)]
    residual = np.full_like(u, np.nan)
    if sim is not None:
        steps = record.step
        ok = steps < sim.u.size
        residual[ok] = u[ok] - sim.u[steps[ok]]
        stroke.append(('simulate (Newmark, spring model)', sim.t, sim.u * 1e3))
        force.append(('simulate: R(u) - R(u0)', sim.t, sim.r * 1e-3))
        loop.append(('simulate', sim.u * 1e3, sim.r * 1e-3))
    if load is not None:
        force.append(('applied load F(t)', t, np.array([float(load(x)) for x in t]) * 1e-3))
    panels = [
        ('(a) stroke vs time', 'time t [s]', 'stroke u, compression + [mm]', stroke),
        ('(b) residual: run - simulate', 'time t [s]', 'stroke residual [um]',
         [('run - simulate', t, residual * 1e6)]),
        ('(c) restoring force and applied load', 'time t [s]', 'force [kN]', force),
        ('(d) bellows pressure', 'time t [s]', 'pressure, gauge [bar]',
         [('set-point', t, record.pressure_setpoint * 1e-5),
          ('measured', t, record.pressure * 1e-5)]),
        ('(e) force vs stroke', 'stroke u [mm]', 'R(u) - R(u0) [kN]', loop),
    ]
    drawn = report_plot(panels, _text(summary, params, note), path,
                        title=f'{summary.get("case", "")}: recorded test (steps '
                              f'{record.step[0]} to {record.step[-1]})')
    drawn['residual'] = residual
    return drawn


def _rates(bag) -> dict:
    """Of a bag (its path or BagRecord): steps_per_second (from the recorded command times),
    ignored_messages (last status), rejected_messages (commands the rig-side nodes and answers
    the integrator refused, by their LimitEvents), rejected_recorded (commands and answers the
    recorder found unauthenticated, kept under <topic>_rejected) and limit_events."""
    rec = bagmod.as_record(bag)
    commands = rec.topic('displacement_command')
    statuses = rec.topic('status')
    out = {'steps_per_second': float('nan'), 'ignored_messages': 0}
    steps = sorted({int(m.step) for _, m in commands})
    if len(commands) >= 2:
        first = commands[0][0]
        last = max(ts for ts, _ in commands)
        if last > first:
            out['steps_per_second'] = (len(steps) - 1) / ((last - first) * 1e-9)
    if statuses:
        out['ignored_messages'] = int(max(int(m.ignored_messages) for _, m in statuses))
    # The test's id (not secret) as its integrator tagged the commands; '' if unauthenticated.
    out['test_id'] = getattr(commands[-1][1], 'test_id', '') if commands else ''
    # the test's limit events, and each specimen's (/fl/limit_event, ...) of a vehicle test
    events = [(name, m) for name in rec.topics
              if name == '/limit_event' or name.endswith('/limit_event')
              for _, m in rec.topics[name]] or [('', m) for _, m in rec.topic('limit_event')]
    by_node = {}
    for topic, m in events:
        node = (topic, getattr(m, 'node', ''))
        by_node[node] = max(by_node.get(node, 0), int(getattr(m, 'rejected_messages', 0)))
    events = [m for _, m in events]
    out['rejected_messages'] = sum(by_node.values())
    out['rejected_recorded'] = sum(len(v) for k, v in rec.topics.items()
                                   if k.endswith('_rejected'))
    out['limit_events'] = [m.reason for m in events[:20]]  # each reason names its node
    return out
