"""Eq. 28's accuracy limit at its edges (survivors of the mutation run of schemes/newmark.py,
docs/testing.md): a spring that does not oscillate (K <= 0, -0.0 included) has no limit and
no numpy warning, the SDOF scheme's limit is Eq. 28 itself bit for bit, and the accuracy
warning starts above the limit, not at it."""

import math
import re
import warnings

import pytest

from airspring_core.schemes.newmark import AccuracyWarning, NewmarkStepper, dt_max

M, K = 50.0, 2e5


def constant(t):
    return 1e4


def test_dt_max_of_a_spring_that_does_not_oscillate_is_inf_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter('error')          # no divide-by-zero nor sqrt-of-negative
        assert dt_max(50.0, 0.0) == dt_max(50.0, -0.0) == dt_max(50.0, -2e5) == math.inf
        got = dt_max(50.0, [0.0, -0.0, -2e5, 2e5])
    assert got[:3].tolist() == [math.inf, math.inf, math.inf]
    assert got[3] == pytest.approx(0.2 * math.pi * math.sqrt(50.0 / 2e5), rel=1e-15)


def test_the_sdof_scheme_s_accuracy_limit_is_eq_28_bit_for_bit():
    # M = 340 kg, K = 1000 N/m: 0.2 pi sqrt(M / K) and 0.2 pi sqrt(1 / (K / M)) (the n-DOF
    # eigenvalue path) differ in the last bit; the SDOF takes Eq. 28 itself
    st = NewmarkStepper(340.0, 0.0, 1e-3, lambda t: 0.0, 1000.0)
    assert st.dt_max == dt_max(340.0, 1000.0) == st.scheme.dt_max()
    assert st.dt_max == pytest.approx(0.2 * math.pi * math.sqrt(0.34), rel=1e-15)


def test_the_accuracy_warning_starts_above_dt_max_not_at_it():
    limit = dt_max(M, K)
    with warnings.catch_warnings():
        warnings.simplefilter('error', AccuracyWarning)
        at = NewmarkStepper(M, 0.0, limit, constant, K)
    assert at.n_accuracy_warnings == 0
    with pytest.warns(AccuracyWarning, match='^' + re.escape(
            f'dt = {math.nextafter(limit, 1.0)!r} s exceeds dt_max = {limit:.6g} s (Eq. 28) '
            f'for K = 200000 N/m, M = 50.0 kg') + '$'):
        above = NewmarkStepper(M, 0.0, math.nextafter(limit, 1.0), constant, K)
    assert above.n_accuracy_warnings == 1
