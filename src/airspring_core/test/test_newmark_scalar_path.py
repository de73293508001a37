"""The Newmark scheme's float path for one DOF and one specimen (the loop's SDOF, every step)
is its numpy path on 1 x 1 arrays bit for bit: a whole pseudo-dynamic test through the lockstep
loop (every command and committed record), and the scheme driven directly (both stiffness
sources, measured strokes, a hardening bellows, a coupling other than 1, zeros and negative
zeros) in every state field, the Eq. 28 limit and its warnings; it refuses what the numpy path
refuses with the same words. The numpy path is the scheme with ``scalar_path = False``."""

import math
import struct
import warnings

import numpy as np
import pytest

from airspring_core import loop
from airspring_core.comfort import EnergyBalance
from airspring_core.schemes.newmark import AccuracyWarning, NewmarkScheme, dt_max
from airspring_core.specimens.bellows import make_spring
from airspring_core.structure import Structure

from test_loop_quality import paper_params, run_loop


class _NumpyPath(NewmarkScheme):
    scalar_path = False


def _bits(x) -> bytes:
    return b''.join(struct.pack('<d', v) for v in np.asarray(x, dtype=float).reshape(-1))


def _loop_records(params):
    lp = loop.PseudoDynamicLoop(params)
    commands = []
    cmd = lp.start()
    springs = [lp.experiment.spring]
    while cmd is not None:
        commands.append((cmd.step, cmd.time, cmd.strokes, cmd.pressures_gauge))
        u = cmd.strokes[0]
        lp.on_pressure(cmd.step, float(springs[0].pressure_gauge(u)), True)
        cmd = lp.on_reaction(cmd.step, u, float(springs[0].force(u)))
        last = lp.last
        commands.append((last.step, last.time, last.strokes, last.measured_strokes,
                         last.forces, last.restoring, last.pressure_setpoints, last.pressures,
                         last.energy_error))
    st = lp.stepper.scheme.state
    return lp, commands, [st.n, st.t, st.u, st.v, st.a, st.r, st.k]


@pytest.mark.parametrize('source', ['model', 'measured'])
@pytest.mark.parametrize('spring', [
    {},  # the paper's Fig. 11: toroidal bellows, a 10 kN step, 200 steps
    dict(model='linear', stiffness=31200.0, mass=340.0, damping=6500.0, force=2720.0,
         max_stroke=1.0)])  # paper-malmedahl at ~critical damping (bench/closed_loop.py's)
def test_a_whole_loop_test_is_the_numpy_path_bit_for_bit(monkeypatch, source, spring):
    params = paper_params(stiffness_source=source, **spring)
    fast, fast_rows, fast_state = _loop_records(params)
    monkeypatch.setattr(NewmarkScheme, 'scalar_path', False)
    monkeypatch.setattr(EnergyBalance, 'scalar_path', False)
    ref, ref_rows, ref_state = _loop_records(params)
    assert fast.stepper.scheme._one and not ref.stepper.scheme._one
    assert fast.state == ref.state == loop.DONE and len(fast_rows) == 2 * 201
    assert max(abs(r[2][0]) for r in fast_rows) > 0.01  # a real excursion
    for i, (a, b) in enumerate(zip(fast_rows, ref_rows)):
        assert [_bits(x) for x in a] == [_bits(x) for x in b], i
    assert [_bits(x) for x in fast_state] == [_bits(x) for x in ref_state]
    assert max(abs(r[-1]) for r in fast_rows[1::2]) < 1e-3  # the balance closes (physics)


def _structure(coupling):
    # one DOF with a numerical spring, damping and a coupling other than 1; no load at first
    # (the rest at u0 = 0 gives exact zeros and, through the coupling, negative zeros), then
    # up to 7 kN that compresses the specimen
    def load(t):
        return np.array([0.0 if t < 0.05 else math.copysign(7000.0, coupling)
                         * math.sin(9.0 * t) ** 2])
    return Structure(mass=[[200.0]], damping=[[3000.0]], stiffness=[[2.5e4]],
                     coupling=[[coupling]], load=load)


def _run(cls, source, coupling, dt, n=400):
    spring = make_spring({})  # the toroidal bellows: hardening in compression
    f0 = spring.force(0.0)
    rows = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        scheme = cls(_structure(coupling), dt, k_initial=[spring.stiffness(0.0)], r0=[0.0],
                     stiffness_source=source,
                     stiffness=lambda s: np.array([spring.stiffness(float(s[0]))]))
        for i in range(n):
            s = scheme.propose()
            reached = None if i % 3 else s * (1.0 - 1e-4)  # a rig short of the command
            at = s if reached is None else reached
            st = scheme.commit([spring.force(float(at[0])) - f0], reached)
            rows.append([s, scheme.proposal is None, st.n, st.t, st.u, st.v, st.a, st.r, st.k,
                         scheme.dt_max(), scheme.status])
    messages = [str(w.message) for w in caught if w.category is AccuracyWarning]
    return scheme, rows, messages


@pytest.mark.parametrize('source', ['model', 'measured'])
@pytest.mark.parametrize('coupling, dt', [(1.0, 0.012), (-0.7, 0.0165)])
def test_the_scheme_driven_directly_is_the_numpy_path_bit_for_bit(source, coupling, dt):
    # dt below Eq. 28's limit at rest, above it where the hardening bellows is compressed
    fast, fast_rows, fast_warned = _run(NewmarkScheme, source, coupling, dt)
    ref, ref_rows, ref_warned = _run(_NumpyPath, source, coupling, dt)
    assert fast._one and not ref._one
    zeros = [r[4][0] for r in fast_rows if r[4][0] == 0.0]
    assert zeros and math.copysign(1.0, fast_rows[0][0][0]) == math.copysign(
        1.0, ref_rows[0][0][0])  # the rest: exact zeros, and the command's sign of zero
    for i, (a, b) in enumerate(zip(fast_rows, ref_rows)):
        assert a[-1] == b[-1] and a[1] == b[1], i
        assert [_bits(x) for x in a[:1] + a[2:-1]] == [_bits(x) for x in b[:1] + b[2:-1]], i
    assert fast_warned == ref_warned and fast.n_accuracy_warnings == ref.n_accuracy_warnings
    assert fast.n_accuracy_warnings >= 2 and fast_warned[0].startswith(f'dt = {dt} s exceeds')
    assert len(fast_warned) == fast.n_accuracy_warnings
    assert fast.estimator.n_fallbacks == ref.estimator.n_fallbacks
    # the physics: the steps are beyond the limit only where the tangent is large
    assert min(r[-2] for r in fast_rows) < dt < fast_rows[0][-2]


def _refusal(cls, action):
    spring = make_spring({})
    scheme = cls(_structure(1.0), 1e-3, k_initial=[spring.stiffness(0.0)], r0=[0.0],
                 stiffness_source='model', stiffness=lambda s: BAD_STIFFNESS[0])
    scheme.propose()
    before = [_bits(x) for x in (scheme.state.u, scheme.state.v, scheme.state.a)]
    with pytest.raises((ValueError, FloatingPointError, RuntimeError)) as info:
        action(scheme)
    after = [_bits(x) for x in (scheme.state.u, scheme.state.v, scheme.state.a)]
    assert after == before and scheme.state.n == 0  # nothing changed
    return type(info.value), str(info.value)


BAD_STIFFNESS = [None]


@pytest.mark.parametrize('stiffness, action', [
    ([1e5], lambda s: s.commit([math.nan])),
    ([1e5], lambda s: s.commit([1.0], [math.inf])),
    ([1e5], lambda s: s.commit(['x'])),
    ([math.nan], lambda s: s.commit([1.0])),
    ([-1e12], lambda s: s.commit([1.0])),          # a non-positive effective mass
])
def test_refusals_are_the_numpy_path_s_word_for_word(stiffness, action):
    BAD_STIFFNESS[0] = stiffness
    fast, ref = _refusal(NewmarkScheme, action), _refusal(_NumpyPath, action)
    assert fast == ref


def test_a_non_finite_command_is_refused_with_the_numpy_path_s_words():
    def build(cls):
        return cls(Structure(mass=[[1e-300]], damping=[[0.0]], stiffness=[[0.0]],
                             coupling=[[1.0]], load=lambda t: np.array([1e300])), 1.0,
                   k_initial=[1.0])
    messages = []
    for cls in (NewmarkScheme, _NumpyPath):
        with pytest.raises(FloatingPointError) as info:
            build(cls).propose()
        messages.append(str(info.value))
    assert messages[0] == messages[1] == 'displacement command is nan m at t = 1.0 s'


def test_a_commit_without_a_proposal_is_refused_on_both_paths():
    for cls in (NewmarkScheme, _NumpyPath):
        scheme = cls(_structure(1.0), 1e-3, k_initial=[1e5])
        for commit in (scheme.commit, scheme._commit):
            with pytest.raises(RuntimeError, match=r'^commit\(\) called without a pending '
                                                   r'propose\(\)$'):
                commit([1.0])
        scheme.propose()
        scheme.commit([1.0])
        with pytest.raises(RuntimeError, match='without a pending'):
            scheme.commit([1.0])
        assert scheme.state.n == 1


def test_dt_max_of_floats_is_the_array_path_s():
    m = 340.0
    for k in (31200.0, 1.0, 5e-324, 1e300, math.inf, 0.0, -0.0, -5.0, math.nan):
        fast, array = dt_max(m, k), dt_max(m, np.float64(k))
        assert type(fast) is float and _bits(fast) == _bits(array), k
    assert dt_max(m, 0.0) == math.inf and dt_max(m, math.nan) == math.inf
    # Eq. 28: a tenth of the natural period 2 pi sqrt(M / K)
    assert dt_max(m, 31200.0) == pytest.approx(0.2 * math.pi * math.sqrt(m / 31200.0),
                                               rel=1e-15)


def test_the_structure_evaluates_its_load_once_per_time():
    calls = []

    def load(t):
        calls.append(t)
        return np.array([2.0 * t, -t])
    st = Structure(mass=np.eye(2), damping=np.zeros((2, 2)), stiffness=np.zeros((2, 2)),
                   coupling=[[1.0, -1.0]], load=load)
    f = st.force(0.5)
    assert st.force(0.5) is f and calls == [0.5] and list(f) == [1.0, -0.5]
    assert list(st.force(0.25)) == [0.5, -0.25] and calls == [0.5, 0.25]
    assert list(st.force(0.5)) == [1.0, -0.5] and calls == [0.5, 0.25, 0.5]
    # a list or a float load is taken as before; a non-finite one is refused every time
    assert list(Structure(mass=[[1.0]], damping=[[0.0]], stiffness=[[0.0]], coupling=[[1.0]],
                          load=lambda t: 3.0).force(0.0)) == [3.0]
    bad = Structure(mass=[[1.0]], damping=[[0.0]], stiffness=[[0.0]], coupling=[[1.0]],
                    load=lambda t: [math.nan], name='probe')
    for _ in range(2):
        with pytest.raises(ValueError, match=r'probe: load returned array\(\[nan\]\) N at '
                                             r't = 0.1 s'):
            bad.force(0.1)


class _EigenvaluesEveryStep(NewmarkScheme):
    def _surely_accurate(self, k):
        return False


def test_the_n_dof_accuracy_check_without_eigenvalues_never_misses_a_crossing():
    """Eq. 28 for n DOFs: where the Rayleigh bound says dt is within the limit, the eigenvalues
    say so too (random symmetric M > 0, K and tangents, near the limit and far from it)."""
    rng = np.random.default_rng(7)
    checked = skipped = 0
    for _ in range(400):
        n, k = rng.integers(2, 5), rng.integers(1, 4)
        a = rng.normal(size=(n, n))
        mass = a @ a.T + n * np.eye(n) if rng.random() < 0.5 else np.diag(rng.uniform(1, 2e3, n))
        b = rng.normal(size=(n, n)) * 1e4
        stiffness = 0.5 * (b + b.T) + 3e4 * n * np.eye(n)
        st = Structure(mass=mass, damping=np.zeros((n, n)), stiffness=stiffness,
                       coupling=rng.normal(size=(k, n)), load=lambda t, n=n: np.zeros(n))
        tangents = rng.uniform(1e3, 1e6, k)
        exact = _EigenvaluesEveryStep(st, 1.0, k_initial=tangents)
        dt = exact._dt_max(tangents) * rng.uniform(0.05, 2.0)
        scheme = NewmarkScheme(st, dt, k_initial=tangents)
        assert scheme._mass_floor is not None
        if scheme._surely_accurate(tangents):
            checked += 1
            assert not dt > exact._dt_max(tangents), (dt, exact._dt_max(tangents))
            assert scheme.n_accuracy_warnings == 0
        else:
            skipped += 1
    assert checked > 50 and skipped > 50  # both sides of the margin were met


class _Counted(NewmarkScheme):
    def _surely_accurate(self, k):
        sure = super()._surely_accurate(k)
        self.sure = getattr(self, 'sure', 0) + sure
        return sure


def test_an_n_dof_run_warns_as_the_eigenvalues_do():
    # 2 DOFs, the specimen (the hardening bellows) on the first, a soft numerical spring on the
    # second: the Rayleigh bound is the first DOF's omega^2 itself. dt just within half the
    # limit at rest: the steps near rest skip the eigenvalues, the compression crosses the
    # limit itself (a tangent 4 times the initial one)
    spring = make_spring({})
    f0 = spring.force(0.0)
    st = Structure(mass=np.diag([100.0, 100.0]), damping=np.diag([3000.0, 10.0]),
                   stiffness=np.diag([0.0, 1e3]), coupling=[[1.0, 0.0]],
                   load=lambda t: np.array([5e4 * math.sin(3.0 * t) ** 2, 0.0]))
    k0 = [spring.stiffness(0.0)]
    dt = 0.999 * 0.5 * _EigenvaluesEveryStep(st, 1.0, k_initial=k0)._dt_max(np.array(k0))
    runs = []
    for cls in (_Counted, _EigenvaluesEveryStep):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            scheme = cls(st, dt, k_initial=k0, stiffness_source='model',
                         stiffness=lambda s: np.array([spring.stiffness(float(s[0]))]))
            rows = []
            for _ in range(1200):
                s = scheme.propose()
                rows.append(_bits(scheme.commit([spring.force(float(s[0])) - f0]).u))
        runs.append((rows, scheme.n_accuracy_warnings,
                     [str(w.message) for w in caught if w.category is AccuracyWarning]))
        if cls is _Counted:
            sure = scheme.sure
    assert runs[0] == runs[1]
    assert 10 < sure < 1200 and runs[0][1] >= 1  # both paths taken, the limit crossed
    assert runs[0][2][0].endswith('for the 2-DOF tangent')


def test_the_rayleigh_bound_is_taken_only_for_symmetric_m_and_k_and_m_positive_definite():
    from airspring_core.schemes.newmark import _mass_floor
    k = np.diag([0.0, 1e4])
    assert _mass_floor(np.diag([0.5, 0.7]), k) == 0.5                  # below 1 kg too
    assert _mass_floor(np.array([[2.0, 1.0], [1.0, 2.0]]), k) == pytest.approx(1.0, rel=1e-15)
    assert _mass_floor(np.diag([1.0, 0.0]), k) is None                 # singular
    assert _mass_floor(np.diag([1.0, -1.0]), k) is None                # indefinite
    assert _mass_floor(np.array([[2.0, 1.0], [0.0, 2.0]]), k) is None  # M not symmetric
    assert _mass_floor(np.eye(2), np.array([[0.0, 1.0], [0.0, 0.0]])) is None  # K not symmetric
    assert _mass_floor(np.array([[3.0]]), np.array([[0.0]])) is None   # one DOF: the division
    # an indefinite mass is checked by its eigenvalues: omega^2 = 1e6 1/s^2 of the first DOF
    # puts Eq. 28's limit at 0.2 pi / 1e3 s < dt = 1 ms
    st = Structure(mass=np.diag([1.0, -1.0]), damping=np.zeros((2, 2)), stiffness=k,
                   coupling=[[1.0, 0.0]], load=lambda t: np.zeros(2))
    with pytest.warns(AccuracyWarning, match=r'dt_max = 0.000628319 s \(Eq. 28\) for the '
                                             r'2-DOF tangent'):
        NewmarkScheme(st, 1e-3, k_initial=[1e6])


def test_dt_max_of_masses_and_one_stiffness_and_of_numpy_scalars():
    masses = np.array([340.0, 50.0])
    got = dt_max(masses, 31200.0)  # the array path: one limit per mass
    assert got.shape == (2,)
    assert list(got) == [dt_max(340.0, 31200.0), dt_max(50.0, 31200.0)]
    for args in ((340.0, np.float64(31200.0)), (np.float64(340.0), 31200.0), (340, 31200.0)):
        assert type(dt_max(*args)) is float and dt_max(*args) == dt_max(340.0, 31200.0)


def test_the_stepper_hands_the_stroke_reached_to_any_scheme():
    from airspring_core.schemes.newmark import NewmarkStepper
    from airspring_core.schemes import make_scheme
    from airspring_core.structures import sdof
    load = lambda t: 1000.0
    stepper = NewmarkStepper(50.0, 10.0, 1e-3, load, 1e5, scheme='alpha_os',
                             scheme_options={'alpha': -0.1})
    scheme = make_scheme('alpha_os', sdof({'mass': 50.0, 'damping': 10.0}, load), 1e-3,
                         k_initial=[1e5], u0=[0.0], v0=[0.0], r0=[0.0], alpha=-0.1,
                         min_increment=1e-6)
    for i in range(1, 6):
        u = stepper.propose()
        assert u == float(scheme.propose()[0])
        reached = 0.9 * u + 1e-5 * i  # a rig short of the command: the tangent's secant
        a = stepper.commit(1.2e5 * reached, u_measured=reached)
        b = scheme.commit([1.2e5 * reached], [reached])
        assert (a.u, a.k) == (float(b.u[0]), float(b.k[0]))
    assert a.k == pytest.approx(1.2e5, rel=1e-9)  # the secant of the reached strokes


def test_a_step_within_the_bound_then_one_beyond_the_limit_warns():
    # 2 DOFs, the Rayleigh bound is the first DOF's omega^2: dt within half its limit at the
    # initial tangent, then the model tangent jumps tenfold, beyond the limit itself
    st = Structure(mass=np.diag([100.0, 100.0]), damping=np.zeros((2, 2)),
                   stiffness=np.diag([0.0, 1e3]), coupling=[[1.0, 0.0]],
                   load=lambda t: np.array([100.0, 0.0]))
    k0 = 1e5
    dt = 0.9 * 0.5 * _EigenvaluesEveryStep(st, 1.0, k_initial=[k0])._dt_max(np.array([k0]))
    counts = []
    for cls in (_Counted, _EigenvaluesEveryStep):
        calls = []

        def stiffness(s):
            calls.append(1)
            return np.array([k0 if len(calls) == 1 else 10.0 * k0])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            scheme = cls(st, dt, k_initial=[k0], stiffness_source='model', stiffness=stiffness)
            for _ in range(3):
                scheme.propose()
                scheme.commit([k0 * 1e-3])
        counts.append([str(w.message) for w in caught if w.category is AccuracyWarning])
        if cls is _Counted:
            assert scheme.sure == 2  # the initial tangent and step 1's
    assert counts[0] == counts[1] and len(counts[0]) == 1


def test_the_strokes_reached_set_the_displacements_of_a_square_coupling_only():
    spring_k = 1e5
    for coupling in ([[-0.7]], [[1.0, 0.0], [1.0, 1.0]], [[-1.0, 1.0]]):
        k = len(coupling)
        n = len(coupling[0])
        st = Structure(mass=np.diag([50.0] * n), damping=np.zeros((n, n)),
                       stiffness=np.diag([0.0] * (n - 1) + [2e5]), coupling=coupling,
                       load=lambda t, n=n: np.array([500.0] + [0.0] * (n - 1)))
        a = NewmarkScheme(st, 1e-3, k_initial=[spring_k] * k)
        b = NewmarkScheme(st, 1e-3, k_initial=[spring_k] * k)
        s = a.propose()
        assert list(s) == list(b.propose())
        reached = s * (1.0 - 1e-3)  # a rig short of the command
        sa = a.commit(spring_k * reached, reached)
        sb = b.commit(spring_k * reached)
        assert a.n_steps == 1 and b.n_steps == 1 and sa.n == 1
        if k == n:  # the reached strokes are the displacements: u = L^-1 s
            assert _bits(sa.u) == _bits(np.linalg.solve(np.array(coupling), reached) if n > 1
                                        else reached / coupling[0][0])
        else:       # otherwise they set only the tangent estimate (Eq. 22)
            assert _bits(sa.u) == _bits(sb.u)
        assert _bits(sa.k) != _bits(sb.k)  # the estimate of the reached strokes
        assert sa.k == pytest.approx(spring_k, rel=1e-9)  # the secant of a linear spring
