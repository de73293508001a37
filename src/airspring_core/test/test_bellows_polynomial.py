"""The toroidal bellows' polynomials (area, dA/ds, the volume change) evaluated once set up give
numpy's Polynomial.__call__ bit for bit, for floats, numpy scalars, 0-d and n-d arrays, zeros
and negative zeros; and a stroke checked on the scalar path is the array path's, its refusals
word for word."""

import math
import struct

import numpy as np
import pytest

from airspring_core.specimens import bellows as bm
from airspring_core.validation import stroke_array

POINTS = (0.0, -0.0, 5e-324, -5e-324, 1e-300, 0.0123456789, -0.0123, 0.1, -0.025, 0.2, 1e150,
          -1e150, 1e300)


def _bits(x) -> bytes:
    return b''.join(struct.pack('<d', v) for v in np.asarray(x, dtype=float).reshape(-1))


@pytest.mark.parametrize('variant', ['membrane', 'membrane_exact', 'as_printed'])
def test_the_polynomials_are_numpy_s_bit_for_bit(variant):
    geometry = bm.ToroidalBellows(0.05, 0.2, variant)
    grid = np.array(POINTS)
    for value in (geometry._area, geometry._darea, geometry._dv):
        poly = value.polynomial
        for x in POINTS:
            for arg in (x, np.float64(x), np.asarray(x)):
                got, ref = value(arg), poly(arg)
                assert type(got) is type(ref) and _bits(got) == _bits(ref), (variant, x, arg)
        for arg in (grid, grid.reshape(-1, 1), grid.reshape(1, -1)[:, ::2]):
            got, ref = value(arg), poly(arg)
            assert got.shape == ref.shape and _bits(got) == _bits(ref)
    # the physics: the volume change is minus the integral of the area (the midpoint rule of a
    # polynomial of degree <= 2 over a short interval), and compression shrinks the chamber
    s, h = 0.02, 1e-6
    assert geometry.delta_volume(s + h) - geometry.delta_volume(s - h) == pytest.approx(
        -2 * h * geometry.area(s), rel=1e-8)
    assert geometry.delta_volume(0.01) < 0.0 == geometry.delta_volume(0.0)


@pytest.mark.parametrize('low, high', [(-0.025, 0.1), (-math.inf, math.inf)])
def test_a_stroke_on_the_scalar_path_is_the_array_path_s(low, high):
    for x in POINTS + (low, high, math.nextafter(high, math.inf), math.nan, math.inf,
                       -math.inf):
        results = []
        for arg in (x, np.float64(x), np.asarray(x)):  # the last one takes the array path
            try:
                s, scalar = stroke_array(arg, low, high)
                results.append(('ok', type(s), s.ndim, s.dtype, _bits(s), scalar))
            except ValueError as exc:
                results.append(('refused', str(exc)))
        assert results[0] == results[1] == results[2], (x, results)
    with pytest.raises(ValueError, match=r'^stroke must be within \[-0.025, 0.1\] m, got 0.2 m$'):
        stroke_array(0.2, -0.025, 0.1)
    with pytest.raises(ValueError, match='^stroke must be finite, got nan m$'):
        stroke_array(math.nan, low, high)
