"""Input validation for every core module: errors name the parameter, the value and the unit."""

import math

import numpy as np

SMALL = 16  # arrays of at most this many elements are checked element by element (finite_array)


def _unit(unit: str) -> str:
    return f' {unit}' if unit else ''


def _bracket(unit: str) -> str:
    return f' [{unit}]' if unit else ''


def finite(name: str, value, unit: str = '') -> float:
    '''Return ``value`` as a finite float or raise ValueError naming ``name``.'''
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f'{name} must be a real number{_bracket(unit)}, got {value!r}')
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a real number{_bracket(unit)}, got {value!r}') from None
    if not math.isfinite(x):
        raise ValueError(f'{name} must be finite, got {x!r}{_unit(unit)}')
    return x


def positive(name: str, value, unit: str = '') -> float:
    '''Return ``value`` as a float; raise ValueError unless it is finite and > 0.'''
    x = finite(name, value, unit)
    if x <= 0.0:
        raise ValueError(f'{name} must be positive, got {x!r}{_unit(unit)}')
    return x


def non_negative(name: str, value, unit: str = '') -> float:
    '''Return ``value`` as a float; raise ValueError unless it is finite and >= 0.'''
    x = finite(name, value, unit)
    if x < 0.0:
        raise ValueError(f'{name} must be non-negative, got {x!r}{_unit(unit)}')
    return x


def all_finite(x: np.ndarray) -> bool:
    """Whether every element of float array `x` is finite: for a few elements (the loop's
    forces, every step) math's test, 0.3 us against numpy's 1.7."""
    if x.size <= SMALL:
        return all(map(math.isfinite, x.reshape(-1).tolist()))
    return bool(np.isfinite(x).all())


def finite_array(name: str, value, unit: str = '', shape=None) -> np.ndarray:
    '''Return ``value`` as a finite float ndarray (broadcast to ``shape`` if given).'''
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be real numbers{_bracket(unit)}, got {value!r}') from None
    if not all_finite(x):
        i = int(np.flatnonzero(~np.isfinite(x))[0])
        raise ValueError(
            f'{name} must be finite, got {float(x.flat[i])!r}{_unit(unit)} (element {i})')
    if shape is not None:
        # Already of that shape (the loop's (k,) forces every step): the same copy, without
        # broadcast_to's cost.
        x = x.astype(float) if x.shape == shape else np.broadcast_to(x, shape).astype(float)
    return x


def positive_array(name: str, value, unit: str, shape=None) -> np.ndarray:
    '''Return ``value`` as a float ndarray, every element finite and > 0.'''
    x = finite_array(name, value, unit, shape)
    bad = x <= 0.0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f'{name} must be positive, got {float(x.flat[i])!r} {unit} (element {i})')
    return x


def polytropic_exponent(name, value):
    """Return the polytropic exponent as a float; raise ValueError unless finite and >= 1."""
    n = finite(name, value, '1')
    if n < 1.0:
        raise ValueError(f'{name} must be >= 1 (1 = isothermal), got {n}')
    return n


_FLOATS = (float, np.float64)


def stroke_array(stroke, min_stroke, max_stroke, name='stroke'):
    """Convert a stroke (float or array) to a float ndarray and check its range.

    :param stroke: compression stroke [m], compression positive
    :param min_stroke: smallest admissible stroke (largest extension) [m]
    :param max_stroke: largest admissible compression stroke [m]
    :returns: (ndarray of float, True if the input was a scalar)
    """
    if type(stroke) in _FLOATS and min_stroke <= stroke <= max_stroke and math.isfinite(stroke):
        # the per-step scalar within range (a model's every call): the checks below pass it
        return np.asarray(stroke, dtype=float), True
    s = np.asarray(stroke, dtype=float)
    bad = ~np.isfinite(s)
    if bad.any():
        raise ValueError(f'{name} must be finite, got {s[bad].flat[0]} m')
    out = (s < min_stroke) | (s > max_stroke)
    if out.any():
        raise ValueError(
            f'{name} must be within [{min_stroke:.6g}, {max_stroke:.6g}] m, '
            f'got {s[out].flat[0]:.6g} m')
    return s, s.ndim == 0


def pressure_array(p_gauge, p_ambient, name='p_gauge'):
    """Convert a gauge pressure (float or array) to ndarray; its absolute value must be > 0.

    :param p_gauge: gauge pressure [Pa]
    :param p_ambient: ambient pressure [Pa]
    """
    p = np.asarray(p_gauge, dtype=float)
    bad = ~np.isfinite(p)
    if bad.any():
        raise ValueError(f'{name} must be finite, got {p[bad].flat[0]} Pa')
    low = p + p_ambient <= 0.0
    if low.any():
        raise ValueError(
            f'{name} must be above -p_ambient = {-p_ambient:.6g} Pa (absolute pressure > 0), '
            f'got {p[low].flat[0]:.6g} Pa')
    return p


def out(x, scalar):
    """Return a Python float for scalar input, the ndarray otherwise."""
    return float(x) if scalar else x


def not_text(exc: UnicodeDecodeError) -> str:
    """Why a file named before it cannot be read as text (what a CSV must be). (The
    decoder's position counts from the chunk it was given, not from the file's start.)"""
    return f'is not a text (UTF-8) file: it holds the byte 0x{exc.object[exc.start]:02x}'
