"""A root of a scalar function on a bracket, by Brent's method, in plain Python.

The same algorithm and stopping rule as SciPy's `scipy.optimize.brentq` (Brent 1973, the
`brentq.c` of SciPy), so that a node that only needs a root does not import scipy.optimize
(about 0.6 s of a process's start on this project's machine). tests in
`airspring_core/test/test_roots.py` compare it with SciPy's.
"""

import math
from typing import Callable

# Machine epsilon of a float, and brentq's default relative tolerance (4 eps).
EPS = 2.220446049250313e-16


def brent(f: Callable[[float], float], a: float, b: float, xtol: float = 2e-12,
          rtol: float = 4 * EPS, maxiter: int = 100) -> float:
    """A root of ``f`` in [a, b], where f(a) and f(b) differ in sign, to within
    ``xtol + rtol * |x|``.

    :raises ValueError: f(a) and f(b) have the same sign, a tolerance is not positive, or no
        root within ``maxiter`` iterations (each message names the values).
    """
    if not xtol > 0.0 or not rtol >= 4 * EPS:
        raise ValueError(f'brent: xtol must be > 0 and rtol >= 4 eps, got xtol = {xtol!r}, '
                         f'rtol = {rtol!r}')
    xpre, xcur = float(a), float(b)
    fpre, fcur = float(f(xpre)), float(f(xcur))
    if math.isnan(fpre) or math.isnan(fcur) or fpre * fcur > 0.0:
        raise ValueError(f'brent: f(a) and f(b) must differ in sign, got f({xpre:.6g}) = '
                         f'{fpre:.6g} and f({xcur:.6g}) = {fcur:.6g}')
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    xblk = fblk = spre = scur = 0.0
    for _ in range(maxiter):
        if fpre * fcur < 0.0:
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate (secant)
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate (inverse quadratic)
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry  # good short step
            else:
                spre = scur = sbis  # bisect
        else:
            spre = scur = sbis  # bisect
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = float(f(xcur))
    raise ValueError(f'brent: no root within {maxiter} iterations in [{a:.6g}, {b:.6g}]')
