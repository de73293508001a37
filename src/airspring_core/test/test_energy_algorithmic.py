"""The energy balance of a Newmark scheme with gamma = 1/2 counts its stored energy
c a' M a / 2, c = (beta - 1/4) dt^2 (docs/newmark-derivation.md, "Energy balance").

The reference is a central difference written out here, by hand, on one mass (not the code's
scheme): for it the identity of the derivation must close to round-off, and the plain
kinetic energy must miss by exactly -dt^2/8 m (a_n^2 - a_0^2).
"""

import numpy as np
import pytest

from airspring_core import loop
from airspring_core.comfort import EnergyBalance, energy_balance
from airspring_core.experiment import StructureExperiment
from airspring_core.schemes import SCHEMES, algorithmic_energy
from airspring_core.structures import sdof
from test_loop_specimens import FULL, TABLE, resolve

M, K, F, DT = 50.0, 31200.0, 1000.0, 1e-3  # kg, N/m, N (a step load), s


def central_difference(c_damp, n=400, spring=lambda u: K * u):
    """u, v, a, r (n+1,) of m a + c v + r(u) = F from rest: beta = 0, gamma = 1/2."""
    u, v = [0.0], [0.0]
    r = [spring(0.0)]
    a = [(F - r[0]) / M]
    for _ in range(n):
        u1 = u[-1] + DT * v[-1] + 0.5 * DT * DT * a[-1]
        r1 = spring(u1)
        a1 = (F - r1 - c_damp * (v[-1] + 0.5 * DT * a[-1])) / (M + 0.5 * DT * c_damp)
        v1 = v[-1] + 0.5 * DT * (a[-1] + a1)
        u.append(u1), v.append(v1), a.append(a1), r.append(r1)
    return tuple(np.array(x) for x in (u, v, a, r))


def balance_of(c_damp, c, states):
    u, v, a, r = states
    s = sdof({'mass': M, 'damping': c_damp}, lambda t: F)
    b = EnergyBalance(s, 0.0, [u[0]], [v[0]], [r[0]], a0=[a[0]], algorithmic=c)
    errors = [b.add((i + 1) * DT, [u[i + 1]], [v[i + 1]], [r[i + 1]], [a[i + 1]])
              for i in range(len(u) - 1)]
    return np.array(errors), b


@pytest.mark.parametrize('c_damp', [0.0, 2000.0])
def test_the_central_difference_balances_to_round_off_with_its_stored_energy(c_damp):
    states = central_difference(c_damp)
    errors, b = balance_of(c_damp, -0.25 * DT * DT, states)
    assert np.max(np.abs(errors)) < 1e-13
    assert b.w_in == pytest.approx(F * states[0][-1], rel=1e-12)  # a constant load: F u


@pytest.mark.parametrize('c_damp', [0.0, 2000.0])
def test_without_it_the_balance_misses_by_the_scheme_s_stored_energy(c_damp):
    u, v, a, r = states = central_difference(c_damp)
    errors, b = balance_of(c_damp, 0.0, states)
    missed = -DT * DT / 8.0 * M * (a[1:] ** 2 - a[0] ** 2)  # the derivation's term, by hand
    scale = np.maximum.accumulate(np.abs(F * u[1:]))
    np.testing.assert_allclose(errors, missed / scale, rtol=1e-9, atol=1e-14)
    # the miss is of order (omega dt)^2 of the work (1.6e-4 undamped); with damping the first
    # step's acceleration falls and its work is small: 1.9e-2 there, over max_energy_error's 1e-2
    assert np.max(np.abs(errors)) == pytest.approx(1.56e-4 if c_damp == 0.0 else 1.94e-2,
                                                   rel=5e-3)


def test_a_nonlinear_spring_closes_the_same():
    """The identity needs only equilibrium at both ends: a hardening spring closes too."""
    states = central_difference(500.0, spring=lambda u: K * u * (1.0 + 400.0 * u * u))
    errors, _ = balance_of(500.0, -0.25 * DT * DT, states)
    assert np.max(np.abs(errors)) < 1e-13


def test_each_scheme_s_coefficient():
    assert algorithmic_energy(SCHEMES['explicit_newmark'], 2e-3) == -0.25 * 4e-6
    assert algorithmic_energy(SCHEMES['newmark'], 2e-3) == 0.0  # beta = 1/4: none
    assert algorithmic_energy(SCHEMES['alpha_os'], 2e-3) == 0.0  # no class-level beta
    structure = sdof({'mass': M}, lambda t: F)
    for alpha in (0.0, -0.1):  # alpha = 0: beta = 1/4; alpha < 0: gamma != 1/2, none
        scheme = SCHEMES['alpha_os'](structure, DT, k_initial=[K], alpha=alpha)
        assert algorithmic_energy(scheme, DT) == 0.0
    explicit = SCHEMES['explicit_newmark'](structure, DT, k_initial=[K])
    assert (explicit.beta, explicit.gamma) == (0.0, 0.5)


def test_a_missing_acceleration_is_refused_by_name():
    s = sdof({'mass': M}, lambda t: F)
    with pytest.raises(ValueError, match=r'algorithmic = -2.5e-07 s\^2 needs the accelerations '
                                         r'a0 \[m/s\^2\]'):
        EnergyBalance(s, 0.0, [0.0], [0.0], [0.0], algorithmic=-2.5e-7)
    b = EnergyBalance(s, 0.0, [0.0], [0.0], [0.0], a0=[F / M], algorithmic=-2.5e-7)
    with pytest.raises(ValueError, match=r'the accelerations a \[m/s\^2\] are needed '
                                         r'\(algorithmic = -2.5e-07 s\^2\)'):
        b.add(DT, [0.0], [0.0], [0.0])


BUMP = dict(FULL, scheme='explicit_newmark', duration=0.3)


def _loop_on_springs(params, force=None):
    """The lockstep loop answered by its own spring models; returns the committed steps'
    energy errors (force(j, command, previous command) may override the force)."""
    lp = loop.PseudoDynamicLoop(params)
    springs = lp.experiment.springs
    cmd, previous, energy = lp.start(), None, []
    while cmd is not None:
        out = None
        for j in range(lp.k):
            u = cmd.strokes[j]
            f = float(springs[j].force(u)) if force is None else \
                force(springs[j], u, u if previous is None else previous.strokes[j])
            lp.on_pressure(cmd.step, float(springs[j].pressure_gauge(u)), True, j)
            out = lp.on_reaction(cmd.step, u, f, j)
        energy.append(lp.last.energy_error)
        previous, cmd = cmd, out
    return lp, np.array(energy)


def test_the_full_car_on_the_bump_runs_the_explicit_scheme_to_the_end():
    """It held at step 64 on max_energy_error (error -1.92) before the stored energy counted;
    the simulation's energy error is the loop's."""
    params = resolve(TABLE, BUMP)
    lp, energy = _loop_on_springs(params)
    assert lp.state == loop.DONE and len(energy) == lp.n_steps + 1 == 301
    assert np.max(np.abs(energy)) < 1e-12
    exp = StructureExperiment(params)
    sim = energy_balance(exp.structure, exp.simulate(), None, exp.algorithmic_energy())
    np.testing.assert_allclose(energy, sim, rtol=0.0, atol=1e-15)
    plain = energy_balance(exp.structure, exp.simulate())
    assert plain[64] == pytest.approx(-1.92, abs=0.01)  # what tripped the default 1e-2


def test_the_balance_is_an_identity_in_the_committed_strokes():
    """What the balance checks is the integration, not the rig: a rig whose force lags by one
    step (the force of the previous command) makes another test, yet the explicit scheme's
    balance still closes, because equilibrium holds with whatever force was committed. A rig's
    stroke error shows in the tracking error instead (comfort.tracking_error)."""
    params = resolve(TABLE, dict(BUMP, max_energy_error=1e9))
    lp, energy = _loop_on_springs(params, force=lambda spring, u, before: float(
        spring.force(before)))
    assert lp.state == loop.DONE and np.max(np.abs(energy)) < 1e-12
    exp = StructureExperiment(params)
    lag_free = exp.simulate().command[-1]
    assert np.max(np.abs(np.array(lp.command.strokes) - lag_free)) > 1e-4  # another test
