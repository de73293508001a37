"""Drift checks of figures the README and docs print from the code's own commands.

Each test reads the figures from the document itself and compares them with what the named
command gives today, to the printed digits (half a unit of the last digit). They check that the
documents say what the code does, not that the code is right: the physics behind these figures is
checked elsewhere (tests/test_vehicle_cases.py against the linearised quarter car and the lever
rule, src/airspring_core/test/test_dynamic_rate.py against the manual's formula by hand). They are
drift checks, not counted as physics.
"""

import json
import pathlib
import re
import subprocess

import pytest

from airspring_core.experiment import make_experiment
from airspring_core.specimens import bellows as bm
from airspring_core.specimens.tabulated import DATA_DIR
from airspring_integrator import config
from airspring_integrator.processes import executable

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text()
VEHICLE_DOC = (ROOT / 'docs' / 'vehicle-cases.md').read_text()
RATE_DOC = (ROOT / 'docs' / 'dynamic-rate.md').read_text()


def printed(text: str) -> tuple:
    """A printed number -> (value, half a unit of its last digit); '1,076', '1.5e-7', '0.8'."""
    text = text.replace(',', '')
    mantissa, _, exponent = text.partition('e')
    decimals = len(mantissa.partition('.')[2])
    scale = 10.0 ** int(exponent) if exponent else 1.0
    return float(text), 0.5 * 10.0 ** -decimals * scale


def assert_printed(text: str, value: float, what: str) -> None:
    number, half = printed(text)
    assert abs(value - number) <= half * (1 + 1e-9), f'{what}: printed {text}, code {value!r}'


def airspring(*args):
    out = subprocess.run([str(executable('airspring_integrator', 'airspring')), *args],
                         capture_output=True, text=True, timeout=180, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def vehicle_rows() -> dict:
    rows = {}
    for line in VEHICLE_DOC.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if cells and re.fullmatch(r'(quarter|full)-car-[\w-]+', cells[0]):
            rows[cells[0]] = cells[1:]
    return rows


ROWS = vehicle_rows()


def per_corner(cell: str) -> list:
    """'8.55 / 25.8' -> [('corner', ['8.55', '25.8'])]; 'fl 3.53 / 11.1, rl 3.64 / 10.3' ->
    [('fl', [...]), ('rl', [...])]."""
    out = []
    for part in cell.split(','  if re.match(r'[a-z]{2} ', cell) else '\0'):
        words = part.split()
        corner = words.pop(0) if words[0].isalpha() else 'corner'
        out.append((corner, [w for w in words if w != '/']))
    return out


def test_vehicle_cases_table_lists_the_three_shipped_cases():
    assert sorted(ROWS) == ['full-car-bump', 'full-car-iso8608-B', 'quarter-car-iso8608-C']


@pytest.mark.parametrize('case', sorted(ROWS))
def test_drift_check_vehicle_cases_table(case):
    """docs/vehicle-cases.md, "The shipped cases": each figure is `airspring simulate --case`'s
    (run here in-process through the same Experiment)."""
    body, wk, travel, tyre, lift, energy = ROWS[case]
    exp = make_experiment(config.test_parameters(case))
    fig = exp.figures(exp.simulate())
    assert fig['status'] == 'done'
    assert_printed(body, fig['body_acceleration_rms'], 'body a RMS')
    assert_printed(wk, fig['body_acceleration_wk_rms'], 'Wk RMS')
    for corner, (rms, peak) in per_corner(travel):
        assert_printed(rms, fig['suspension_travel_rms'][corner] * 1e3, f'{corner} travel RMS')
        assert_printed(peak, fig['suspension_travel_peak'][corner] * 1e3, f'{corner} peak')
    for corner, (value,) in per_corner(tyre):
        assert_printed(value, fig['tyre_load_rms'][corner], f'{corner} tyre load RMS')
    lifts = fig['wheel_lift_fraction']
    if lift == '0':
        assert max(lifts.values()) == 0.0
    else:
        side, value, percent = lift.split()
        assert side == 'rear' and percent == '%'
        assert lifts['fl'] == lifts['fr'] == 0.0
        for corner in ('rl', 'rr'):
            assert_printed(value, 100.0 * lifts[corner], f'{corner} wheel lift')
    assert_printed(energy, fig['energy_error_peak'], 'energy error peak')


def test_drift_check_readme_quarter_car_sentence_is_the_table_row():
    """The README's quarter-car-iso8608-C sentence prints the table's row (checked above)."""
    body, wk, travel, tyre, lift, energy = ROWS['quarter-car-iso8608-C']
    (rms, peak), = [v for _, v in per_corner(travel)]
    sentence = ' '.join(README.split())
    for text in (f'body acceleration RMS {body} m/s^2 (Wk-weighted {wk})',
                 f'suspension travel RMS {rms} mm and peak {peak} mm',
                 f'dynamic tyre load RMS {tyre} N', 'no wheel lift' if lift == '0' else lift,
                 f'energy balance error peak {energy}'):
        assert text in sentence, text


def test_drift_check_readme_paper_step_simulate_figures():
    """README: `airspring simulate --case paper-step-10kN` gives 0.0786918 m peak and 0.082146 s
    period."""
    m = re.search(r'gives ([\d.]+) m peak\s+and ([\d.]+) s period', README)
    assert m, 'the sentence moved'
    sim = airspring('simulate', '--case', 'paper-step-10kN', '--json')
    assert_printed(m.group(1), sim['peak_displacement'], 'peak')
    assert_printed(m.group(2), sim['period'], 'period')


def _rate_figures(pattern: str) -> tuple:
    m = re.search(pattern, ' '.join(RATE_DOC.split()))
    assert m, f'the sentence moved: {pattern}'
    return m.groups()


def test_drift_check_dynamic_rate_numatics_and_paper_case():
    """docs/dynamic-rate.md, "The shipped Numatics table": `airspring rate --case
    paper-numatics` and `--case paper-step-10kN`."""
    k, kt, rel, f, cpm, load = _rate_figures(
        r'K = ([\d,]+) N/m, K_tangent = ([\d,]+) N/m \(n = 1\.38, \+([\d.]+) %\), '
        r'f = ([\d.]+) Hz = ([\d.]+) cpm at the ([\d,]+) N design load')
    out = airspring('rate', '--case', 'paper-numatics', '--json')
    assert_printed(k, out['K'], 'K')
    assert_printed(kt, out['K_tangent'], 'K_tangent')
    assert_printed(rel, 100.0 * (out['K'] / out['K_tangent'] - 1.0), 'K / K_tangent')
    assert_printed(f, out['f_hz'], 'f')
    assert_printed(cpm, out['f_cpm'], 'cpm')
    assert_printed(load, out['load'], 'load')
    k, f, cpm = _rate_figures(r'paper-step-10kN`: K = ([\d,]+) N/m, f = ([\d.]+) Hz = ([\d.]+) cpm')
    out = airspring('rate', '--case', 'paper-step-10kN', '--json')
    assert_printed(k, out['K'], 'K')
    assert_printed(f, out['f_hz'], 'f')
    assert_printed(cpm, out['f_cpm'], 'cpm')
    rel, = _rate_figures(r'with n = 1\.38 the ½ in difference is ([\d.]+) % above the tangent')
    spring = bm.make_spring({'gamma': 1.38})
    assert_printed(rel, 100.0 * (bm.dynamic_rate(spring)['K'] / float(spring.stiffness(0.0))
                                 - 1.0), 'membrane rate above tangent')


def test_drift_check_dynamic_rate_firestone_table():
    """docs/dynamic-rate.md, the Airmount #22 table's `airspring rate` column."""
    k, k_lb, load, cpm, hz, chart = _rate_figures(
        r'\| K \| [^|]+ \| ([\d,]+) N/m = ([\d,.]+) lb/in [^|]*\| \| load at design height \| '
        r'[^|]+ \| ([\d,]+) N \| \| natural frequency \| [^|]+ \| ([\d.]+) cpm, ([\d.]+) Hz \| '
        r'\| chart reading \| 106 cpm \| \+([\d.]+) %')
    out = airspring('rate', '--set', 'model=table', '--set',
                    f'table={DATA_DIR / "firestone_22_example.csv"}', '--set',
                    'p0_gauge=528138.4', '--set', 'p_ambient=101352.9', '--json')
    assert_printed(k, out['K'], 'K')
    assert_printed(k_lb, out['K_lb_per_in'], 'K [lb/in]')
    assert_printed(load, out['load'], 'load')
    assert_printed(cpm, out['f_cpm'], 'cpm')
    assert_printed(hz, out['f_hz'], 'Hz')
    assert_printed(chart, 100.0 * (out['f_cpm'] / 106.0 - 1.0), 'against the chart')


def test_drift_check_safety_shipped_cases_energy_error_peak():
    """docs/safety.md: "the shipped cases peak at 7.0e-5, paper-fig5-adiabatic" (the energy
    balance error of `airspring simulate --case` of every shipped case, against the 1e-2
    default of max_energy_error)."""
    doc = ' '.join((ROOT / 'docs' / 'safety.md').read_text().split())
    m = re.search(r'the shipped cases peak at ([\d.e-]+), ([\w-]+)\)', doc)
    assert m, 'the sentence moved'
    cases = sorted(p.stem for p in (ROOT / 'src' / 'airspring_integrator' /
                                    'airspring_integrator' / 'cases').glob('*.yaml'))
    assert len(cases) == 8
    peaks = {c: airspring('simulate', '--case', c, '--json')['energy_error_peak'] for c in cases}
    worst = max(peaks, key=peaks.get)
    assert worst == m.group(2), peaks
    assert_printed(m.group(1), peaks[worst], 'largest energy error peak')


def test_drift_check_readme_stock_install_pins_are_requirements_txt():
    """README, stock Jazzy: the `pip install` line pins what requirements.txt pins, and pymodbus's
    minor version named in the text is that pin's."""
    m = re.search(r'`pip install ((?:[\w.-]+==[\w.]+ ?)+)`', README)
    assert m, 'the line moved'
    pins = dict(p.split('==') for p in m.group(1).split())
    assert sorted(pins) == ['foxglove-sdk', 'pymodbus', 'rosbags']
    required = dict(line.split('==') for line in (ROOT / 'requirements.txt').read_text().split()
                    if '==' in line and not line.startswith('#'))
    for name, version in pins.items():
        assert required[name] == version, name
    minor = '.'.join(pins['pymodbus'].split('.')[:2])
    assert f'pymodbus {minor} and foxglove-sdk' in ' '.join(README.split())


BELLOWS_DOC = (ROOT / 'docs' / 'bellows-derivation.md').read_text()


def _table(doc: str, first_header: str) -> dict:
    """The markdown table whose header starts with `first_header`: first cell -> other cells."""
    lines = doc.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f'| {first_header} |'))
    rows = {}
    for ln in lines[start + 2:]:
        if not ln.startswith('|'):
            break
        cells = [c.strip() for c in ln.strip().strip('|').split('|')]
        rows[cells[0].strip('`')] = cells[1:]
    return rows


def _number(cell: str) -> str:
    """'+0.5423' -> '0.5423', '−1.43 %' -> '-1.43', '6 418' -> '6418', '1.378×10⁷' -> '1.378e7'."""
    cell = cell.replace('−', '-').replace('+', '').replace(' %', '').replace('\u202f', '')
    cell = cell.replace('×10⁷', 'e7')
    return cell.replace(' ', '')


def test_drift_check_bellows_geometry_table():
    """docs/bellows-derivation.md, "Figures for r = 0.05 m, R = 0.2 m": A(0), A(50 mm) and
    dA/ds(0) of each geometry (the slope by a central difference of `area`)."""
    rows = _table(BELLOWS_DOC, 'geometry')
    assert sorted(rows) == ['arc', 'membrane', 'membrane_as_printed', 'membrane_exact']
    assert (bm.DEFAULTS['meridian_radius'], bm.DEFAULTS['ring_radius']) == (0.05, 0.2)
    a_membrane = bm.make_spring({'model': 'membrane'}).area(0.0)
    for model, (a0, a50, slope, rel) in rows.items():
        spring = bm.make_spring({'model': model})
        h = 1e-6
        assert_printed(a0, spring.area(0.0), f'{model} A(0)')
        assert_printed(a50, spring.area(0.05), f'{model} A(50 mm)')
        assert_printed(_number(slope), (spring.area(h) - spring.area(-h)) / (2 * h),
                       f'{model} dA/ds')
        if rel != '—':
            assert_printed(_number(rel), 100.0 * (spring.area(0.0) / a_membrane - 1.0),
                           f'{model} A(0) vs membrane')


def test_drift_check_bellows_shell_table():
    """docs/bellows-derivation.md, section 6: the paper wall's A and D, the shell's bending and
    membrane stiffness and their ratios to the pneumatic K(0) (adiabatic, isothermal)."""
    from airspring_core.specimens import shell

    text = ' '.join(BELLOWS_DOC.split())
    m = re.search(r'A = ([\d.]+)×10⁷ N/m, D = ([\d.]+) N·m', text)
    assert m, 'the sentence moved'
    membrane_rigidity, bending_rigidity = shell.laminate_stiffness(shell.PAPER_WALL)
    assert_printed(m.group(1) + 'e7', membrane_rigidity, 'A')
    assert_printed(m.group(2), bending_rigidity, 'D')
    header = next(ln for ln in BELLOWS_DOC.splitlines() if ln.startswith('| part |'))
    k_ad, k_iso = re.search(r'adiabatic ([\d ]+) \| vs isothermal ([\d ]+) \|', header).groups()
    k_adiabatic = float(bm.make_spring({}).stiffness(0.0))  # the default gamma, 1.3
    k_isothermal = float(bm.make_spring({'gamma': 1.0}).stiffness(0.0))
    assert_printed(_number(k_ad), k_adiabatic, 'pneumatic K(0), adiabatic')
    assert_printed(_number(k_iso), k_isothermal, 'pneumatic K(0), isothermal')
    parts = _table(BELLOWS_DOC, 'part')
    wall = shell.ShellStiffness(0.05, 0.2)
    k, vs_ad, vs_iso = parts['bending']
    assert_printed(_number(k), wall.bending_stiffness, 'bending K_shell')
    assert_printed(_number(vs_ad), 100.0 * wall.bending_stiffness / k_adiabatic, 'bending/ad')
    assert_printed(_number(vs_iso), 100.0 * wall.bending_stiffness / k_isothermal, 'bending/iso')
    k, vs_ad, vs_iso = parts['membrane (hoop)']
    assert_printed(_number(k), wall.membrane_stiffness, 'membrane K_shell')
    assert_printed(vs_ad.rstrip('×'), wall.membrane_stiffness / k_adiabatic, 'membrane/ad')
    assert_printed(vs_iso.rstrip('×'), wall.membrane_stiffness / k_isothermal, 'membrane/iso')
    force = re.search(r'\(([\d.]+) kN at s = 0\.05 m\)', text).group(1)
    assert_printed(force, wall.membrane_stiffness * 0.05 * 1e-3, 'membrane force at 50 mm')


def test_drift_check_bellows_numatics_table():
    """docs/bellows-derivation.md, Sec. 7: the shipped table's figures with p0 = 4 bar gauge,
    n = 1.3, absolute gas law, M = 100 kg, F = 1500 N; the undamped peak from the energy balance
    of the text, integral_0^u (F(x) - F(0)) dx = F u (not from `simulate`)."""
    import numpy as np
    from scipy.optimize import brentq

    from airspring_core.experiment import Experiment

    p = config.test_parameters('paper-numatics')
    assert (p['p0_gauge'], p['gamma'], p['mass'], p['force']) == (4e5, 1.3, 100.0, 1500.0)
    assert p['p_ambient'] > 0  # the absolute gas law
    spring = Experiment(p).spring
    f0 = float(spring.force(0.0))

    def work(u):
        x = np.linspace(0.0, u, 4001)
        return np.trapezoid(np.array([float(spring.force(v)) for v in x]) - f0, x) - p['force'] * u
    u = brentq(work, 1e-3, 0.05, xtol=1e-12)
    k0, ku = float(spring.stiffness(0.0)), float(spring.stiffness(u))
    kmean = 0.5 * (k0 + ku)
    figures = [k0, 1e3 * u, ku, kmean, (float(spring.force(u)) - f0) / u, float(spring.force(u)) - f0,
               2.0 * np.pi * np.sqrt(p['mass'] / kmean), 1e3 * 2.0 * p['force'] / kmean]
    header = next(i for i, ln in enumerate(BELLOWS_DOC.splitlines()) if ln.startswith('| K(0) |'))
    row = BELLOWS_DOC.splitlines()[header + 2]
    cells = [c.strip() for c in row.strip().strip('|').split('|')]
    assert len(cells) == len(figures) == 8
    for cell, value in zip(cells, figures):
        number = re.match(r'[\d ]+(?:\.\d+)?', cell).group(0).strip()
        assert_printed(_number(number), value, cell)


def test_drift_check_claims_md_names_tests_that_exist():
    """docs/claims.md: every test file and test function it names exists (a `::name` without a
    file belongs to the file named before it)."""
    text = (ROOT / 'docs' / 'claims.md').read_text()
    current = None
    named = 0
    for token in re.findall(r'`([^`]+)`', text):
        path, _, name = token.partition('::')
        if path:
            if not re.fullmatch(r'(tests|src/[\w]+/test)/test_\w+\.py', path):
                continue
            current = ROOT / path
            assert current.is_file(), path
        elif current is None:
            continue
        if name:
            function = name.split('[')[0]
            assert re.search(rf'^def {function}\(', current.read_text(), re.M), token
            named += 1
    assert named >= 40


REPRO_DOC = ' '.join((ROOT / 'docs' / 'paper-reproduction.md').read_text().split())


def _repro(pattern: str) -> tuple:
    m = re.search(pattern, REPRO_DOC)
    assert m, f'the sentence moved: {pattern}'
    return tuple(g.replace(',', '') for g in m.groups())


def test_drift_check_paper_reproduction_prose_figures():
    """docs/paper-reproduction.md: the prose figures that are not a row of its tables (those rows
    have test_reproduction.py's drift checks): Sec. 2's volume and force ratios, Sec. 3's Eq. 12
    terms, energy balance at the peak and tangent at the paper's Umax, Sec. 5's two periods."""
    import math

    import numpy as np

    from airspring_core.experiment import Experiment

    n14, = _repro(r'n = 1\.4 would give ([\d.]+)\)')
    assert_printed(n14, 2.0 ** 1.4, '2^1.4')
    frac, frac_fig5 = _repro(r'at s = 50 mm the volume is still ([\d.]+) % of V0 \(([\d.]+) % with '
                             r'V0 = 22\.44 L\)')
    default = bm.make_spring({})
    assert_printed(frac, 100.0 * default.volume(0.05) / default.volume(0.0), 'volume at 50 mm')
    iso = Experiment(config.test_parameters('paper-fig5-isothermal')).spring
    adi = Experiment(config.test_parameters('paper-fig5-adiabatic')).spring
    assert iso.volume(0.0) == pytest.approx(0.02244, abs=5e-6)
    assert_printed(frac_fig5, 100.0 * iso.volume(0.05) / iso.volume(0.0), 'Fig. 5 volume at 50 mm')
    f_iso, f_adi = _repro(r'the forces rise more \(([\d.]+)× and ([\d.]+)×\)')
    assert_printed(f_iso, iso.force(0.05) / iso.force(0.0), 'isothermal force ratio')
    assert_printed(f_adi, adi.force(0.05) / adi.force(0.0), 'adiabatic force ratio')

    p = config.test_parameters('paper-step-10kN')
    exp = Experiment(p)
    spring = exp.spring
    first, gas = _repro(r'= P dA/ds = \+([\d,]+) N/m has the right sign after all, and the gas '
                        r'term is P A\(0\)²/V0 = ([\d,]+) N/m with V0 = 36\.05 L')
    h = 1e-7
    assert_printed(first, p['p0_gauge'] * (spring.area(h) - spring.area(-h)) / (2 * h), 'P dA/ds')
    assert_printed(gas, p['p0_gauge'] * spring.area(0.0) ** 2 / spring.volume(0.0), 'gas term')
    u_text, work, fu = _repro(r'the integral at u = ([\d.]+) mm is ([\d.]+) J against F u = '
                              r'([\d.]+) J')
    u = float(exp.simulate().u.max())
    assert_printed(u_text, 1e3 * u, 'peak stroke')
    x = np.linspace(0.0, u, 4001)
    f0 = float(spring.force(0.0))
    assert_printed(work, np.trapezoid(np.array([float(spring.force(v)) for v in x]) - f0, x),
                   'work at the peak')
    assert_printed(fu, p['force'] * u, 'F u')
    k_umax, = _repro(r'at u = 60\.1 mm the same spring has K = ([\d,]+) N/m')
    assert_printed(k_umax, float(spring.stiffness(0.0601)), 'K at 60.1 mm')

    t_166, = _repro(r'2π√\(100/166,667\) = ([\d.]+) s')
    assert_printed(t_166, 2.0 * math.pi * math.sqrt(100.0 / 166_667.0), 'T at 166,667 N/m')
    k0, t_k0 = _repro(r'2π√\(100/([\d,]+)\) = ([\d.]+) s\. That suggests')
    numatics = Experiment(config.test_parameters('paper-numatics')).spring
    assert_printed(k0, float(numatics.stiffness(0.0)), 'Numatics K(0)')
    assert_printed(t_k0, 2.0 * math.pi * math.sqrt(100.0 / float(k0)), 'T at K(0)')


def test_drift_check_paper_reproduction_figures_of_sec_2_3_and_5():
    """docs/paper-reproduction.md, the rest of its prose figures: Sec. 2's A(0) range of the
    three corrected geometries, Sec. 3's force at the peak, Sec. 3.3.2's acceleration after the
    first step and natural frequency, Sec. 3.4's 2π√(M/Kmean)."""
    import math

    from airspring_core.experiment import Experiment

    lo, hi = _repro(r'agree on A\(0\) within 1\.5 % \(([\d.]+)–([\d.]+) m²\)')
    areas = [float(bm.make_spring({'model': m}).area(0.0))
             for m in ('membrane', 'membrane_exact', 'arc')]
    assert_printed(lo, min(areas), 'smallest A(0)')
    assert_printed(hi, max(areas), 'largest A(0)')

    rise, total = _repro(r'plus\n?\s*([\d.]+) kN at the peak, ([\d.]+) kN, inside')
    exp = Experiment(config.test_parameters('paper-step-10kN'))
    peak = float(exp.simulate().u.max())
    spring = exp.spring
    assert_printed(rise, 1e-3 * (float(spring.force(peak)) - float(spring.force(0.0))),
                   'force rise at the peak')
    assert_printed(total, 1e-3 * float(spring.force(peak)), 'force at the peak')

    p = config.test_parameters('paper-malmedahl')
    a1, = _repro(r'and is ([\d.]+) m/s² after the first step')
    assert_printed(a1, float(Experiment(p).simulate().a[1]), 'acceleration after step 1')
    wn, = _repro(r'ωn = √\(K/M\) = ([\d.]+) rad/s')
    assert_printed(wn, math.sqrt(p['stiffness'] / p['mass']), 'natural frequency')

    t0, = _repro(r'2π√\(100/142,000\)\n?\s*= ([\d.]+) s truncated')
    assert_printed(t0, 2.0 * math.pi * math.sqrt(100.0 / 142_000.0), 'T0 at 142,000 N/m')


def test_drift_check_newmark_derivation_printed_eq27_peaks():
    """docs/newmark-derivation.md (and paper-reproduction.md Sec. 4): the damped Malmedahl
    case's peak stroke with the paper's printed Eq. 27, with form (4) (the code) and exact.
    The physics (printed form short, code on the closed form) is tests/test_claims.py::
    test_the_printed_eq27_misses_the_damped_peak_that_the_corrected_form_hits."""
    from test_claims import printed_eq27_peak, step_response_peak

    from airspring_core.experiment import Experiment

    doc = ' '.join((ROOT / 'docs' / 'newmark-derivation.md').read_text().split())
    m = re.search(r'the printed form gives a peak stroke of ([\d.]+) mm\. Form \(4\) gives '
                  r'([\d.]+) mm, and the exact value is ([\d.]+) mm', doc)
    assert m, 'the sentence moved'
    printed_text, code_text, exact_text = m.groups()
    p = config.test_parameters('paper-malmedahl')
    args = p['mass'], p['damping'], p['stiffness'], p['force']
    printed_form = 1e3 * printed_eq27_peak(*args, p['dt'], p['duration'])
    code = 1e3 * float(Experiment(p).simulate().u.max())
    exact = 1e3 * step_response_peak(*args)
    assert_printed(printed_text, printed_form, 'printed Eq. 27 peak')
    assert_printed(code_text, code, 'form (4) peak')
    assert_printed(exact_text, exact, 'exact peak')
    repro_printed, repro_code = _repro(r'Eq\. 27 \(no C dt/2 terms, M instead of K\) gives a peak '
                                       r'stroke of ([\d.]+) mm against ([\d.]+) mm')
    assert_printed(repro_printed, printed_form, 'paper-reproduction: printed Eq. 27 peak')
    assert_printed(repro_code, code, 'paper-reproduction: form (4) peak')


def test_drift_check_newmark_derivation_energy_balance_figures():
    """docs/newmark-derivation.md, "Energy balance": explicit_newmark's peak energy error of the
    four cases without and with the scheme's stored energy (comfort.energy_balance of
    `simulate`). The physics: src/airspring_core/test/test_energy_algorithmic.py."""
    import numpy as np

    from airspring_core.comfort import energy_balance
    from airspring_core.experiment import StructureExperiment

    doc = ' '.join((ROOT / 'docs' / 'newmark-derivation.md').read_text().split())
    m = re.search(r"explicit_newmark's peak error goes from ([-\d.e]+), ([-\d.e]+), ([-\d.e]+) "
                  r'and ([-\d.e]+) \(quarter-car-iso8608-C, full-car-bump, paper-malmedahl, '
                  r'paper-step-10kN\) to round-off, below 1e-14', doc)
    assert m, 'the sentence moved'
    cases = ('quarter-car-iso8608-C', 'full-car-bump', 'paper-malmedahl', 'paper-step-10kN')
    for case, text in zip(cases, m.groups()):
        exp = StructureExperiment(config.test_parameters(case, ['scheme=explicit_newmark']))
        run = exp.simulate()
        plain = energy_balance(exp.structure, run)
        stored = energy_balance(exp.structure, run, None, exp.algorithmic_energy())
        assert_printed(text, float(plain[np.argmax(np.abs(plain))]), f'{case} before')
        assert np.max(np.abs(stored)) < 1e-14, case
