"""The Newmark scheme and its SDOF stepper, path by path (the mutation run's survivors of
schemes/newmark.py, docs/testing.md): the state record's refusals, resume at step 0, the stepper
over another scheme, t_end's rounding allowance, the n-DOF scheme's initial state, tangent,
accuracy limit (a 2x2 eigenvalue by the quadratic formula), measured strokes, the effective-mass
refusal at its boundary, and the accuracy warning counted once per excursion."""

import math
import re
import warnings

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from airspring_core.schemes import make_scheme
from airspring_core.schemes.newmark import (AccuracyWarning, NewmarkScheme, NewmarkState,
                                            NewmarkStepper, dt_max)
from airspring_core.structure import Structure
from airspring_core.structures import sdof

from two_dof import C, K0, KT, M1, M2, load, two_dof

RECORD = dict(n=3, t=0.003, u=1e-3, v=0.2, a=-4.0, r=50.0, k=5e4)


def linear(k):
    return lambda u: k * u


# --- the state record ----------------------------------------------------------------------

def test_from_dict_lists_every_missing_key_in_field_order():
    with pytest.raises(ValueError, match=r"^state record is missing \['u', 'k'\]$"):
        NewmarkState.from_dict({key: RECORD[key] for key in 'ntvar'})


@pytest.mark.parametrize('n', [True, np.bool_(True), 1.5, None, 'x', -1, [1]])
def test_from_dict_refuses_a_step_that_is_no_count(n):
    with pytest.raises(ValueError, match=rf'^n must be a non-negative integer, got '
                       rf'{re.escape(repr(n))}$'):
        NewmarkState.from_dict({**RECORD, 'n': n})


def test_from_dict_takes_step_0_and_an_integral_float():
    s = NewmarkState.from_dict({**RECORD, 'n': 0})
    assert s.n == 0 and s == NewmarkState(0, 0.003, 1e-3, 0.2, -4.0, 50.0, 5e4)
    s = NewmarkState.from_dict({**RECORD, 'n': 7.0})
    assert s.n == 7 and type(s.n) is int
    s = NewmarkState.from_dict({**RECORD, 'n': np.int64(4)})
    assert s.n == 4 and type(s.n) is int


@pytest.mark.parametrize('key, unit', [('t', 's'), ('u', 'm'), ('v', 'm/s'), ('a', 'm/s^2'),
                                       ('r', 'N'), ('k', 'N/m')])
def test_from_dict_names_each_value_and_its_unit(key, unit):
    message = re.escape(f'{key} must be finite, got inf {unit}')
    with pytest.raises(ValueError, match=f'^{message}$'):
        NewmarkState.from_dict({**RECORD, key: math.inf})


def test_resume_at_step_0_from_a_state_object_is_the_fresh_run():
    kwargs = dict(stiffness_source='model', stiffness=lambda u: 3e4 + 4e7 * u * u)

    def force(u):
        return 3e4 * u + 4e7 / 3.0 * u ** 3
    fresh = NewmarkStepper(340.0, 650.0, 1e-3, lambda t: 2720.0, 3e4, **kwargs)
    state = fresh.state
    assert state == NewmarkState(0, 0.0, 0.0, 0.0, 2720.0 / 340.0, 0.0, 3e4)
    resumed = NewmarkStepper.from_state(state, 340.0, 650.0, 1e-3, lambda t: 2720.0, **kwargs)
    assert resumed.state == state and resumed.n_steps == 0
    for _ in range(50):
        assert resumed.step(force) == fresh.step(force)
    assert fresh.state.n == 50


def test_commit_names_the_measurement_and_its_unit_and_keeps_the_stroke_reached():
    st = NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 1e4, 2e5)
    u1 = st.propose()
    with pytest.raises(ValueError, match=r'^r_measured must be finite, got nan N$'):
        st.commit(math.nan)
    with pytest.raises(ValueError, match=r'^u_measured must be finite, got inf m$'):
        st.commit(1.0, u_measured=math.inf)
    # the rig stopped 2 % short: the state keeps the stroke reached, equilibrium holds there
    s = st.commit(2e5 * 0.98 * u1, u_measured=0.98 * u1)
    assert s.u == 0.98 * u1 and s.n == 1
    assert 50.0 * s.a + s.r == pytest.approx(1e4, rel=1e-13)
    assert st.status == 'ready'


def test_from_state_of_a_scheme_that_starts_at_t0_0_is_refused():
    with pytest.raises(ValueError, match=r'^scheme alpha_os starts at t0 = 0 s, got 0.003 s$'):
        NewmarkStepper.from_state(RECORD, 50.0, 0.0, 1e-3, lambda t: 0.0, scheme='alpha_os')


# --- the stepper over another scheme -------------------------------------------------------

def alpha_stepper(**kwargs):
    return NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 1e4, 2e5, scheme='alpha_os',
                          scheme_options={'alpha': -0.1}, **kwargs)


def test_another_scheme_starts_at_t0_0():
    with pytest.raises(ValueError, match=r'^scheme alpha_os starts at t0 = 0 s, got 0.5 s$'):
        NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 0.0, 2e5, t0=0.5, scheme='alpha_os')


def test_the_stepper_s_own_status_proposal_and_counters_over_alpha_os():
    st = alpha_stepper(t_end=0.002)
    assert st.status == 'ready' and st.proposal is None
    assert st.n_accuracy_warnings == 0 and st.n_fallbacks == 0 and st.estimator is None
    assert st.dt_max == 0.2 * math.pi * math.sqrt(50.0 / 2e5)      # Eq. 28 at k_initial
    u1 = st.propose()
    assert st.status == 'pending' and st.proposal == u1 == st.propose()
    st.commit(2e5 * u1)
    assert st.status == 'ready' and st.proposal is None and st.n_steps == 1
    st.step(linear(2e5))
    assert st.status == 'finished' and st.n_steps == 2
    with pytest.raises(RuntimeError, match=r'^stepper finished at t = 0.002 s \(t_end\)$'):
        st.propose()
    with pytest.raises(RuntimeError, match=r'^commit\(\) called without a pending propose'):
        st.commit(0.0)
    # a linear spring at k_initial: alpha_os is stable, its ratio 0 (no tangent excess)
    assert st.stability_ratio == 0.0
    assert math.isnan(NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 0.0, 2e5).stability_ratio)


@pytest.mark.parametrize('scheme', ['newmark', 'alpha_os'])
def test_t_end_is_reached_within_a_billionth_of_a_step(scheme):
    # after two steps of 1 ms, t = 0.002 s exactly; the allowance is 1e-9 dt = 1e-12 s
    options = {} if scheme == 'newmark' else dict(scheme='alpha_os')
    for t_end, status in ((0.002 + 0.5e-12, 'finished'), (0.002 + 2e-12, 'ready'),
                          (0.002 + 5e-7, 'ready')):
        st = NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 1e4, 2e5, t_end=t_end, **options)
        st.step(linear(2e5))
        st.step(linear(2e5))
        assert st.state.t == 0.002 and st.status == status, t_end


def test_stability_reason_of_alpha_os_names_its_tangent_limit():
    st = alpha_stepper()
    st.propose()
    s = st.scheme
    assert st.stability_reason() == (
        f'step 1: alpha_os stability ratio 0: measured tangent 200000 N/m against the tangent '
        f'limit {float(s.tangent_limit[0]):.6g} N/m above k_initial 200000 N/m, dt = 0.001 s')
    assert float(s.tangent_limit[0]) > 2e5


def test_load_and_stiffness_that_return_no_number_are_refused():
    st = NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 'abc' if t > 0 else 0.0, 2e5)
    with pytest.raises(ValueError, match=r"^load must return a force \[N\], got 'abc' at "
                       r"t = 0.001 s$"):
        st.propose()
    with pytest.raises(ValueError, match=r'^load must return a force \[N\], got None at '
                       r't = 0.0 s$'):
        NewmarkStepper(50.0, 0.0, 1e-3, lambda t: None, 2e5)
    st = NewmarkStepper(50.0, 0.0, 1e-3, lambda t: 1e4, 2e5, stiffness_source='model',
                        stiffness=lambda u: math.nan)
    st.propose()
    with pytest.raises(ValueError, match=r'^stiffness\(u\) must be finite, got nan N/m$'):
        st.commit(10.0)


# --- the n-DOF scheme ----------------------------------------------------------------------

def test_initial_state_defaults_and_equilibrium():
    st = two_dof(load)
    scheme = NewmarkScheme(st, 1e-3, k_initial=[K0])
    s = scheme.state
    assert_array_equal(s.u, [0.0, 0.0]) and assert_array_equal(s.v, [0.0, 0.0])
    assert_array_equal(s.r, [0.0]) and (s.n, s.t) == (0, 0.0)
    assert_allclose(s.a, load(0.0) / [M1, M2], rtol=1e-15)
    u0, v0 = np.array([0.01, -0.002]), np.array([0.3, -0.1])
    scheme = NewmarkScheme(st, 1e-3, k_initial=[K0], u0=u0, v0=v0, t0=0.25)
    s = scheme.state
    assert_array_equal(s.r, [K0 * (u0[1] - u0[0])])          # r0 = k_initial L u0
    assert s.t == 0.25 and scheme.n_steps == 0
    # the initial acceleration satisfies the equation of motion at t0
    residual = st.mass @ s.a + st.damping @ s.v + st.stiffness @ s.u + st.coupling.T @ s.r \
        - load(0.25)
    assert np.abs(residual).max() < 1e-12 * np.abs(load(0.25)).max()


def test_tangent_and_the_accuracy_limit_of_two_dofs():
    scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=[K0])
    ks = 5e4
    assert_array_equal(scheme.tangent([ks]), [[ks, -ks], [-ks, KT + ks]])
    # omega^2 of M^-1 K_t by the quadratic formula of the 2x2
    a, b, c = M1 * M2, -(M1 * (KT + ks) + M2 * ks), ks * KT
    w2 = (-b + math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    scheme.state = scheme.state.__class__(0, 0.0, np.zeros(2), np.zeros(2), np.zeros(2),
                                          np.zeros(1), np.array([ks]))
    assert scheme.dt_max() == pytest.approx(0.2 * math.pi / math.sqrt(w2), rel=1e-12)
    assert scheme.status == 'ready' and scheme.proposal is None


def test_proposal_and_status_of_the_scheme():
    scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=[K0], t_end=0.002)
    strokes = scheme.propose()
    assert scheme.status == 'pending'
    assert_array_equal(scheme.proposal, strokes)
    assert_array_equal(scheme.propose(), strokes)
    scheme.commit(K0 * strokes)
    scheme.commit(K0 * scheme.propose())
    assert scheme.status == 'finished'
    with pytest.raises(RuntimeError, match=r'^stepper finished at t = 0.002 s \(t_end\)$'):
        scheme.propose()
    with pytest.raises(RuntimeError, match=r'^commit\(\) called without a pending propose'):
        scheme.commit([0.0])


def test_a_non_finite_command_is_refused():
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        scheme = NewmarkScheme(sdof({'mass': 1e-300}, lambda t: 1e300 if t > 0 else 0.0), 1.0,
                               k_initial=[1e-300])
        with pytest.raises(FloatingPointError, match=r'^displacement command is inf m at '
                           r't = 1.0 s$'):
            scheme.propose()
        assert scheme.proposal is None and scheme.status == 'ready'
        st = two_dof(lambda t: np.array([1e308, -1e308]) if t > 0 else np.zeros(2))
        scheme = NewmarkScheme(st, 1e4, k_initial=[1e-3])
        with pytest.raises(FloatingPointError, match=r'^displacement command is \[inf, \S+\] '
                           r'm at t = 10000.0 s$'):
            scheme.propose()


def test_measured_strokes_of_a_square_coupling_set_the_displacements():
    # SDOF (L = [[1]]): the stroke reached is the displacement kept; the tangent is the secant
    scheme = NewmarkScheme(sdof({'mass': 50.0}, lambda t: 1e4), 1e-3, k_initial=[2e5])
    command = float(scheme.propose()[0])
    reached = 0.98 * command
    s = scheme.commit([2.5e5 * reached], [reached])
    assert_array_equal(s.u, [reached])
    assert s.k[0] == pytest.approx(2.5e5, rel=1e-12)
    # M a + C v + R = F with the measured force
    assert 50.0 * s.a[0] + 2.5e5 * reached == pytest.approx(1e4, rel=1e-13)
    # a coupling of 1 x 2: the displacements stay as commanded, the secant uses the strokes
    scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=[K0])
    command = scheme.propose()
    u_cmd = scheme._proposal[2].copy()
    s = scheme.commit(4e4 * 0.5 * command, 0.5 * command)
    assert_array_equal(s.u, u_cmd)
    assert s.k[0] == pytest.approx(4e4, rel=1e-12)


class _NumpyPath(NewmarkScheme):
    scalar_path = False  # the 1 x 1 arrays' branch, the reference of the float path


@pytest.mark.parametrize('cls', [NewmarkScheme, _NumpyPath])
@pytest.mark.parametrize('damping', [0.0, 2.0])
def test_the_effective_mass_refusal_at_its_boundary(damping, cls):
    # M + dt/2 C + dt^2/4 k = 0 exactly for k = -4 (M + dt/2 C) / dt^2 (M = 1, dt = 0.5)
    m, dt = 1.0, 0.5
    k_zero = -4.0 * (m + 0.5 * dt * damping) / (dt * dt)

    def scheme_with(k):
        return cls(sdof({'mass': m, 'damping': damping}, lambda t: 0.0), dt,
                             k_initial=[1.0], stiffness_source='model', stiffness=lambda s: [k])
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', AccuracyWarning)
        ok = scheme_with(math.nextafter(k_zero, 0.0))
        ok.propose()
        assert ok.commit([0.0]).k[0] == math.nextafter(k_zero, 0.0)
        bad = scheme_with(k_zero)
        bad.propose()
        with pytest.raises(ValueError, match=rf'^stiffness\(u\) = {k_zero!r} N/m at u = 0.0 m '
                           r'makes the effective mass M \+ dt/2 C \+ dt\^2/4 K non-positive$'):
            bad.commit([0.0])
    assert bad.status == 'pending' and bad.state.n == 0


def test_the_effective_mass_refusal_of_two_dofs():
    # K_t = [[k, -k], [-k, KT + k]]: M + dt^2/4 K_t loses positive definiteness as k falls;
    # its smallest eigenvalue by the quadratic formula of the 2x2
    dt = 1e-2
    q = 0.25 * dt * dt

    def smallest(k):
        e = np.diag([M1, M2]) + 0.5 * dt * np.array([[C, -C], [-C, C]]) + \
            q * np.array([[k, -k], [-k, KT + k]])
        tr, det = e[0, 0] + e[1, 1], e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
        return 0.5 * (tr - math.sqrt(tr * tr - 4.0 * det))
    for k, refused in ((-1e6, False), (-1e8, True)):
        assert (smallest(k) <= 0.0) == refused
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', AccuracyWarning)
            scheme = NewmarkScheme(two_dof(load), dt, k_initial=[K0], stiffness_source='model',
                                   stiffness=lambda s, k=k: [k])
            scheme.propose()
            if refused:
                with pytest.raises(ValueError, match=r'^stiffness\(u\) = -100000000.0 N/m at '
                                   r'u = \S+ m makes the effective mass'):
                    scheme.commit([0.0])
            else:
                assert scheme.commit([0.0]).k[0] == k


def test_the_accuracy_warning_is_counted_once_per_excursion():
    # free vibration of a cubic spring K = 1 + 3 u^2 with dt = 0.5 s: dt_max = 0.2 pi / sqrt(K)
    # is exceeded where K > (0.2 pi / 0.5)^2 = 1.579 N/m, |u| > 0.44 m, twice a period
    stepper = NewmarkStepper(1.0, 0.0, 0.5, lambda t: 0.0, 1.0, u0=0.5, r0=0.5 + 0.5 ** 3,
                             stiffness_source='model', stiffness=lambda u: 1.0 + 3.0 * u * u)
    limit = (0.2 * math.pi / 0.5) ** 2
    ks = []
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter('always')
        for _ in range(200):
            u = stepper.propose()
            ks.append(stepper.commit(u + u ** 3).k)
    over = np.array(ks) > limit
    excursions = int(over[0]) + int(np.sum(over[1:] & ~over[:-1]))
    assert excursions > 20
    assert stepper.n_accuracy_warnings == excursions == len(record)
    w = record[0]
    assert w.category is AccuracyWarning
    k = ks[int(np.flatnonzero(over)[0])]
    assert str(w.message) == (f'dt = 0.5 s exceeds dt_max = {0.2 * math.pi / math.sqrt(k):.6g} '
                              f's (Eq. 28) for K = {k:.6g} N/m, M = 1.0 kg')


def test_the_accuracy_warning_of_two_dofs():
    with pytest.warns(AccuracyWarning, match=r'^dt = 0.1 s exceeds dt_max = \S+ s \(Eq. 28\) '
                      r'for the 2-DOF tangent$') as record:
        scheme = make_scheme('newmark', two_dof(load), 0.1, k_initial=[K0])
    assert scheme.n_accuracy_warnings == 1 and len(record) == 1


def test_dt_max_of_arrays():
    got = dt_max(4.0, np.array([1.0, 0.0, -2.0, 16.0]))
    assert_array_equal(got, [0.2 * math.pi * 2.0, math.inf, math.inf, 0.2 * math.pi * 0.5])
    assert isinstance(dt_max(4.0, 1.0), float) and dt_max(4.0, 0.0) == math.inf


def test_a_structure_of_three_dofs_is_solved_not_divided():
    # three masses in a chain, the specimen between the first two: plain linear Newmark in
    # effective-stiffness form (a different algebra) gives the same strokes
    m = np.diag([2.0, 3.0, 5.0])
    kk = np.array([[0.0, 0.0, 0.0], [0.0, 300.0, -300.0], [0.0, -300.0, 700.0]])
    cc = 0.01 * kk
    ks = 200.0
    st = Structure(mass=m, damping=cc, stiffness=kk, coupling=[[1.0, -1.0, 0.0]],
                   load=lambda t: np.array([10.0 * math.sin(3.0 * t), 0.0, -4.0]),
                   dofs=('a', 'b', 'c'))
    dt, n = 0.01, 300
    scheme = NewmarkScheme(st, dt, k_initial=[ks], stiffness_source='model',
                           stiffness=lambda s: [ks])
    got = [scheme.state.u]
    for _ in range(n):
        got.append(scheme.commit(ks * scheme.propose()).u)
    kt = kk + ks * st.coupling.T @ st.coupling
    u, v = np.zeros(3), np.zeros(3)
    a = np.linalg.solve(m, st.force(0.0))
    k_hat = kt + 2.0 / dt * cc + 4.0 / dt ** 2 * m
    ref = [u]
    for i in range(1, n + 1):
        p = st.force(i * dt) + m @ (4.0 / dt ** 2 * u + 4.0 / dt * v + a) + cc @ (2.0 / dt * u + v)
        u1 = np.linalg.solve(k_hat, p)
        v1 = 2.0 / dt * (u1 - u) - v
        a = 4.0 / dt ** 2 * (u1 - u) - 4.0 / dt * v - a
        u, v = u1, v1
        ref.append(u)
    assert_allclose(np.array(got), np.array(ref), rtol=0, atol=1e-10 * np.abs(ref).max())
