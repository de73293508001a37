"""schemes/newmark.py's refusals, word for word (the parameter, the value and the unit), and the
stepper's arguments carried through to the scheme it builds (the survivors of the mutation run
of schemes/newmark.py, docs/testing.md): v0 against the trapezoidal rule's closed-form free
vibration, t0, the Eq. 22 guards and their default, alpha-OS's alpha and min_increment, and the
n-DOF scheme's commit and model tangent refusals, scalar forms and copies."""

import math
import re
import warnings

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from airspring_core.schemes.newmark import AccuracyWarning, NewmarkScheme, NewmarkStepper
from airspring_core.structure import Structure
from airspring_core.structures import sdof

from two_dof import C, K0, KT, M1, M2, load, two_dof

M, K, DT, F0 = 50.0, 2e5, 1e-3, 1e4


def exactly(message):
    return '^' + re.escape(message) + '$'


def constant(t):
    return F0


def linear(u):
    return K * u


# --- the SDOF stepper's arguments ------------------------------------------------------------

@pytest.mark.parametrize('change, message', [
    (dict(mass=0.0), 'mass must be positive, got 0.0 kg'),
    (dict(damping=-1.0), 'damping must be non-negative, got -1.0 N s/m'),
    (dict(dt=-0.001), 'dt must be positive, got -0.001 s'),
    (dict(k_initial=math.inf), 'k_initial must be finite, got inf N/m'),
    (dict(u0=math.nan), 'u0 must be finite, got nan m'),
    (dict(v0=math.nan), 'v0 must be finite, got nan m/s'),
    (dict(v0=-math.inf), 'v0 must be finite, got -inf m/s'),
    (dict(v0='fast'), "v0 must be a real number [m/s], got 'fast'"),
    (dict(r0=math.inf), 'r0 must be finite, got inf N'),
    (dict(r0=[1.0]), 'r0 must be a real number [N], got [1.0]'),
    (dict(t0=math.nan), 't0 must be finite, got nan s'),
    (dict(t0='now'), "t0 must be a real number [s], got 'now'"),
    (dict(t_end=-math.inf), 't_end must be finite, got -inf s'),
    (dict(t_end='soon'), "t_end must be a real number [s], got 'soon'"),
])
def test_each_argument_refusal_names_the_parameter_the_value_and_the_unit(change, message):
    kwargs = dict(mass=M, damping=0.0, dt=DT, load=constant, k_initial=K)
    kwargs.update(change)
    with pytest.raises(ValueError, match=exactly(message)):
        NewmarkStepper(**kwargs)


def test_v0_gives_the_trapezoidal_rule_s_free_vibration():
    # Undamped, linear, u0 = 0: in (omega u, v) average acceleration is the Cayley map of the
    # rotation, a rotation by theta = 2 atan(omega dt / 2) per step, so
    # u_n = v0 / omega sin(n theta) and v_n = v0 cos(n theta) exactly (up to rounding).
    v0 = 0.3
    st = NewmarkStepper(M, 0.0, DT, lambda t: 0.0, K, v0=v0)
    assert st.state.v == v0 and st.state.a == 0.0 and st.state.u == 0.0
    omega = math.sqrt(K / M)
    theta = 2.0 * math.atan(0.5 * omega * DT)
    for n in range(1, 201):
        s = st.step(linear)
        assert s.u == pytest.approx(v0 / omega * math.sin(n * theta), abs=1e-14 * v0 / omega)
        assert s.v == pytest.approx(v0 * math.cos(n * theta), abs=1e-14 * v0)
    assert 0.5 * M * s.v ** 2 + 0.5 * K * s.u ** 2 == pytest.approx(0.5 * M * v0 ** 2,
                                                                     rel=1e-13)


def test_v0_and_damping_set_the_initial_acceleration():
    # M a0 = F(t0) - C v0 - R(u0): 50 a0 = 1e4 - 400 * 0.3 - 2e5 * 1e-3
    st = NewmarkStepper(M, 400.0, DT, constant, K, u0=1e-3, v0=0.3)
    assert st.state.a == pytest.approx((F0 - 400.0 * 0.3 - K * 1e-3) / M, rel=1e-15)
    assert st.state.v == 0.3 and st.state.r == K * 1e-3


def test_t0_is_the_scheme_s_start():
    st = NewmarkStepper(M, 0.0, DT, lambda t: F0 * (1.0 + t), K, t0=0.25)
    s = st.state
    assert (s.n, s.t) == (0, 0.25) and s.a == F0 * 1.25 / M      # the load read at t0
    s = st.step(linear)
    assert (s.n, s.t) == (1, 0.25 + DT)
    # equilibrium at t1 with the measured force
    assert M * s.a + s.r == pytest.approx(F0 * (1.25 + DT), rel=1e-14)


def test_the_stepper_keeps_its_stiffness_source():
    assert NewmarkStepper(M, 0.0, DT, constant, K).stiffness_source == 'measured'
    st = NewmarkStepper(M, 0.0, DT, constant, K, stiffness_source='model',
                        stiffness=lambda u: K)
    assert st.stiffness_source == 'model'


# --- the Eq. 22 guards reach the scheme's estimator -------------------------------------------

def first_estimate(ratio, **kwargs):
    """A stepper after its first commit with a force that makes the secant ``ratio`` K."""
    st = NewmarkStepper(M, 0.0, DT, constant, K, **kwargs)
    u1 = st.propose()
    st.commit(ratio * K * u1)
    return st, u1


def test_the_default_largest_jump_of_the_tangent_is_tenfold():
    st, _ = first_estimate(10.5)
    assert st.state.k == K and st.n_fallbacks == 1
    assert st.estimator.last_fallback == (
        f'estimate {10.5 * K!r} N/m jumps more than 10.0x from {K!r}')
    st, _ = first_estimate(9.5)
    assert st.state.k == pytest.approx(9.5 * K, rel=1e-12) and st.n_fallbacks == 0


def test_k_max_ratio_reaches_the_estimator():
    st, _ = first_estimate(3.0, k_max_ratio=2.0)
    assert st.estimator.k_max_ratio == 2.0
    assert st.state.k == K and st.n_fallbacks == 1
    assert st.estimator.last_fallback == (
        f'estimate {3.0 * K!r} N/m jumps more than 2.0x from {K!r}')


def test_k_min_increment_reaches_the_estimator():
    # the first increment is about 1e-4 m: below 1e-3 m it is no estimate, above 1e-6 m it is
    st, u1 = first_estimate(2.0, k_min_increment=1e-3)
    assert 5e-5 < u1 < 1e-3 and st.estimator.k_min_increment == 1e-3
    assert st.state.k == K and st.n_fallbacks == 1
    assert st.estimator.last_fallback == f'stroke increment {u1!r} m below k_min_increment'
    st, _ = first_estimate(2.0)
    assert st.state.k == pytest.approx(2.0 * K, rel=1e-12) and st.n_fallbacks == 0


# --- the stepper over alpha-OS: scheme_options and min_increment ------------------------------

@pytest.mark.parametrize('alpha', [-0.3, -0.1])
def test_alpha_reaches_alpha_os_and_sets_its_explicit_predictor(alpha):
    # from rest under F0: u~_1 = dt^2 (1/2 - beta) a0, beta = (1 - alpha)^2 / 4, a0 = F0 / M
    st = NewmarkStepper(M, 0.0, DT, constant, K, scheme='alpha_os',
                        scheme_options={'alpha': alpha})
    assert st.scheme.alpha == alpha
    u1 = st.propose()
    assert u1 == pytest.approx(DT * DT * (0.5 - (1.0 - alpha) ** 2 / 4.0) * F0 / M, rel=1e-12)


def test_k_min_increment_reaches_alpha_os_as_its_min_increment():
    # u~_1 = 1.55e-5 m at alpha = -0.3: a secant of 2 K is taken above 1e-6 m, not below 1e-4 m
    kwargs = dict(scheme='alpha_os', scheme_options={'alpha': -0.3})
    for k_min_increment, k1 in ((1e-6, 2.0 * K), (1e-4, K)):
        st, u1 = first_estimate(2.0, k_min_increment=k_min_increment, **kwargs)
        assert u1 == pytest.approx(1.55e-5, rel=1e-12)
        assert st.scheme.min_increment == k_min_increment
        assert st.state.k == pytest.approx(k1, rel=1e-12)


# --- the n-DOF scheme's commit --------------------------------------------------------------

def one_dof(**kwargs):
    return NewmarkScheme(sdof({'mass': M}, constant), DT, k_initial=[K], **kwargs)


@pytest.mark.parametrize('forces, strokes, message', [
    ([math.nan], None, 'r_measured must be finite, got nan N (element 0)'),
    (-math.inf, None, 'r_measured must be finite, got -inf N (element 0)'),
    (['heavy'], None, "r_measured must be real numbers [N], got ['heavy']"),
    ([1.0], [math.inf], 'u_measured must be finite, got inf m (element 0)'),
    ([1.0], math.nan, 'u_measured must be finite, got nan m (element 0)'),
    ([1.0], ['far'], "u_measured must be real numbers [m], got ['far']"),
])
def test_a_refused_commit_names_the_measurement_and_changes_nothing(forces, strokes, message):
    scheme = one_dof()
    before = scheme.state
    strokes0 = scheme.propose()
    with pytest.raises(ValueError, match=exactly(message)):
        scheme.commit(forces, strokes)
    assert scheme.state is before and scheme.status == 'pending' and scheme.n_steps == 0
    assert_array_equal(scheme.proposal, strokes0)
    scheme.commit([K * strokes0[0]])
    assert scheme.n_steps == 1 and scheme.state.n == 1


def test_n_steps_counts_the_commits():
    scheme = one_dof()
    for n in (1, 2, 3):
        s = scheme.propose()
        scheme.commit(K * s)
        assert scheme.n_steps == n == scheme.state.n


def test_a_scalar_force_and_stroke_are_those_of_the_one_specimen():
    by_list, by_scalar = one_dof(), one_dof()
    for _ in range(3):
        s = by_list.propose()
        assert_array_equal(by_scalar.propose(), s)
        reached = 0.99 * float(s[0])
        a = by_list.commit([K * reached], [reached])
        b = by_scalar.commit(K * reached, reached)
        for name in 'uvark':
            got, want = getattr(b, name), getattr(a, name)
            assert got.shape == want.shape == (1,) and got.tobytes() == want.tobytes(), name
    assert by_scalar.state.u[0] == reached      # the stroke reached is the displacement


def test_the_committed_forces_are_a_copy_of_the_caller_s():
    scheme = one_dof()
    s = scheme.propose()
    forces = np.array([K * s[0]])
    state = scheme.commit(forces)
    forces[0] = -1.0                            # the caller reuses its buffer
    assert state.r[0] == K * s[0] and scheme.state.r[0] == K * s[0]


# --- the n-DOF scheme's model tangent ---------------------------------------------------------

def model(stiffness):
    return one_dof(stiffness_source='model', stiffness=stiffness)


@pytest.mark.parametrize('returned, message', [
    ([math.nan], 'stiffness(u) must be finite, got nan N/m (element 0)'),
    (math.inf, 'stiffness(u) must be finite, got inf N/m (element 0)'),
    (['stiff'], "stiffness(u) must be real numbers [N/m], got ['stiff']"),
])
def test_a_model_tangent_that_is_no_number_is_refused(returned, message):
    scheme = model(lambda s: returned)
    before = scheme.state
    s = scheme.propose()
    with pytest.raises(ValueError, match=exactly(message)):
        scheme.commit(K * s)
    assert scheme.state is before and scheme.status == 'pending' and scheme.n_steps == 0


def test_a_scalar_model_tangent_is_the_one_specimen_s_and_is_copied():
    given = np.array([3.0 * K])
    by_scalar = model(lambda s: 3.0 * K)
    by_array = model(lambda s: given)
    for scheme in (by_scalar, by_array):
        s = scheme.propose()
        scheme.commit(K * s)
        assert scheme.state.k.shape == (1,) and scheme.state.k[0] == 3.0 * K
    given[0] = 1.0                              # the model reuses its buffer
    assert by_array.state.k[0] == 3.0 * K
    # the next step is run with the model's tangent: equal for both
    assert_array_equal(by_array.propose(), by_scalar.propose())


def test_the_two_dof_effective_mass_refusal_is_of_definiteness_not_of_a_diagonal_entry():
    # M + dt/2 C + dt^2/4 K_t of the 2-DOF, x = dt^2/4 k: [[401.5 + x, -1.5 - x],
    # [-1.5 - x, 46.5 + x]], det = 18667.5 + 445 x. At k = -1.66e6 (x = -41.5) its smallest
    # eigenvalue is 0.55 kg > 0: accepted; at k = -1.68e6 (x = -42) it is -0.06 kg: refused,
    # though both diagonal entries are still positive.
    dt = 1e-2
    q = 0.25 * dt * dt

    def effective(k):
        return np.diag([M1, M2]) + 0.5 * dt * np.array([[C, -C], [-C, C]]) + \
            q * np.array([[k, -k], [-k, KT + k]])

    def smallest(e):
        tr, det = e[0, 0] + e[1, 1], e[0, 0] * e[1, 1] - e[0, 1] * e[1, 0]
        return 0.5 * (tr - math.sqrt(tr * tr - 4.0 * det))
    for k, low, high, refused in ((-1.66e6, 0.5, 0.6, False), (-1.68e6, -0.07, -0.05, True)):
        e = effective(k)
        assert e[0, 0] > 300.0 and e[1, 1] > 4.0 and low < smallest(e) < high
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', AccuracyWarning)
            scheme = NewmarkScheme(two_dof(load), dt, k_initial=[K0], stiffness_source='model',
                                   stiffness=lambda s, k=k: [k])
            scheme.propose()
            if refused:
                with pytest.raises(ValueError, match=r'^stiffness\(u\) = -1680000.0 N/m at '
                                   r'u = \S+ m makes the effective mass M \+ dt/2 C \+ '
                                   r'dt\^2/4 K non-positive$'):
                    scheme.commit([0.0])
                assert scheme.status == 'pending' and scheme.state.n == 0
            else:
                assert scheme.commit([0.0]).k[0] == k and scheme.state.n == 1


def test_a_tyre_stiffness_that_leaves_the_effective_mass_indefinite_is_refused_at_a_positive_tangent():
    # The effective mass of a positive specimen tangent k is taken as positive definite without
    # its eigenvalues only when M + dt/2 C + dt^2/4 K is. Here the wheel's own spring is so
    # negative that it is not: with k = 1e4 N/m the wheel's diagonal entry of the effective
    # mass is M2 + dt/2 C + dt^2/4 (KT' + k) = 40 + 1.5 + 2.5e-5 (-1.8e6 + 1e4) = -3.25 kg.
    dt, kt_negative, k = 1e-2, -1.8e6, 1.0e4
    structure = Structure(mass=np.diag([M1, M2]), damping=[[C, -C], [-C, C]],
                          stiffness=[[0.0, 0.0], [0.0, kt_negative]], coupling=[[-1.0, 1.0]],
                          load=load, dofs=('body', 'wheel'))
    assert M2 + 0.5 * dt * C + 0.25 * dt * dt * (kt_negative + k) == pytest.approx(-3.25)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', AccuracyWarning)
        scheme = NewmarkScheme(structure, dt, k_initial=[K0], stiffness_source='model',
                               stiffness=lambda s: [k])
        scheme.propose()
        with pytest.raises(ValueError, match=r'^stiffness\(u\) = 10000.0 N/m at u = \S+ m '
                           r'makes the effective mass M \+ dt/2 C \+ dt\^2/4 K non-positive$'):
            scheme.commit([0.0])
    assert scheme.status == 'pending' and scheme.state.n == 0
    # The two-DOF structure itself, with every tangent of a positive range: all accepted, and
    # each step's effective mass is positive definite (its Cholesky factor exists).
    for k in (0.0, 1.0, 3.0e4, 1.0e7):
        scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=[K0], stiffness_source='model',
                               stiffness=lambda s, k=k: [k])
        scheme.propose()
        assert scheme.commit([0.0]).k[0] == k
        np.linalg.cholesky(np.diag([M1, M2]) + 0.5e-3 * np.array([[C, -C], [-C, C]])
                           + 0.25e-6 * np.array([[k, -k], [-k, KT + k]]))


# --- the n-DOF scheme's arguments -----------------------------------------------------------

@pytest.mark.parametrize('change, message', [
    (dict(dt=0.0), 'dt must be positive, got 0.0 s'),
    (dict(dt=math.nan), 'dt must be finite, got nan s'),
    (dict(dt='short'), "dt must be a real number [s], got 'short'"),
    (dict(k_initial=[0.0]), 'k_initial must be positive, got 0.0 N/m (element 0)'),
    (dict(k_initial=[-math.inf]), 'k_initial must be finite, got -inf N/m (element 0)'),
    (dict(k_initial=['stiff']), "k_initial must be real numbers [N/m], got ['stiff']"),
    (dict(u0=[0.0, math.nan]), 'u0 must be finite, got nan m (element 1)'),
    (dict(u0=['low', 0.0]), "u0 must be real numbers [m], got ['low', 0.0]"),
    (dict(v0=[math.inf, 0.0]), 'v0 must be finite, got inf m/s (element 0)'),
    (dict(v0='up'), "v0 must be real numbers [m/s], got 'up'"),
    (dict(r0=[math.nan]), 'r0 must be finite, got nan N (element 0)'),
    (dict(r0=['heavy']), "r0 must be real numbers [N], got ['heavy']"),
    (dict(t0=math.inf), 't0 must be finite, got inf s'),
    (dict(t0='now'), "t0 must be a real number [s], got 'now'"),
    (dict(t_end=math.nan), 't_end must be finite, got nan s'),
    (dict(t_end='soon'), "t_end must be a real number [s], got 'soon'"),
    (dict(k_min_increment=-1.0), 'k_min_increment must be non-negative, got -1.0 m'),
    (dict(k_max_ratio=1.0), 'k_max_ratio must be greater than 1, got 1.0'),
    (dict(stiffness_source='guess'),
     "stiffness_source must be one of ('model', 'measured'), got 'guess'"),
    (dict(stiffness_source='model'),
     "stiffness_source 'model' needs a stiffness callable u [m] -> K [N/m]"),
])
def test_each_scheme_argument_refusal_names_the_parameter_the_value_and_the_unit(change,
                                                                                 message):
    kwargs = dict(dt=1e-3, k_initial=[K0])
    kwargs.update(change)
    with pytest.raises(ValueError, match=exactly(message)):
        NewmarkScheme(two_dof(load), **kwargs)


def test_scalar_initial_values_are_broadcast_and_arrays_copied():
    u0, v0 = np.array([0.01, -0.002]), np.array([0.3, -0.1])
    k_initial, r0 = np.array([K0]), np.array([12.0])
    scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=k_initial, u0=u0, v0=v0, r0=r0)
    for given in (u0, v0, k_initial, r0):
        given[0] = -7.0                         # the caller reuses its buffers
    s = scheme.state
    assert s.u.tolist() == [0.01, -0.002] and s.v.tolist() == [0.3, -0.1]
    assert s.k.tolist() == [K0] and s.r.tolist() == [12.0]
    scheme = NewmarkScheme(two_dof(load), 1e-3, k_initial=K0, u0=0.01, v0=0.3, r0=12.0)
    s = scheme.state
    assert s.u.tolist() == [0.01, 0.01] and s.v.tolist() == [0.3, 0.3]
    assert s.k.tolist() == [K0] and s.r.tolist() == [12.0]
    assert_array_equal(scheme.tangent(s.k), [[K0, -K0], [-K0, KT + K0]])
    assert scheme.propose().shape == (1,)


def test_the_scheme_s_default_largest_jump_of_the_tangent_is_tenfold():
    for ratio, k1, fallbacks in ((10.5, K, 1), (9.5, 9.5 * K, 0)):
        scheme = one_dof()
        s = scheme.propose()
        scheme.commit(ratio * K * s)
        assert scheme.state.k[0] == pytest.approx(k1, rel=1e-12)
        assert scheme.estimator.n_fallbacks == fallbacks
        assert scheme.estimator.k_max_ratio == 10.0 and scheme.estimator.k_min_increment == 1e-6
