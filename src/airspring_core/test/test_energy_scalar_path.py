"""The energy balance's float path for one DOF and one specimen (the lockstep loop's SDOF,
every step) gives the numpy path's figures bit for bit: every step's error and the running
input work, dissipation and specimen work, with and without static loads, through zeros and
negative zeros; and a committed Newmark run still balances (the physics, not only the
arithmetic)."""

import math
import struct

import numpy as np
import pytest

from airspring_core.comfort import EnergyBalance, energy_balance
from airspring_core.structure import Structure
from airspring_core.structures import sdof


class _NumpyPath(EnergyBalance):
    scalar_path = False


def _bits(x) -> bytes:
    return struct.pack('<d', float(x))


def _structures():
    yield sdof({'mass': 340.0, 'damping': 6500.0}, lambda t: 2000.0 * math.sin(6.0 * t)), None
    yield sdof({'mass': 1.0, 'damping': 0.0}), None  # no load, no damping: zeros everywhere
    # one DOF with a numerical spring and a coupling other than 1, with a static load
    yield Structure(mass=[[55.5]], damping=[[123.4]], stiffness=[[2.5e5]], coupling=[[-0.7]],
                    load=lambda t: np.array([1e3 * math.cos(t) - 300.0])), [417.0]


def _record(seed: int, n: int = 400):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    u = rng.normal(0.0, 0.02, (n, 1))
    v = rng.normal(0.0, 0.5, (n, 1))
    r = rng.normal(0.0, 1e3, (n, 1))
    # exact zeros, negative zeros and repeated values (zero increments)
    u[5:9] = 0.0
    u[9:12] = -0.0
    v[20:25] = -0.0
    r[30:33] = -0.0
    u[40:44] = u[39]
    u[50] = 1e-300
    r[60] = -1e300 * 1e-8
    return t, u, v, r


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_the_float_path_is_the_numpy_path_bit_for_bit(seed):
    for structure, static in _structures():
        t, u, v, r = _record(seed)
        fast = EnergyBalance(structure, t[0], u[0], v[0], r[0], static)
        ref = _NumpyPath(structure, t[0], u[0], v[0], r[0], static)
        assert fast._one is not None and ref._one is None
        for i in range(1, len(t)):
            # the loop passes (1,) arrays; sequences and scalars are taken as before
            args = (t[i], u[i], v[i], r[i]) if i % 3 else (t[i], list(u[i]), float(v[i, 0]),
                                                         r[i])
            a, b = fast.add(*args), ref.add(t[i], u[i], v[i], r[i])
            assert type(a) is float and _bits(a) == _bits(b), (i, a, b)
            for name in ('w_in', 'dissipated', 'w_r', 'scale'):
                assert _bits(getattr(fast, name)) == _bits(getattr(ref, name)), (i, name)


def test_a_wrong_size_is_refused_as_before():
    structure = sdof({'mass': 2.0, 'damping': 1.0})
    for cls in (EnergyBalance, _NumpyPath):
        balance = cls(structure, 0.0, [0.0], [0.0], [0.0])
        with pytest.raises(ValueError, match='reshape'):
            balance.add(1e-3, [0.1, 0.2], [0.0], [0.0])


def test_an_average_acceleration_run_balances_on_the_float_path():
    """Newmark's average acceleration conserves energy exactly for a linear spring: the error
    of an undamped, unloaded oscillator released from u0 stays at rounding level, and is
    large when the record is perturbed (the figure can fail)."""
    from airspring_core.schemes.newmark import NewmarkStepper
    k, m, dt = 31200.0, 340.0, 1e-3
    stepper = NewmarkStepper(m, 0.0, dt, lambda t: 1000.0 if t < 0.01 else 0.0, k, u0=0.0)
    rows = [(0.0, 0.0, 0.0, 0.0)]
    for _ in range(3000):
        st = stepper.step(lambda x: k * x)
        rows.append((st.t, st.u, st.v, st.r))
    run = type('Run', (), {})()
    run.t, run.u, run.v, run.r = (np.array(c) for c in zip(*rows))
    errors = energy_balance(sdof({'mass': m, 'damping': 0.0},
                                 lambda t: 1000.0 if t < 0.01 else 0.0), run)
    assert np.max(np.abs(errors)) < 1e-9
    run.r = run.r * 1.01  # a spring 1 % stiffer than the one integrated: energy is created
    errors = energy_balance(sdof({'mass': m, 'damping': 0.0},
                                 lambda t: 1000.0 if t < 0.01 else 0.0), run)
    assert np.max(np.abs(errors)) > 1e-3
