"""finite_array with a shape: a value already of that shape is copied (as a broadcast one is),
so a caller that keeps the result never shares the caller's array, and the values are exact."""

import math

import numpy as np
import pytest

from airspring_core import validation as v


def test_a_value_of_the_shape_is_an_exact_independent_copy():
    given = np.array([1.5, -0.0, 3e-310])
    got = v.finite_array('r', given, 'N', (3,))
    assert got is not given and got.dtype == float and got.shape == (3,)
    assert got.tobytes() == given.tobytes()  # bit for bit, -0.0 and the subnormal kept
    got[0] = 9.0
    assert given[0] == 1.5  # the caller's array is not the result
    assert got.flags.writeable


def test_a_broadcast_value_and_a_list_give_the_same_array():
    assert v.finite_array('r', 2.0, 'N', (2,)).tolist() == [2.0, 2.0]
    assert v.finite_array('r', [2], 'N', (1,)).tolist() == [2.0]
    assert v.finite_array('r', [2.0], 'N', (3,)).tolist() == [2.0, 2.0, 2.0]
    a = np.arange(6.0).reshape(2, 3)[:, ::2]  # not contiguous, already of the shape
    got = v.finite_array('r', a, 'N', (2, 2))
    assert got.tolist() == a.tolist() and got is not a


@pytest.mark.parametrize('size', [1, 2, v.SMALL, v.SMALL + 1, 100])
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_a_non_finite_element_is_named_by_its_index_for_small_and_large_arrays(size, bad):
    # (arrays of up to SMALL elements are tested element by element, larger ones by numpy)
    for at in sorted({0, size // 2, size - 1}):
        x = [1e308] * size  # (finite, and their sum is not)
        x[at] = bad
        with pytest.raises(ValueError, match=rf'^r must be finite, got {bad!r} N \(element '
                                             rf'{at}\)$'):
            v.finite_array('r', x, 'N')
    assert v.finite_array('r', [1e308] * size, 'N').tolist() == [1e308] * size
    assert v.finite_array('r', [[-1.0]] * size, 'N').shape == (size, 1)
