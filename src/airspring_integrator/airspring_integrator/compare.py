"""`airspring compare`: several recorded tests and pure numerical solutions in one plot (no ROS).

Each curve is either a recorded test (a bag, or a run directory holding one: the committed steps,
rebuilt as `airspring report` does) or a pure numerical solution (`--simulate CASE[:K=V,...]`,
the `airspring simulate` of that case with the common `--set` items, then the spec's own). For
every curve: peak stroke, time of peak, period, steps, and the deviation from the reference curve
(`--reference N`, default the first numerical solution, else the first curve): relative peak and
period deviations and the largest stroke difference over the common time span, relative to the
reference's peak.
"""

import math
import pathlib
from typing import Sequence

import numpy as np

from airspring_core.experiment import Experiment
from airspring_core.response import response_figures
from airspring_integrator import bag as bagmod
from airspring_integrator import config
from airspring_integrator.report import TooFewSteps, series_from_bag

FIGURES = ('peak_displacement', 'time_of_peak', 'period', 'steps')


def _bag_path(path: str) -> pathlib.Path:
    p = pathlib.Path(path)
    if (p / 'metadata.yaml').is_file():
        return p
    if (p / 'bag' / 'metadata.yaml').is_file():
        return p / 'bag'
    raise FileNotFoundError(f'{path} is neither a bag nor a run directory holding one')


def _label_of_bag(path: pathlib.Path, params: dict) -> str:
    name = path.parent.name if path.name == 'bag' else path.name
    if params.get('specimen_gas') == 'state':
        return f'run {name}: gas state, regulator={params.get("regulator")}'
    return f'run {name}'


def parse_simulate(spec: str, sets: Sequence[str]) -> tuple:
    """`CASE[:K=V,K=V]` -> (label, resolved parameters); `sets` apply first, the spec's last."""
    case, _, rest = spec.partition(':')
    own = [item for item in rest.split(',') if item.strip()] if rest else []
    if not case:
        raise ValueError(f'--simulate expects CASE[:KEY=VALUE,...], got {spec!r}')
    params = config.test_parameters(case, list(sets) + own)
    scheme = SCHEME_LABELS.get(params['scheme'], params['scheme'])
    label = f'{scheme} {params["case"] or case}' + (f' ({", ".join(own)})' if own else '')
    return label, params


# How a curve's label names its integration scheme.
SCHEME_LABELS = {'newmark': 'Newmark', 'alpha_os': 'alpha-OS',
                 'explicit_newmark': 'explicit Newmark'}


def simulated(spec: str, params: dict):
    """The Series of `--simulate spec` (resolved `params`): the paper's SDOF on Newmark
    (Experiment) or on another scheme (StructureExperiment, as `airspring simulate` runs it);
    ValueError for a vehicle (compare draws one spring's stroke and force) or a simulation
    that stops before the end (a scheme's stability hold), naming the spec."""
    if params['structure'] != 'sdof':
        raise ValueError(f'--simulate {spec}: compare draws the stroke and force of one spring '
                         f'(structure sdof), not of a {params["structure"]}; compare its runs\' '
                         f'bags, or see airspring simulate --case {params["case"] or "..."}')
    if config.is_paper_path(params):
        config.validate_experiment(params, simulate=False)
        return Experiment(params).simulate()
    exp = config.validate_structure(params)
    run = exp.simulate()
    if run.status != 'done':
        raise ValueError(f'--simulate {spec}: the simulation {run.status}: {run.reason}')
    return exp.sdof_series(run)


def compare(inputs: Sequence[str] = (), simulate: Sequence[str] = (), sets: Sequence[str] = (),
            labels: Sequence[str] = (), reference: int = None, plot: str = None) -> dict:
    """Figures of every curve and their deviations from the reference; writes `plot` if given."""
    curves = []  # (label, source, t, u, r)
    for item in inputs:
        path = _bag_path(item)
        record = bagmod.bag_series(path)
        try:
            series = series_from_bag(record)
        except TooFewSteps as exc:
            raise ValueError(f'bag {path}: {exc}') from None
        curves.append((_label_of_bag(path, record.parameters), str(path), series))
    first_sim = len(curves)
    for spec in simulate:
        label, params = parse_simulate(spec, sets)
        curves.append((label, f'simulate {spec}', simulated(spec, params)))
    if not curves:
        raise ValueError('compare needs at least one bag, run directory or --simulate CASE')
    if len(labels) > len(curves):
        raise ValueError(f'{len(labels)} --label given for {len(curves)} curves')
    curves = [(labels[i] if i < len(labels) else c[0], c[1], c[2]) for i, c in enumerate(curves)]
    if reference is None:
        reference = first_sim if first_sim < len(curves) else 0
    if not 0 <= reference < len(curves):
        raise ValueError(f'--reference must be a curve number 0..{len(curves) - 1}, got '
                         f'{reference}')
    figures = [{'label': label, 'source': source,
                **{k: response_figures(s)[k] for k in FIGURES}} for label, source, s in curves]
    ref, ref_series = figures[reference], curves[reference][2]
    for f, (_, _, s) in zip(figures, curves):
        for key in ('peak_displacement', 'period'):
            f[f'{key}_deviation'] = (f[key] / ref[key] - 1.0) if _known(f[key]) and \
                _known(ref[key]) and ref[key] != 0 else None
        t_end = min(s.t[-1], ref_series.t[-1])
        keep = s.t <= t_end
        u_ref = np.interp(s.t[keep], ref_series.t, ref_series.u)
        f['max_stroke_difference'] = float(np.max(np.abs(s.u[keep] - u_ref)))
        # (None against a reference that never moved: no scale to be relative to)
        f['max_stroke_difference_relative'] = f['max_stroke_difference'] / abs(
            ref['peak_displacement']) if _known(ref['peak_displacement']) and \
            ref['peak_displacement'] != 0 else None
    out = {'reference': ref['label'], 'curves': figures}
    if plot:
        compare_plot([(label, s, i >= first_sim) for i, (label, _, s) in enumerate(curves)],
                     plot)
        out['plot'] = str(plot)
    return out


def compare_plot(curves, path) -> None:
    """(a) stroke vs time, (b) restoring force vs stroke; numerical solutions dashed, one
    legend under both panels. `curves`: (label, Series, is_simulation)."""
    from airspring_integrator import plots  # (Agg, no display)
    plt = plots.plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 4.2))
    for label, s, sim in curves:
        style = {'ls': '--', 'lw': 1.2} if sim else {'lw': 1.8}
        (line,) = ax1.plot(s.t, s.u * 1e3, label=label, **style)
        ax2.plot(s.u * 1e3, s.r * 1e-3, color=line.get_color(), **style)
    ax1.set_xlabel('time t [s]')
    ax1.set_ylabel('stroke u, compression positive [mm]')
    ax1.set_title('(a) stroke vs time')
    ax2.set_xlabel('stroke u [mm]')
    ax2.set_ylabel('restoring force R(u) - R(u0) [kN]')
    ax2.set_title('(b) force vs stroke')
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.4)
    fig.legend(loc='lower center', ncol=2, fontsize='small', frameon=False)
    fig.tight_layout(rect=(0, 0.06 * ((len(curves) + 1) // 2) + 0.02, 1, 1))
    plots.save(fig, path, dpi=80)


def _known(v) -> bool:
    """Whether figure `v` was found: not None nor NaN (a record too short for a period has
    none; the JSON says null, the table "-")."""
    return v is not None and math.isfinite(v)


def print_table(out: dict) -> None:
    print(f'reference: {out["reference"]}')
    print(f'{"peak [mm]":>10} {"dev":>8} {"period [ms]":>11} {"dev":>8} {"max |du| [mm]":>13}  '
          'curve')
    for f in out['curves']:
        def pct(v):
            return f'{v * 100:+7.2f}%' if _known(v) else '       -'
        period = f'{f["period"] * 1e3:11.3f}' if _known(f['period']) else f'{"-":>11}'
        print(f'{f["peak_displacement"] * 1e3:10.3f} {pct(f["peak_displacement_deviation"])} '
              f'{period} {pct(f["period_deviation"])} '
              f'{f["max_stroke_difference"] * 1e3:13.3f}  {f["label"]}')
