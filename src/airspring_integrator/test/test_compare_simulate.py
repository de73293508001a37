"""`airspring compare --simulate CASE:...` simulates what the spec names: the SDOF on the
scheme it sets (it gave Newmark's curve under any scheme's label), and refuses a vehicle and a
simulation that stops, naming the spec."""

import pytest

from airspring_integrator import compare

CASE = 'paper-step-10kN'


def test_another_scheme_is_simulated_with_it_and_labelled_by_it():
    out = compare.compare(simulate=[CASE, f'{CASE}:scheme=alpha_os',
                                    f'{CASE}:scheme=explicit_newmark'])
    newmark, alpha_os, explicit = out['curves']
    assert [c['label'] for c in out['curves']] == [
        f'Newmark {CASE}', f'alpha-OS {CASE} (scheme=alpha_os)',
        f'explicit Newmark {CASE} (scheme=explicit_newmark)']
    # Three second-order schemes on the case's step: the same response to within 0.1 %, but
    # not the same numbers (the curve of another scheme was Newmark's, bit for bit).
    for other in (alpha_os, explicit):
        for key in ('peak_displacement', 'period'):
            assert other[key] != newmark[key]
            assert other[f'{key}_deviation'] == pytest.approx(0.0, abs=1e-3)
    assert newmark['peak_displacement'] == pytest.approx(0.0787, rel=2e-3)


def test_a_simulation_that_holds_is_refused_with_its_reason():
    spec = f'{CASE}:scheme=alpha_os,alpha=-0.3'
    with pytest.raises(ValueError, match=rf'^--simulate {spec}: the simulation held: step 21: '
                                         r'stability ratio 1\.04'):
        compare.compare(simulate=[spec])


def test_a_vehicle_is_refused():
    with pytest.raises(ValueError, match=r'^--simulate full-car-bump: compare draws the stroke '
                                         r'and force of one spring \(structure sdof\), not of a '
                                         r'full_car'):
        compare.compare(simulate=['full-car-bump'])
