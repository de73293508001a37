"""airspring_core.roots.brent against SciPy's brentq (an independent implementation of the same
method): the same root, bit for bit, on smooth, steep and polynomial functions and on the
levelling valve's problem of the full car's springs; a bracket without a sign change is refused
naming the values; and a full car's levelled springs no longer import scipy.optimize.
Structure.omega_max (NumPy) against SciPy's generalized eigenvalue solver and sqrt(k/m)."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from airspring_core.experiment import StructureExperiment, levelled_pressure, spring_from
from airspring_core.roots import brent
from test_loop_specimens import FULL, QUARTER, TABLE, resolve

FUNCTIONS = [
    (lambda x: math.cos(x) - x, 0.0, 1.0),              # 0.739085...
    (lambda x: x ** 3 - 2.0 * x - 5.0, 2.0, 3.0),       # Wallis's cubic, 2.0945514...
    (lambda x: math.exp(x) - 1e6, 0.0, 30.0),           # steep: ln(1e6)
    (lambda x: math.tanh(50.0 * (x - 0.3)), -1.0, 1.0),  # nearly a step at 0.3
    (lambda x: x * x - 2.0, 0.0, 2.0),                  # sqrt(2)
]


@pytest.mark.parametrize('f, a, b', FUNCTIONS)
def test_the_same_root_as_scipy_brentq(f, a, b):
    for xtol, rtol in ((2e-12, 4 * 2.220446049250313e-16), (1e-6, 1e-10), (1e-9, 1e-13)):
        assert brent(f, a, b, xtol=xtol, rtol=rtol) == brentq(f, a, b, xtol=xtol, rtol=rtol)
    x = brent(f, a, b)
    assert f(x - 1e-9) * f(x + 1e-9) <= 0.0  # the sign changes within 1e-9 of it


def test_the_known_roots():
    assert brent(lambda x: x * x - 2.0, 0.0, 2.0) == pytest.approx(math.sqrt(2.0), abs=1e-12)
    assert brent(lambda x: math.exp(x) - 1e6, 0.0, 30.0) == pytest.approx(math.log(1e6),
                                                                           abs=1e-11)
    assert brent(lambda x: x - 1.0, 1.0, 3.0) == 1.0  # a root at an end of the bracket


def test_every_levelled_spring_of_the_full_car_is_scipys_root_and_carries_its_load():
    exp = StructureExperiment(resolve(TABLE, FULL))
    loads = exp.vehicle.static_spring_load
    assert len(set(round(float(x), 3) for x in loads)) == 2  # front and rear differ
    for sp, load in zip(exp.spring_params, loads):
        def excess(p0, sp=sp, load=float(load)):
            return float(spring_from({**sp, 'p0_gauge': p0}).force(exp.u0)) - load
        high = 1e5
        while excess(high) < 0.0:
            high *= 2.0
        assert sp['p0_gauge'] == brentq(excess, 2e4, high, xtol=1e-9, rtol=1e-13)
        assert float(spring_from(sp).force(exp.u0)) == pytest.approx(float(load), rel=1e-12)
        assert levelled_pressure(sp, exp.u0, float(load)) == sp['p0_gauge']


def test_a_bracket_without_a_sign_change_is_refused_naming_the_values():
    with pytest.raises(ValueError, match=r'f\(a\) and f\(b\) must differ in sign, got '
                                         r'f\(0\) = 1 and f\(1\) = 2'):
        brent(lambda x: x + 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match='xtol must be > 0'):
        brent(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match='no root within 5 iterations'):
        brent(lambda x: (x - 1.0) ** 3, 0.0, 3.0, maxiter=5)


def test_a_full_cars_levelled_springs_do_not_import_scipy_optimize():
    code = ('import sys\n'
            'from test_loop_specimens import FULL, QUARTER, TABLE, resolve\n'
            'from airspring_core.experiment import StructureExperiment\n'
            'exp = StructureExperiment(resolve(TABLE, FULL))\n'
            'assert len(exp.spring_params) == 4\n'
            'print(sorted(m for m in sys.modules if m.startswith("scipy.optimize")))\n')
    here = __file__.rsplit('/', 1)[0]
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=here, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]'


@pytest.mark.parametrize('case', [FULL, QUARTER], ids=['full_car', 'quarter_car'])
def test_omega_max_is_scipys_generalized_eigenvalue(case):
    # Structure.omega_max (NumPy: Cholesky of M, then eigvalsh) against SciPy's generalized
    # symmetric solver, with the specimens at their initial tangents and at ten times them.
    from scipy.linalg import eigh
    exp = StructureExperiment(resolve(TABLE, case))
    s, k0 = exp.structure, exp.k_initial()
    for tangent in (k0, 10.0 * k0, 0.0 * k0):
        stiffness = s.stiffness + s.coupling.T @ np.diag(tangent) @ s.coupling
        expected = math.sqrt(max(eigh(stiffness, s.mass, eigvals_only=True)[-1], 0.0))
        assert s.omega_max(tangent) == pytest.approx(expected, rel=1e-12)
    assert s.omega_max(10.0 * k0) > s.omega_max(k0)  # stiffer springs, a higher frequency


def test_omega_max_of_one_mass_on_a_spring_is_sqrt_k_over_m():
    from airspring_core.structures import sdof
    s = sdof({'mass': 250.0})
    assert s.omega_max([1.0e5]) == pytest.approx(math.sqrt(1.0e5 / 250.0), rel=1e-14)
