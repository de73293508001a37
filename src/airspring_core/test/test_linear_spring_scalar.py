"""The linear spring's scalar path (the bellows node's and the loop's per-step floats, no numpy)
gives the array path's results bit for bit, and refuses what the array path refuses with the
same words."""

import math
import struct

import numpy as np
import pytest

from airspring_core.specimens import bellows as bm

STROKES = (0.0, -0.0, 1e-300, -1e-300, 5e-324, 0.0123456789, -0.0421, 0.5, 1e300, -1e300)
PRESSURES = (0.0, -0.0, 2.0e5, -9.9e4, 1e-300, 3.3e7, -1e300)


def _bits(x: float) -> bytes:
    return struct.pack('<d', x)


@pytest.mark.parametrize('k', [31200.0, 40000.0, 1.0, 7.77e5])
def test_force_at_pressure_scalar_equals_the_array_path_bit_for_bit(k):
    spring = bm.LinearSpring(k)
    for s in STROKES:
        for p in PRESSURES:
            fast = spring.force_at_pressure(s, p)
            array = spring.force_at_pressure(np.array([s]), np.array(p))[0]  # numpy path
            zero_d = spring.force_at_pressure(np.float64(s), np.float64(p))  # numpy path too
            assert type(fast) is float
            assert _bits(fast) == _bits(float(array)) == _bits(zero_d), (s, p)
            assert fast == k * s  # the physics: F = k s, the pressure has no effect


def test_pressure_gauge_scalar_equals_the_array_path():
    spring = bm.LinearSpring(31200.0)
    for s in STROKES:
        fast = spring.pressure_gauge(s)
        assert type(fast) is float
        assert _bits(fast) == _bits(spring.pressure_gauge(np.float64(s))) == _bits(0.0)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_scalars_are_refused_as_before(bad):
    spring = bm.LinearSpring(31200.0)
    for args, word in (((bad, 2.0e5), 'stroke'), ((0.01, bad), 'p_gauge')):
        with pytest.raises(ValueError) as fast:
            spring.force_at_pressure(*args)
        with pytest.raises(ValueError) as array:
            spring.force_at_pressure(*(np.float64(a) for a in args))
        assert str(fast.value) == str(array.value)
        assert str(fast.value).startswith(f'{word} must be finite, got {bad}')
    with pytest.raises(ValueError, match=f'stroke must be finite, got {bad} m'):
        spring.pressure_gauge(bad)


def test_the_array_path_returns_a_float_for_scalars_and_an_array_otherwise():
    spring = bm.LinearSpring(31200.0)
    zero_d = spring.force_at_pressure(np.float64(0.01), np.float64(2.0e5))
    assert type(zero_d) is float and zero_d == 312.0
    strokes = spring.force_at_pressure(np.array([0.01, -0.02]), np.float64(2.0e5))
    assert isinstance(strokes, np.ndarray) and strokes.tolist() == [312.0, -624.0]
    # a scalar stroke at several pressures: one force a pressure (the pressure has no effect)
    pressures = spring.force_at_pressure(np.float64(0.01), np.array([1.0e5, 3.0e5]))
    assert isinstance(pressures, np.ndarray) and pressures.tolist() == [312.0, 312.0]


@pytest.mark.parametrize('k', [31200.0, 1.0, 7.77e5])
def test_force_and_stiffness_scalars_equal_the_array_path_bit_for_bit(k):
    spring = bm.LinearSpring(k)
    for s in STROKES:
        for name in ('force', 'stiffness'):
            fast = getattr(spring, name)(s)
            assert type(fast) is float
            assert _bits(fast) == _bits(getattr(spring, name)(np.float64(s))) == \
                _bits(float(getattr(spring, name)(np.array([s]))[0])), (name, s)
        assert spring.force(s) == k * s and spring.stiffness(s) == k  # F = k s, K = k
    for bad in (math.nan, math.inf, -math.inf):
        for name in ('force', 'stiffness'):
            with pytest.raises(ValueError, match=f'^stroke must be finite, got {bad} m$'):
                getattr(spring, name)(bad)
