"""The Eq. 28 accuracy warning points at the caller's line, whichever path raised it: a stepper
built or stepped past dt_max, or a scheme built by `make_scheme` and committed.

Not under mutmut (`make mutation` sets MUTANT_UNDER_TEST): its trampolines
(mutmut/mutation/trampoline.py) sit between the core's frames, so there the first frame outside
the core is a trampoline (docs/testing.md lists the mutants this leaves unchecked)."""

import inspect
import os
import warnings

import pytest

pytestmark = pytest.mark.skipif(bool(os.environ.get('MUTANT_UNDER_TEST')),
                                reason="mutmut's trampolines are frames outside the core")

from airspring_core.schemes import make_scheme
from airspring_core.schemes.newmark import AccuracyWarning, NewmarkStepper, dt_max
from airspring_core.structures import sdof

M, K = 50.0, 200000.0  # kg, N/m: dt_max = 0.1 * 2 pi sqrt(M / K) = 9.93 ms
DT = 0.012  # s, above it


def caught(call):
    """(warning, the line number of `call`'s caller line) of the one AccuracyWarning raised."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter('always', AccuracyWarning)
        line = inspect.currentframe().f_back.f_lineno
        call()
    found = [w for w in seen if issubclass(w.category, AccuracyWarning)]
    assert len(found) == 1, [str(w.message) for w in seen]
    return found[0], line


def test_dt_is_over_the_limit():
    assert dt_max(M, K) == pytest.approx(0.1 * 2.0 * 3.141592653589793 * (M / K) ** 0.5)
    assert DT > dt_max(M, K)


def test_a_stepper_built_past_the_limit_warns_at_the_line_that_built_it():
    w, line = caught(lambda: NewmarkStepper(M, 0.0, DT, lambda t: 0.0, K))
    assert w.filename == __file__ and w.lineno == line


def fine_stepper():
    """A stepper whose initial tangent (1e5 N/m: dt_max 14.0 ms) is within the limit at DT."""
    stepper = NewmarkStepper(M, 0.0, DT, lambda t: 1000.0, 1e5)
    assert DT < dt_max(M, 1e5)
    return stepper


def test_a_stepper_committed_past_the_limit_warns_at_the_line_that_committed():
    stepper = fine_stepper()
    u1 = stepper.propose()
    w, line = caught(lambda: stepper.commit(K * u1))  # the secant K: dt_max 9.93 ms
    assert w.filename == __file__ and w.lineno == line and 'K = 200000 N/m' in str(w.message)


def test_a_stepper_s_step_warns_at_the_line_that_stepped():
    stepper = fine_stepper()
    w, line = caught(lambda: stepper.step(lambda u: K * u))
    assert w.filename == __file__ and w.lineno == line


def test_make_scheme_warns_at_its_caller():
    structure = sdof({'mass': M}, lambda t: 0.0)
    w, line = caught(lambda: make_scheme('newmark', structure, DT, k_initial=[K]))
    assert w.filename == __file__ and w.lineno == line
