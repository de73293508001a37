"""The `airspring` command line: static curves, numerical simulation, pseudo-dynamic runs.

Errors in what the user typed are one line on stderr and exit code 2, never a traceback.
Exit codes: 0 done; 1 a test aborted or its record is incomplete; 2 bad input found before
anything started; 130 interrupted (Ctrl-C), at any moment; 141 (quietly) when the reader of its
output goes away (`airspring report BAG | head`), as a shell reports it for other commands.
"""

import signal
import sys

# Ctrl-C (SIGINT) raises KeyboardInterrupt from the first instant, also when this process was
# started with SIGINT ignored (as a shell script's background job is): installed before the
# heavy imports below, which take a second or more.
signal.signal(signal.SIGINT, signal.default_int_handler)


def interrupted(exc: BaseException) -> bool:
    """Whether `exc` is a Ctrl-C's doing: a KeyboardInterrupt, or an exception raised because of
    one. A KeyboardInterrupt that lands while a C extension initializes (rclpy's, numpy's)
    comes out as an ImportError caused by it ("initialization failed")."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


try:  # noqa: E402 (after the signal handler on purpose)
    import argparse
    import csv
    import math
    import os
    import pathlib
    import re
    import shutil
    import warnings

    import numpy as np

    from airspring_core.arguments import ArgumentParser, port
    from airspring_integrator import config
    from airspring_core.experiment import Experiment, spring_from
    from airspring_core.response import response_figures
    from airspring_core.schemes.newmark import AccuracyWarning
    from airspring_integrator.report import to_json
    from airspring_core.static import solve_displacement_controlled
    from airspring_core.topology import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED
except (KeyboardInterrupt, ImportError) as exc:  # Ctrl-C during the imports: no traceback
    if not interrupted(exc):
        raise
    print('airspring: interrupted', file=sys.stderr)
    raise SystemExit(130) from None

EXIT_USAGE = 2
EXIT_FAILED = 1
VERSION = '0.1.0'
# Backends of `airspring run` (run.BACKENDS; named here so --help needs no ROS import).
RUN_BACKENDS = {'sim': 'the simulated rig, bellows and pressure controller (default)',
                'replay': 'the specimen recorded in --bag, replayed from its force-stroke record',
                'hw': 'the hardware bridge to a real test machine and pressure regulator '
                      '(Modbus TCP; `airspring device-sim` simulates them)'}


class UsageError(Exception):
    """An error in the command line: reported in one line that points to the command's --help,
    exit code 2."""


class InputError(UsageError):
    """An error in what the command line names (a file's contents, a parameter's value against
    the case): one line, exit code 2, without the --help pointer."""


def _write_csv(path, columns: dict) -> None:
    """Write `columns` to --csv `path`; an OSError names the option (a full disk)."""
    names = list(columns)
    try:
        with open(path, 'w', newline='') as f:
            w = csv.writer(f)
            w.writerow(names)
            for row in zip(*(columns[n] for n in names)):
                w.writerow([repr(float(v)) for v in row])
    except OSError as exc:
        raise OSError(f'--csv {path}: cannot write: {exc.strerror or exc}') from None


def _params(args, extra=None) -> dict:
    return config.test_parameters(args.case, args.set or (), extra)


def cmd_curve(args) -> int:
    extra = {}
    if args.stroke is not None:
        extra['curve_stroke'] = args.stroke
    if args.increment is not None:
        extra['curve_increment'] = args.increment
    p = _params(args, extra)
    spring = spring_from(p)
    top = getattr(spring, 'max_stroke', math.inf)
    if p['curve_stroke'] > top:
        given = f'--stroke {args.stroke:g}' if args.stroke is not None else \
            f'curve_stroke = {p["curve_stroke"]:g}'
        raise UsageError(f'{given} m is beyond the {p["model"]} model\'s largest stroke, '
                         f'{top:.6g} m; give a stroke up to {top:.6g} m')
    n = int(math.floor(p['curve_stroke'] / p['curve_increment'] + 1e-9))
    strokes = np.arange(n + 1) * p['curve_increment']
    sol = solve_displacement_controlled(spring, strokes)
    data = {
        'stroke': sol.strokes, 'force': sol.forces, 'stiffness': sol.stiffness,
        'pressure': np.asarray(spring.pressure_gauge(strokes), dtype=float),
        'volume': np.asarray(spring.volume(strokes), dtype=float),
    }
    if args.csv:
        _write_csv(args.csv, {'stroke_m': data['stroke'], 'force_N': data['force'],
                              'stiffness_N_per_m': data['stiffness'],
                              'pressure_gauge_Pa': data['pressure'],
                              'volume_m3': data['volume']})
    if args.plot:
        from airspring_integrator.plots import curve_plot
        curves = []
        if p['model'] != 'linear':
            for label, n_exp in (('isothermal (n = 1)', 1.0),
                                 (f'adiabatic (n = {p["gamma"] if p["gamma"] > 1 else 1.3:g})',
                                  p['gamma'] if p['gamma'] > 1.0 else 1.3)):
                other = spring_from({**p, 'gamma': n_exp})
                curves.append((label, strokes, np.asarray(other.force(strokes), dtype=float)))
        else:
            curves.append((p['model'], strokes, data['force']))
        curve_plot(curves, args.plot, title=f'{p["case"] or p["model"]}: p0 = '
                   f'{p["p0_gauge"] / 1e5:g} bar gauge')
    if args.json:
        print(to_json(data))
    else:
        print(f'# {p["case"] or "custom"}: model {p["model"]}, p0 = {p["p0_gauge"]:g} Pa gauge, '
              f'n = {p["gamma"]:g}')
        print(f'{"stroke [m]":>12} {"force [N]":>12} {"K [N/m]":>12} {"p [Pa g]":>12} '
              f'{"V [m^3]":>12}')
        for row in zip(*data.values()):
            print(' '.join(f'{v:12.6g}' for v in row))
    return 0


def run_simulation(p: dict):
    """Simulate the case with warnings collected; returns (series, summary, warnings)."""
    exp = Experiment(p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', AccuracyWarning)
        series = exp.simulate()
    msgs = sorted({str(w.message) for w in caught if issubclass(w.category, AccuracyWarning)})
    return exp, series, response_figures(series), msgs


def cmd_simulate(args) -> int:
    p = _params(args)
    if not config.is_paper_path(p):
        return simulate_structure(args, p)
    config.validate_experiment(p, simulate=False)
    exp, series, summ, msgs = run_simulation(p)
    config.refuse_coarse(p, msgs)
    for m in msgs[:1]:
        print(f'warning: {m}', file=sys.stderr)
    if args.csv:
        _write_csv(args.csv, {'time_s': series.t, 'stroke_m': series.u,
                              'velocity_m_per_s': series.v, 'acceleration_m_per_s2': series.a,
                              'restoring_force_N': series.r, 'stiffness_N_per_m': series.k})
    if args.plot:
        from airspring_integrator.plots import response_plot
        response_plot([('Newmark', series.t, series.u, series.r)], args.plot,
                      title=f'{p["case"] or "custom"}: M = {p["mass"]:g} kg, '
                      f'F = {p["force"]:g} N ({p["load"]})')
    summ.update(exp.quality(series))
    if args.json:
        out = dict(summ)
        out['case'] = p['case']
        out['series'] = {'t': series.t, 'u': series.u, 'v': series.v, 'a': series.a,
                         'r': series.r, 'k': series.k}
        print(to_json(out))
    else:
        print(f'case {p["case"] or "custom"}: {summ["steps"]} steps of {p["dt"]:g} s')
        for key, unit in (('peak_displacement', 'm'), ('time_of_peak', 's'), ('period', 's'),
                          ('peak_force', 'N'), ('k_min', 'N/m'), ('k_max', 'N/m')):
            print(f'  {key:18s} {summ[key]:.6g} {unit}')
    return 0


def simulate_structure(args, p: dict) -> int:
    """`airspring simulate` of a vehicle case, or of the SDOF on another scheme: the scheme on
    the structure with the spring model as every specimen; the figures of
    StructureExperiment.figures."""
    exp = config.validate_structure(p)
    run = exp.simulate()
    figures = exp.figures(run)
    if exp.vehicle is None:
        figures.update(response_figures(exp.sdof_series(run)))
    if args.csv:
        columns = {'time_s': run.t}
        for i, dof in enumerate(exp.structure.dofs):
            columns[f'{dof}_displacement'] = run.u[:, i]
            columns[f'{dof}_acceleration'] = run.a[:, i]
        for j, name in enumerate(exp.specimens):
            columns[f'{name}_stroke_m'] = run.measured[:, j]
            columns[f'{name}_force_N'] = run.r[:, j]
        _write_csv(args.csv, columns)
    code = 0 if run.status == 'done' else EXIT_FAILED
    if code:
        print(f'airspring: simulation {run.status}: {run.reason}', file=sys.stderr)
    if args.json:
        out = dict(figures)
        out['case'] = p['case']
        print(to_json(out))
        return code
    print(f'case {p["case"] or "custom"}: {p["structure"]} on {p["scheme"]}, '
          f'{figures["steps"]} steps of {p["dt"]:g} s, {figures["status"]}'
          + (f' ({figures["reason"]})' if figures['reason'] else ''))
    _print_figures(figures, {'structure', 'scheme', 'status', 'reason', 'steps'})
    return code


# The figures of a structure (StructureExperiment.figures), as `run` and `report` print them too.
STRUCTURE_KEYS = ('body_acceleration_rms', 'body_acceleration_wk_rms', 'suspension_travel_rms',
                  'suspension_travel_peak', 'tyre_load_rms', 'wheel_lift_fraction', 'p0_gauge',
                  'energy_error_nrms', 'energy_error_peak', 'tracking_error_nrms',
                  'tracking_error_peak', 'stability_ratio_peak')


UNITS = {'body_acceleration_rms': 'm/s^2', 'body_acceleration_wk_rms': 'm/s^2',
         'suspension_travel_rms': 'm', 'suspension_travel_peak': 'm', 'tyre_load_rms': 'N',
         'wheel_lift_fraction': '(share of the steps)', 'p0_gauge': 'Pa gauge',
         'static_spring_load': 'N', 'spring_static_force': 'N',
         'energy_error_nrms': '(of the input work)', 'energy_error_peak': '(of the input work)',
         'tracking_error_nrms': 'm', 'tracking_error_peak': 'm',
         'peak_displacement': 'm', 'time_of_peak': 's', 'period': 's', 'peak_force': 'N',
         'k_min': 'N/m', 'k_max': 'N/m'}


def _print_figures(figures: dict, skip=()) -> None:
    """One line per figure with its unit; a per-specimen mapping as 'fl 1.2, fr 1.3, ...'."""
    for key, value in figures.items():
        if key in skip or value is None:
            continue
        if isinstance(value, dict):
            value = ', '.join(f'{k} {v:.6g}' for k, v in value.items())
        elif isinstance(value, float):
            value = f'{value:.6g}'
        print(f'  {key:26s} {value} {UNITS.get(key, "")}'.rstrip())


SUMMARY_KEYS = ('peak_displacement', 'time_of_peak', 'period', 'peak_force', 'k_min', 'k_max',
                'steps')


def _print_summary(title: str, summ: dict) -> None:
    print(title)
    for key, unit in (('peak_displacement', 'm'), ('time_of_peak', 's'), ('period', 's'),
                      ('peak_force', 'N (R(u) - R(u0), restoring force above the preload)'),
                      ('k_min', 'N/m'), ('k_max', 'N/m')):
        if key in summ:
            print(f'  {key:18s} {summ[key]:.6g} {unit}')
    _print_figures({k: summ[k] for k in STRUCTURE_KEYS if k in summ})
    for key, unit in (('steps_per_second', 'steps/s'), ('ignored_messages', ''),
                      ('rejected_messages', ''), ('final_state', ''), ('test_finished', ''),
                      ('record_complete', ''),
                      ('reason', ''), ('bag', '')):
        if key in summ and summ[key] != '':
            value = f'{summ[key]:.4g}' if isinstance(summ[key], float) else summ[key]
            print(f'  {key:18s} {value} {unit}'.rstrip())


def cmd_run(args) -> int:
    from airspring_integrator.run import (PreflightError, RunError, no_bag_directory,
                                          resume_parameters, run)

    last = None
    try:
        if args.resume:
            if args.case or args.set:
                raise UsageError('--resume takes the parameters recorded in the bag; do not '
                                 'give --case or --set with it')
            if not pathlib.Path(args.resume).is_dir():
                raise UsageError(no_bag_directory(args.resume))
            p, last = resume_parameters(args.resume, args.backend, args.bag)
        else:
            p = _params(args)
        summ = run(p, backend=args.backend, bag=args.bag, quiet=False,
                   resume_last_step=last, live=_live(args), compose=args.compose,
                   plot=not args.no_plot, run_dir=args.run_dir)
    except PreflightError as exc:
        raise InputError(str(exc)) from None
    except RunError as exc:
        print(f'airspring: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return EXIT_FAILED
    code = summ.pop('exit_code')
    if args.json:
        print(to_json(summ))
    else:
        _print_summary(f'case {p["case"] or "custom"} on the {args.backend} rig: '
                       f'{summ["steps"]} steps, run directory {summ["run_dir"]}', summ)
    if code == EXIT_FAILED or code == EXIT_INTERRUPTED:
        if not summ['test_finished']:
            print(f'airspring: test not finished: {summ["reason"] or summ["final_state"]}',
                  file=sys.stderr)
        if summ.get('committed_steps') == 0:
            print('airspring: no step was committed: nothing of the test is recorded',
                  file=sys.stderr)
        elif not summ['record_complete']:
            print('airspring: warning: the record is incomplete'
                  + (f' ({summ["report_error"]})' if summ.get('report_error') else '')
                  + _missing_text(summ), file=sys.stderr)
    return code


def _missing_text(summ: dict) -> str:
    """' (committed steps without a command or reaction in the bag: fl 57-66)', or ''."""
    missing = summ.get('missing_steps') or {}
    if not missing:
        return ''
    return (' (committed steps without a command or reaction in the bag: '
            + '; '.join(f'{s} {steps}' if s else steps for s, steps in missing.items()) + ')')


# The figures `airspring batch` shows per test on the terminal (batch.csv has them all): the
# SDOF test's, then a vehicle's ride figures.
BATCH_FIGURES = ('peak_displacement', 'period', 'peak_force', 'body_acceleration_rms',
                 'body_acceleration_wk_rms')


def cmd_batch(args) -> int:
    from airspring_integrator import batch

    try:
        jobs = batch.validate_jobs(args.jobs if args.jobs is not None else
                                   batch.default_jobs())
        vary = batch.parse_vary(args.vary or ())
        tests = batch.plan(args.case or [], vary)
        out = pathlib.Path(args.out) if args.out else batch.default_dir()
        batch.check(tests, args.set or (), vary, out, jobs)
        batch.make_dir(out)
    except batch.BatchError as exc:
        raise InputError(str(exc)) from None
    print(f'airspring: batch directory {out}: {len(tests)} tests, {jobs} at a time',
          file=sys.stderr)
    try:
        rows = batch.run_batch(tests, args.set or (), out, jobs, compose=not args.separate,
                               plot=args.plot,
                               progress=lambda line: print(line, file=sys.stderr, flush=True))
    except KeyboardInterrupt:
        print(f'airspring: interrupted; the tests that ran are in {out / "batch.csv"}',
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # after the start: not bad input (the running tests are stopped)
        print(f'airspring: error: the batch stopped: {exc}', file=sys.stderr)
        return EXIT_FAILED
    code = batch.exit_code(rows)
    if args.json:
        print(to_json(rows))
    else:
        width = max(len(r['test']) for r in rows)
        for r in rows:
            why = f'  {r["reason"]}' if r['reason'] else ''
            wall = f'{r["wall_s"]:7.1f} s' if r['wall_s'] != '' else ' ' * 9
            figures = ''.join(f'  {k} {r[k]:.4g} {UNITS[k]}' for k in BATCH_FIGURES
                              if isinstance(r.get(k), float) and math.isfinite(r[k]))
            print(f'{r["test"]:{width}s}  {r["final_state"]:11s} exit {r["exit_code"]!s:3s} '
                  f'{wall}{figures}{why}')
        print(f'figures of every test: {out / "batch.csv"} (and batch.json)')
    failed = sum(r['exit_code'] != 0 for r in rows)
    if failed:
        print(f'airspring: {failed} of {len(rows)} tests did not finish with a complete record',
              file=sys.stderr)
    return code


def cmd_report(args) -> int:
    from airspring_integrator.report import TooFewSteps, report_bag

    try:
        summ = report_bag(args.bag, plot=args.plot)
    except TooFewSteps as exc:
        if exc.finished:
            raise
        # (a test that aborted before its first steps: 1, as for any test that did not finish)
        print(f'airspring: {exc}', file=sys.stderr)
        return EXIT_FAILED
    if args.json:
        print(to_json(summ))
    else:
        _print_summary(f'bag {args.bag}: case {summ["case"]}, {summ["steps"]} steps', summ)
    if summ.get('missing_steps'):
        print('airspring: warning: the record is incomplete' + _missing_text(summ),
              file=sys.stderr)
    # As for `run`: 1 when the recorded test did not finish or its record is incomplete.
    return 0 if summ['final_state'] == 'DONE' and summ['complete'] else EXIT_FAILED


def cmd_compare(args) -> int:
    from airspring_integrator.compare import compare, print_table

    out = compare(args.inputs, args.simulate or (), args.set or (), args.label or (),
                  args.reference, args.plot)
    if args.json:
        print(to_json(out))
    else:
        print_table(out)
    return 0


def cmd_replay(args) -> int:
    from airspring_integrator import replay

    argv = [args.bag, '--rate', str(args.rate)]
    if args.topics:
        argv += ['--topics', *args.topics]
    if args.wait_for_subscribers:
        argv += ['--wait-for-subscribers', str(args.wait_for_subscribers)]
    live = _live(args)
    if live is None:
        return replay.main(argv, prog='airspring')
    return replay.with_live_view(live, lambda: replay.main(argv, prog='airspring'),
                                 prog='airspring')


def cmd_operator(args) -> int:
    """Call the integrator's start_test, pause_test, resume_test or abort_test, or a rig-side
    node's activate (with the test's secret, start, resume and activate are tagged:
    operator_requests); its answer on stdout, exit 0, or a refusal on stderr, exit 1."""
    from airspring_core import auth
    from airspring_integrator import operator_requests

    if not args.timeout > 0 or not math.isfinite(args.timeout):
        raise UsageError(f'--timeout must be a finite number > 0 [s], got {args.timeout}')
    if args.namespace and not re.fullmatch(r'/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*',
                                           args.namespace):
        raise UsageError(f'--namespace {args.namespace!r} is not a ROS namespace (names of '
                         'letters, digits and _, each from a letter, joined by /)')
    if (args.action == 'activate') != (args.node is not None):
        raise UsageError('activate needs --node NODE (the rig-side node: rig, fl/rig)'
                         if args.node is None else
                         f'--node is for activate only (the integrator answers {args.action})')
    if args.node is not None and not re.fullmatch(r'[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*',
                                                  args.node):
        raise UsageError(f'--node {args.node!r} is not a node name (names of letters, digits '
                         'and _, each from a letter, joined by /: rig, fl/rig)')
    signer = auth.signer_from({auth.PARAMETER: args.auth_file or ''})
    import rclpy

    rclpy.init()
    try:
        node = rclpy.create_node('operator', namespace=args.namespace or '')
        name = (operator_requests.node_service(args.node) if args.action == 'activate' else
                operator_requests.SERVICES[args.action])
        try:
            ok, message = operator_requests.call(node, name, signer, args.timeout)
        except TimeoutError as exc:
            ok, message = False, str(exc)
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    if not ok:
        print(f'airspring: {name}: {message}', file=sys.stderr)
        return EXIT_FAILED
    print(f'{name}: {message}')
    return 0


def _live(args):
    """(host, port) of `--live [PORT]` and `--live-host`, or None."""
    if args.live is None:
        if args.live_host is not None:
            raise UsageError('--live-host needs --live')
        return None
    if not 0 < args.live <= 65535:
        raise UsageError(f'--live port must be 1..65535, got {args.live}')
    return (args.live_host or '127.0.0.1', args.live)


def _live_options(p) -> None:
    p.add_argument('--live', nargs='?', type=int, const=8765, metavar='PORT',
                   help='serve the test\'s topics to Foxglove/Lichtblick over the Foxglove '
                   'WebSocket protocol on PORT (default 8765); see docs/live-view.md')
    p.add_argument('--live-host', metavar='HOST', help='address the live view binds to (default '
                   '127.0.0.1: it can pause and abort the test)')


def cmd_rate(args) -> int:
    """Dynamic spring rate and natural frequency by the manufacturers' method (Firestone)."""
    from airspring_core.specimens.bellows import dynamic_rate
    p = _params(args)
    out = dynamic_rate(spring_from(p), args.stroke, args.half_span, args.exponent)
    out['case'] = p['case']
    if args.json:
        print(to_json(out))
        return 0
    print(f'# {p["case"] or "custom"}: model {p["model"]}, dynamic rate over '
          f'+-{out["half_span"]:g} m about stroke {out["stroke"]:g} m, n = {out["exponent"]:g}')
    for key, unit in (('K', 'N/m'), ('K_lb_per_in', 'lb/in'), ('K_tangent', 'N/m'),
                      ('f_hz', 'Hz'), ('f_cpm', 'cpm'), ('load', 'N'), ('p_gauge', 'Pa'),
                      ('area', 'm^2'), ('area_compressed', 'm^2'), ('area_extended', 'm^2'),
                      ('volume', 'm^3'), ('volume_compressed', 'm^3'),
                      ('volume_extended', 'm^3')):
        print(f'  {key:18s} {out[key]:.6g} {unit}')
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(
        prog='airspring',
        description='Pseudo-dynamic tests of air springs: static curves, numerical simulation '
                    'and (with the ROS 2 graph) runs on a simulated or real rig.')
    parser.add_argument('--version', action='version', version=f'airspring {VERSION}')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    def common(p):
        p.add_argument('--case', help='case name (' + ', '.join(config.case_names())
                       + ') or path to a case YAML file')
        p.add_argument('--set', action='append', metavar='KEY=VALUE',
                       help='override a parameter (repeatable), SI units')
        p.add_argument('--json', action='store_true', help='print JSON instead of a table')
        p.add_argument('--csv', metavar='FILE', help='also write the data as CSV')
        p.add_argument('--plot', metavar='FILE.png', help='also write a PNG plot')

    p = sub.add_parser('curve', help='static force-stroke curve of the spring')
    common(p)
    p.add_argument('--stroke', type=float, metavar='S', help='largest stroke [m]')
    p.add_argument('--increment', type=float, metavar='DS', help='stroke increment [m]')
    p.set_defaults(func=cmd_curve)

    p = sub.add_parser('rate', help='dynamic spring rate and natural frequency, the '
                       "manufacturers' way (central difference over +-1/2 in, n = 1.38)")
    p.add_argument('--case', help='case name (' + ', '.join(config.case_names()) + ')')
    p.add_argument('--set', action='append', metavar='KEY=VALUE', help='override a parameter')
    p.add_argument('--stroke', type=float, default=0.0, metavar='S',
                   help='design stroke [m], compression positive (default 0)')
    p.add_argument('--half-span', type=float, default=0.0127, metavar='H',
                   help='half span of the difference [m] (default 0.0127 = 1/2 in)')
    p.add_argument('--exponent', type=float, default=1.38, metavar='N',
                   help='polytropic exponent (default 1.38)')
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')
    p.set_defaults(func=cmd_rate)

    p = sub.add_parser('simulate', help='pure numerical Newmark solution of the test')
    common(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser('run', help='pseudo-dynamic test: the node graph on a rig, recorded to '
                                   'a bag')
    p.add_argument('--case', help='case name (' + ', '.join(config.case_names())
                   + ') or path to a case YAML file')
    p.add_argument('--set', action='append', metavar='KEY=VALUE',
                   help='override a parameter (repeatable), SI units')
    p.add_argument('--backend', default='sim',
                   help='rig backend: ' + '; '.join(f'{k}: {v}' for k, v in RUN_BACKENDS.items())
                   + '; a vehicle case takes one per corner, e.g. fl=hw,fr=sim,rl=sim,rr=sim, '
                   'with that corner\'s bridge set by --set fl.hw.host=... --set fl.hw.port=...')
    p.add_argument('--bag', metavar='PATH', help='bag directory to create (refused if it exists;'
                   ' default runs/<case>-<timestamp>/bag); with --backend replay: the recorded '
                   'test to replay')
    p.add_argument('--compose', action='store_true',
                   help='sim backend: the whole test in one process (one executor: the '
                        'recorder, the integrator and every specimen\'s rig, bellows and pressure '
                        'controller; everything still recorded); hw backend: the integrator and '
                        'both bridge nodes in one process, the recorder apart (one specimen); '
                        'a vehicle with a corner on hw: that corner\'s nodes apart, each '
                        'simulated corner\'s three nodes in one process of its own (a vehicle '
                        'with no simulated corner is refused); default: one process per node')
    p.add_argument('--run-dir', metavar='DIR', help='run directory to create for the logs, '
                   'report.png and (without --bag) the bag (refused if it exists; default '
                   'runs/<case>-<timestamp>)')
    p.add_argument('--resume', metavar='BAG', help='continue an interrupted test from the last '
                   'committed step of its bag, with the parameters recorded there')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.add_argument('--no-plot', action='store_true',
                   help='do not draw report.png (about 1 s of a short test); the summary is '
                        'the same, and `airspring report BAG --plot FILE.png` draws it later')
    _live_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser('batch', help='many simulated tests, a few at a time: every --case '
                       'times every combination of the --vary values, one table of figures',
                       description='Every --case times every combination of the --vary values '
                       'is one test: `airspring run` on the sim backend, in a process and on a '
                       'ROS domain of its own. Every test is checked before the first starts. '
                       'The batch directory gets batch.csv and batch.json (one row per test: '
                       'its values, exit code, final state, reason, wall time and figures), '
                       'each test\'s run directory and logs/. Exit codes: 0 every test finished '
                       'with a complete record, 1 one or more did not, 2 bad input (nothing '
                       'started), 130 interrupted.')
    p.add_argument('--case', action='append', help='case name (' + ', '.join(config.case_names())
                   + ') or path to a case YAML file (repeatable: each is a test, times the '
                   '--vary combinations)')
    p.add_argument('--set', action='append', metavar='KEY=VALUE',
                   help='override a parameter in every test (repeatable), SI units')
    p.add_argument('--vary', action='append', metavar='KEY=V1,V2,...',
                   help='one test per value (repeatable: every combination), SI units; a '
                   'value cannot hold a comma')
    p.add_argument('--jobs', type=int, metavar='N', help='tests at a time (default: the '
                   'number of CPUs, at most 64)')
    p.add_argument('--out', metavar='DIR', help='batch directory to create (refused if it '
                   'exists; default runs/batch-<timestamp>)')
    p.add_argument('--separate', action='store_true', help='each test\'s nodes in processes of '
                   'their own (airspring run without --compose); default: each test in one '
                   'process (airspring run --compose)')
    p.add_argument('--plot', action='store_true', help='draw each test\'s report.png (about '
                   '1 s a test; `airspring report BAG --plot FILE.png` draws one later)')
    p.add_argument('--json', action='store_true', help='print the rows as JSON')
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser('report', help='summary and plot of a recorded test, from its bag')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.add_argument('--plot', metavar='FILE.png', help='also write a PNG plot')
    p.set_defaults(func=cmd_report)

    p = sub.add_parser('compare', help='recorded tests and numerical solutions in one plot, '
                                       'with peak, period and deviations')
    p.add_argument('inputs', nargs='*', metavar='RUN_OR_BAG', help='bag or run directory')
    p.add_argument('--simulate', action='append', metavar='CASE[:KEY=VALUE,...]',
                   help='add the pure numerical solution of a case (repeatable); the --set '
                   'items apply to each, then its own KEY=VALUE items')
    p.add_argument('--set', action='append', metavar='KEY=VALUE',
                   help='parameter of every --simulate (repeatable), SI units')
    p.add_argument('--label', action='append', metavar='TEXT',
                   help='legend label of each curve in order (bags first; repeatable)')
    p.add_argument('--reference', type=int, metavar='N', help='curve number of the reference '
                   '(default: the first --simulate, else the first curve)')
    p.add_argument('--json', action='store_true', help='print the figures as JSON')
    p.add_argument('--plot', metavar='FILE.png', help='write stroke vs time and force vs stroke')
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser('replay', help='republish a bag on the ROS graph (like ros2 bag play)')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--rate', type=float, default=1.0, help='playback rate factor (default 1)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    p.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                   help='before the first message, wait until every topic has N matched '
                   'subscribers (default 0: a fixed 1 s for discovery)')
    _live_options(p)
    p.set_defaults(func=cmd_replay)

    def cmd_device_sim(args) -> int:
        # The hardware bridge's own `device_sim` executable, found through the ament index as
        # `ros2 run` would (no import: the integrator does not depend on the hardware bridge).
        import os

        from airspring_core.parameters import (HW_PARAMETERS, REGULATOR_PARAMETERS,
                                               RIG_PARAMETERS, SPRING_PARAMETERS)
        from airspring_integrator.processes import executable

        params = _params(args)
        exe = str(executable('airspring_hw_bridge', 'device_sim'))
        argv = [exe, '--host', args.host, '--port', str(args.port)]
        for p in (*SPRING_PARAMETERS, *RIG_PARAMETERS, *REGULATOR_PARAMETERS, *HW_PARAMETERS):
            key = p.name
            value = params[key]
            text = str(value).lower() if isinstance(value, bool) else (
                repr(value) if isinstance(value, float) else str(value))
            argv += ['--set', f'{key}={text}']
        for opt, values in (('--map', [args.map] if args.map else []),
                            ('--fault', args.fault or []),
                            ('--log', [args.log] if args.log else [])):
            for v in values:
                argv += [opt, v]
        sys.stdout.flush()
        os.execv(exe, argv)

    p = sub.add_parser('operator', help='start, pause, resume or abort a running test (the '
                       'integrator\'s services), or activate a held rig-side node (start, '
                       'resume and activate need the test\'s secret)')
    from airspring_integrator.operator_requests import ACTIONS as OPERATOR_ACTIONS
    p.add_argument('action', choices=sorted(OPERATOR_ACTIONS),
                   help='start and resume let the test move: with the test\'s secret they are '
                   'tagged, and the integrator refuses them untagged; pause and abort only halt '
                   'it, and anyone on the ROS domain may send them; activate (with --node) '
                   'releases a rig-side node held by a lifecycle deactivate, which with the '
                   'test\'s secret takes no ChangeState activate')
    p.add_argument('--auth-file', metavar='FILE', help='the test\'s secret: test.secret in the '
                   'run directory of `airspring run` (needed for start, resume and activate)')
    p.add_argument('--namespace', metavar='NS', help='the integrator\'s namespace (default: '
                   'none), or the namespace --node is in')
    p.add_argument('--node', metavar='NODE', help='for activate: the rig-side node (rig, '
                   'pressure_controller, bellows; fl/rig for a corner\'s)')
    p.add_argument('--timeout', type=float, default=10.0, metavar='S',
                   help='how long to wait for the integrator (or the node) [s] (default 10)')
    p.set_defaults(func=cmd_operator)

    p = sub.add_parser('device-sim', help='Modbus TCP simulator of the test machine and the '
                       'pressure regulator (the bellows physics of the case behind it)')
    p.add_argument('--case', help='case whose spring and rig parameters the devices simulate')
    p.add_argument('--set', action='append', metavar='KEY=VALUE',
                   help='override a parameter (repeatable), SI units')
    p.add_argument('--host', default='127.0.0.1', help='address to listen on (default loopback)')
    p.add_argument('--port', type=port, default=5020, help='TCP port (default 5020; 0 = any free '
                   'port, printed at start)')
    p.add_argument('--map', metavar='FILE', help='register map YAML (default: the packaged map)')
    p.add_argument('--fault', action='append', metavar='KIND[:KEY=VALUE,...]',
                   help='fault switch (repeatable): drop, freeze, nan, value, slow; e.g. '
                   'drop:at_step=50,down=2 or nan:register=force,at_step=20 (docs/hardware.md)')
    p.add_argument('--log', metavar='FILE', help='command log, JSON lines (every applied move '
                   'and set-point with its step)')
    p.set_defaults(func=cmd_device_sim)
    return parser


# What matplotlib's savefig writes, by the file's suffix.
PLOT_FORMATS = ('eps', 'jpeg', 'jpg', 'pdf', 'pgf', 'png', 'ps', 'raw', 'rgba', 'svg', 'svgz',
                'tif', 'tiff', 'webp')


def check_outputs(args) -> None:
    """A UsageError naming the option when an output file (`--csv`, `--plot FILE`, `--log`)
    cannot be written, before anything is computed: its directory is missing or not writable,
    the path is a directory, or a plot's suffix names no format matplotlib writes."""
    for option in ('csv', 'plot', 'log'):
        path = getattr(args, option, None)
        if not isinstance(path, str):  # (batch's --plot is a switch)
            continue
        out = pathlib.Path(path)
        where = out.parent if str(out.parent) else pathlib.Path('.')
        if out.is_dir():
            raise UsageError(f'--{option} {path}: is a directory, not a file')
        if out.exists():  # (written in place: a log to append to, /dev/stdout)
            if not os.access(out, os.W_OK):
                raise UsageError(f'--{option} {path}: the file is not writable')
        elif not where.is_dir():
            raise UsageError(f'--{option} {path}: directory {where} does not exist')
        elif not os.access(where, os.W_OK | os.X_OK):
            raise UsageError(f'--{option} {path}: directory {where} is not writable')
        if option == 'plot' and out.suffix.lower().lstrip('.') not in PLOT_FORMATS:
            raise UsageError(f'--plot {path}: {out.suffix or "no suffix"} is not a plot format '
                             f'(give one of .{", .".join(PLOT_FORMATS)})')
        if option == 'plot' and out.suffix.lower() == '.pgf':
            import matplotlib  # (its pgf.texsystem: xelatex unless set otherwise)
            tex = matplotlib.rcParams['pgf.texsystem']
            if not shutil.which(tex):
                raise UsageError(f'--plot {path}: the .pgf format needs {tex} (matplotlib\'s '
                                 'pgf.texsystem), which is not installed here; give .pdf or '
                                 '.svg')
    named = [(o, os.path.realpath(getattr(args, o))) for o in ('csv', 'plot', 'log')
             if isinstance(getattr(args, o, None), str)]
    for i, (a, path_a) in enumerate(named):
        for b, path_b in named[i + 1:]:
            if path_a == path_b:
                raise UsageError(f'--{a} and --{b} name the same file, {getattr(args, a)}')


def _stdout_gone() -> bool:
    """Whether the reader of standard output has gone (a pipe whose read end is closed)."""
    import select
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLERR)
        return any(event & select.POLLERR for _, event in poller.poll(0))
    except (OSError, ValueError):
        return False


def main(argv=None) -> int:
    args = None
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        check_outputs(args)
        code = args.func(args)
        sys.stdout.flush()  # (buffered output to a pipe: a reader gone shows here, not at exit)
        return code
    except BaseException as exc:
        if interrupted(exc):  # (e.g. a Ctrl-C while `run` imported rclpy: its nodes are stopped)
            print('airspring: interrupted', file=sys.stderr)
            return EXIT_INTERRUPTED
        if isinstance(exc, BrokenPipeError) and _stdout_gone():  # (`airspring report BAG | head`)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # (nor again as the interpreter exits)
            return EXIT_BROKEN_PIPE
        if not isinstance(exc, (ValueError, UsageError, FileNotFoundError, OSError)):
            raise  # (argparse's SystemExit included)
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, UsageError) and not isinstance(exc, InputError) and \
                getattr(args, 'command', None):
            msg += f' (airspring {args.command} --help)'  # (where argparse's errors point)
        print(f'airspring: error: {msg}', file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
