"""Air-spring physics for pseudo-dynamic tests (pure Python/numpy, no ROS).

After De Melo, Pereira & Morais, Appl. Sci. 2018, 8, 1049, Sec. 2, with the sign and typo
corrections derived in docs/bellows-derivation.md; three geometries of the toroidal bellows
(``membrane``, ``membrane_exact``, ``arc``), the paper's printed one, a table and a linear spring.  Conventions: SI units, compression stroke
``s`` positive (``s = 2 a``, ``a`` the ovalization amplitude, each flange moves inward by a),
forces positive in compression, pressures named ``*_gauge`` or ``*_abs``.

Every spring has the interface :class:`Spring`; all methods accept a float or a numpy array of
strokes and evaluate the batch as one numpy expression.
"""

import functools
import math
from typing import Mapping, Protocol, runtime_checkable

import numpy as np

from airspring_core import validation as _checks
from airspring_core.specimens import (MODEL_NAMES, SHELL_MODEL_NAMES, SPECIMENS,
                                      register)
from airspring_core.specimens.shell import ShellStiffness
from airspring_core.specimens.tabulated import NUMATICS_TABLE, TabulatedBellows

P_AMBIENT_STD = 101325.0  # standard atmosphere [Pa]
GAMMA_DEFAULT = 1.3  # the paper's polytropic exponent for air [1]

MEMBRANE_VARIANTS = ('membrane', 'membrane_exact', 'as_printed')
_MODEL_OF_VARIANT = {'membrane': 'membrane', 'membrane_exact': 'membrane_exact',
                     'as_printed': 'membrane_as_printed'}


@runtime_checkable
class Spring(Protocol):
    """Common interface of every simulated specimen (compression positive, SI units)."""

    max_stroke: float  # largest admissible compression stroke [m]

    def force(self, stroke):
        """Restoring force [N] at a compression stroke [m]."""

    def stiffness(self, stroke):
        """Tangent stiffness dF/ds [N/m] at a compression stroke [m]."""

    def pressure_gauge(self, stroke):
        """Gas-law gauge pressure [Pa] at a compression stroke [m] (the pressure setpoint)."""

    def volume(self, stroke):
        """Chamber volume [m^3] at a compression stroke [m]."""

    def area(self, stroke):
        """Effective area -dV/ds [m^2] at a compression stroke [m]."""

    def force_at_pressure(self, stroke, p_gauge):
        """Force [N] at a compression stroke [m] with an imposed gauge pressure [Pa]."""


# Smallest R/r with a positive effective area at s = 0, per geometry: A(0) = pi (R^2 - c r^2).
_AREA_CONSTANT = {'membrane': 4.0 / 9.0, 'membrane_exact': 2.0 / 3.0,
                  'arc': (math.pi ** 2 - 8.0) / 4.0}


def _stroke_limits(area, volume, low, high, n=2049):
    """Shrink [low, high] to where area > 0 and volume > 0 on either side of s = 0 [m].

    ``area`` and ``volume`` are vectorised callables of the stroke; a sign change on a grid of
    ``n`` strokes per side is refined by bisection to 1e-15 m.
    """
    out = []
    for bound in (low, high):
        s = np.linspace(0.0, bound, n)
        ok = (area(s) > 0.0) & (volume(s) > 0.0)
        if ok.all():
            out.append(float(bound))
            continue
        i = int(np.argmin(ok))  # first bad sample (ok[0] holds: A(0) > 0 is checked first)
        good, bad = s[i - 1], s[i]
        for _ in range(200):
            mid = 0.5 * (good + bad)
            if mid in (good, bad):
                break
            if area(mid) > 0.0 and volume(mid) > 0.0:
                good = mid
            else:
                bad = mid
        out.append(float(good))
    return out[0], out[1]


class _PolynomialValue:
    """A numpy Polynomial's value at x (a float, a numpy scalar or an array): its __call__'s
    arithmetic, the domain map off + scl x and then polyval's Horner steps
    c0 = c[-1] + x 0, c0 = c[-i] + c0 x, with the map's parameters and the coefficients set up
    once instead of at every call; the same numbers bit for bit (test_bellows_polynomial)."""

    __slots__ = ('polynomial', '_off', '_scl', '_coef')

    def __init__(self, polynomial):
        self.polynomial = polynomial
        self._off, self._scl = polynomial.mapparms()
        self._coef = tuple(polynomial.coef[::-1])  # np.float64, highest order first

    def __call__(self, x):
        if type(x) is np.ndarray and x.ndim == 0:
            x = x[()]  # a 0-d array as its numpy scalar: the same arithmetic
        x = self._off + self._scl * x
        first, *rest = self._coef
        c0 = first + x * 0
        for c in rest:
            c0 = c + c0 * x
        return c0


class ToroidalBellows:
    """Single-cell toroidal bellows: outer semi-torus plus cylindrical core, polynomial volume.

    Ovalization mode ``w = -a cos(2 theta)``, ``v = (a/2) sin(2 theta)`` (inextensible to first
    order), compression stroke ``s = 2 a``.  The volume is a polynomial in s
    (docs/bellows-derivation.md, section 1)::

        membrane:       A(s) = pi (R^2 - 4/9 r^2) + pi (28 r/90 + pi R/4) s
                        (the paper's Eq. 4-7 with consistent signs, centroid 2/3 r)
        membrane_exact: A(s) = pi (R^2 - 2/3 r^2) + (3 pi^2 R/16) s + (4 pi/35) s^2
                        (the same mode, volume pi \\oint x^2 dz of the displaced meridian
                        x = R + rho sin(theta) + v cos(theta), z = rho cos(theta) - v sin(theta))
        as_printed:     A(s) = pi (R^2 + 4/9 r^2) + pi (28 r/90 + pi R/4) s
                        (the paper's Eq. 7 literally)

    and ``V(s) = V_geom0 - int_0^s A ds`` with
    ``V_geom0 = pi^2 R r^2 + 4/3 pi r^3 + 2 pi R^2 r`` (all variants).

    :param meridian_radius: meridian radius r [m]
    :param ring_radius: ring radius R [m]
    :param variant: 'membrane', 'membrane_exact' or 'as_printed'
    """

    def __init__(self, meridian_radius, ring_radius, variant='membrane'):
        r = _checks.positive('meridian_radius', meridian_radius, 'm')
        big_r = _checks.positive('ring_radius', ring_radius, 'm')
        if variant not in MEMBRANE_VARIANTS:
            raise ValueError(f'variant must be one of {MEMBRANE_VARIANTS}, got {variant!r}')
        self.meridian_radius = r
        self.ring_radius = big_r
        self.variant = variant
        pi = math.pi
        slope = pi * (28.0 * r / 90.0 + pi * big_r / 4.0)  # [m]
        if variant == 'membrane':
            area = (pi * (big_r ** 2 - 4.0 / 9.0 * r * r), slope)
        elif variant == 'membrane_exact':
            area = (pi * (big_r ** 2 - 2.0 / 3.0 * r * r), 3.0 * pi * pi * big_r / 16.0,
                    4.0 * pi / 35.0)
        else:
            area = (pi * (big_r ** 2 + 4.0 / 9.0 * r * r), slope)
        area = np.polynomial.Polynomial(area)
        self._area = _PolynomialValue(area)
        self._darea = _PolynomialValue(area.deriv())
        self._dv = _PolynomialValue(-area.integ())  # V(s) - V(0), zero at s = 0
        self.volume0 = (pi * pi * big_r * r * r + 4.0 / 3.0 * pi * r ** 3
                        + 2.0 * pi * big_r ** 2 * r)
        if self._area(0.0) <= 0.0:
            ratio = math.sqrt(_AREA_CONSTANT[variant])
            raise ValueError(
                f'ring_radius must exceed {ratio:.6g} meridian_radius = {ratio * r:.6g} m for a '
                f'positive effective area of model {_MODEL_OF_VARIANT[variant]}, '
                f'got {big_r} m')
        # Compression: the flanges meet at s = 2 r.  Extension: the printed model keeps its
        # old bound -2 r; the others stop at -r/2 (a quarter of the height; chord 2.5 r, below
        # the meridian length pi r), as the arc does.
        low = -2.0 * r if variant == 'as_printed' else -0.5 * r
        self.min_stroke, self.max_stroke = _stroke_limits(
            self._area, lambda s: self.volume0 + self._dv(s), low, 2.0 * r)

    def delta_volume(self, stroke):
        """Volume change V(s) - V(0) [m^3] at a compression stroke [m]."""
        return self._dv(np.asarray(stroke, dtype=float))

    def dvolume_ds(self, stroke):
        """dV/ds = -A [m^2] (negative in compression) at a compression stroke [m]."""
        return -self._area(np.asarray(stroke, dtype=float))

    def area(self, stroke):
        """Effective area A = -dV/ds [m^2] at a compression stroke [m]."""
        return self._area(np.asarray(stroke, dtype=float))

    def darea_ds(self, stroke):
        """dA/ds [m] at a compression stroke [m]."""
        return self._darea(np.asarray(stroke, dtype=float))


class ArcBellows:
    """Toroidal bellows whose meridian is a circular arc of constant length pi r.

    The arc joins the flange edges (radius R, axial distance ``c = 2 r - s`` apart) and bulges
    outward; its half-angle alpha and radius rho follow from the length and the chord,
    ``2 rho alpha = pi r`` and ``2 rho sin(alpha) = c`` (alpha = pi/2, rho = r at s = 0).  The
    volume is the core cylinder ``pi R^2 c`` plus the circular segment (area
    ``rho^2 (alpha - sin(alpha) cos(alpha))``, centroid at
    ``R - rho cos(alpha) + 4 rho sin^3(alpha) / (3 (2 alpha - sin(2 alpha)))`` from the axis)
    revolved by Pappus.  ``A = -dV/ds = (dV/dalpha) / (dc/dalpha)`` in closed form;
    dA/ds by the complex-step derivative of that closed form in alpha (exact to rounding).

    :param meridian_radius: meridian radius r at s = 0 [m] (arc length pi r)
    :param ring_radius: ring radius R (flange edge radius) [m]
    """

    variant = 'arc'

    def __init__(self, meridian_radius, ring_radius):
        r = _checks.positive('meridian_radius', meridian_radius, 'm')
        big_r = _checks.positive('ring_radius', ring_radius, 'm')
        self.meridian_radius = r
        self.ring_radius = big_r
        self.length = math.pi * r
        self.volume0 = float(self._volume_alpha(math.pi / 2.0))
        if self._area_alpha(math.pi / 2.0) <= 0.0:
            ratio = math.sqrt(_AREA_CONSTANT['arc'])
            raise ValueError(
                f'ring_radius must exceed {ratio:.6g} meridian_radius = {ratio * r:.6g} m for a '
                f'positive effective area of model arc, got {big_r} m')
        # Extension by a quarter of the height (chord 2.5 r, alpha = 1.06 rad; beyond it the
        # arc flattens and A falls steeply to 0); compression until the flanges meet.
        self.min_stroke, self.max_stroke = _stroke_limits(
            self.area, lambda s: self.volume0 + self.delta_volume(s), -0.5 * r,
            2.0 * r)

    def alpha(self, stroke):
        """Half-angle of the arc [rad] at a compression stroke [m] (bisection + Newton)."""
        ratio = (2.0 * self.meridian_radius - np.asarray(stroke, dtype=float)) / self.length
        lo = np.zeros_like(ratio)
        hi = np.full_like(ratio, math.pi)
        for _ in range(40):  # sin(a)/a decreases on (0, pi)
            mid = 0.5 * (lo + hi)
            above = np.sin(mid) / mid > ratio
            lo = np.where(above, mid, lo)
            hi = np.where(above, hi, mid)
        al = 0.5 * (lo + hi)
        for _ in range(3):  # f = sin(a) - ratio a, f' = cos(a) - ratio
            al = al - (np.sin(al) - ratio * al) / (np.cos(al) - ratio)
        return al

    def _parts(self, al):
        rho = self.length / (2.0 * al)
        sin, cos = np.sin(al), np.cos(al)
        seg = al - sin * cos  # segment area / rho^2
        return rho, sin, cos, seg

    def _volume_alpha(self, al):
        rho, sin, cos, seg = self._parts(al)
        big_r = self.ring_radius
        chord = 2.0 * rho * sin
        return math.pi * big_r ** 2 * chord + 2.0 * math.pi * (
            (big_r - rho * cos) * rho ** 2 * seg + 2.0 / 3.0 * rho ** 3 * sin ** 3)

    def _dchord_dalpha(self, al):
        rho, sin, cos, _ = self._parts(al)
        return 2.0 * rho * (cos - sin / al)

    def _area_alpha(self, al):
        """A = dV/dc = (dV/dalpha) / (dc/dalpha), rho = L/(2 alpha), drho/dalpha = -rho/alpha."""
        rho, sin, cos, seg = self._parts(al)
        big_r = self.ring_radius
        d_core = math.pi * big_r ** 2 * self._dchord_dalpha(al)
        d1 = big_r * rho ** 2 * (2.0 * sin ** 2 - 2.0 * seg / al)
        d2 = -rho ** 3 * (2.0 * cos * sin ** 2 - sin * seg - 3.0 * cos * seg / al)
        d3 = 2.0 * rho ** 3 * (sin ** 2 * cos - sin ** 3 / al)
        return (d_core + 2.0 * math.pi * (d1 + d2 + d3)) / self._dchord_dalpha(al)

    def delta_volume(self, stroke):
        """Volume change V(s) - V(0) [m^3] at a compression stroke [m]."""
        return self._volume_alpha(self.alpha(stroke)) - self.volume0

    def dvolume_ds(self, stroke):
        """dV/ds = -A [m^2] (negative in compression) at a compression stroke [m]."""
        return -self.area(stroke)

    def area(self, stroke):
        """Effective area A = -dV/ds [m^2] at a compression stroke [m]."""
        return self._area_alpha(self.alpha(stroke))

    def darea_ds(self, stroke):
        """dA/ds [m] at a compression stroke [m]: dA/ds = -(dA/dalpha) / (dc/dalpha)."""
        al = self.alpha(stroke)
        h = 1e-30
        da = np.imag(self._area_alpha(al + 1j * h)) / h
        return -da / self._dchord_dalpha(al)


class PneumaticSpring:
    """Air spring: chamber geometry + polytropic gas + optional shell in parallel.

    Gas law ``p_abs V^n = p0_abs v0^n`` with ``V(s) = v0 + dV(s)``; force from the gauge
    pressure ``F = p_gauge A + R_shell``; tangent stiffness
    ``K = p_gauge dA/ds + A dp/ds + K_shell`` with ``dp/ds = -n p_abs (dV/ds) / V``.

    :param geometry: :class:`ToroidalBellows`, :class:`ArcBellows` or :class:`TabulatedBellows`
    :param p0_gauge: gauge pressure at s = 0 [Pa]
    :param p_ambient: ambient pressure [Pa]; 0 applies the gas law to the gauge pressure
    :param v0: chamber volume at s = 0 [m^3]; None or 0 = the geometry's volume, larger values
        add a constant dead volume (reservoir)
    :param gamma: polytropic exponent n >= 1 (1 isothermal, 1.3 the paper's adiabatic)
    :param shell: optional :class:`ShellStiffness` in parallel
    """

    def __init__(self, geometry, p0_gauge=200000.0, p_ambient=P_AMBIENT_STD, v0=None,
                 gamma=GAMMA_DEFAULT, shell=None):
        self.geometry = geometry
        self.p_ambient = _checks.non_negative('p_ambient', p_ambient, 'Pa')
        self.p0_gauge = _checks.finite('p0_gauge', p0_gauge, 'Pa')
        self.p0_abs = self.p0_gauge + self.p_ambient
        if self.p0_abs <= 0.0:
            raise ValueError(f'p0_gauge must exceed -p_ambient = {-self.p_ambient} Pa '
                             f'(absolute pressure > 0), got {self.p0_gauge} Pa')
        self.gamma = _checks.polytropic_exponent('gamma', gamma)
        v_geom = geometry.volume0
        if v0 is None or v0 == 0:
            self.v0 = v_geom
        else:
            self.v0 = _checks.positive('v0', v0, 'm^3')
            if self.v0 < v_geom * (1.0 - 1e-12):
                raise ValueError(f'v0 must be at least the geometric volume {v_geom:.6g} m^3, '
                                 f'got {self.v0:.6g} m^3')
        self.dead_volume = self.v0 - v_geom
        self.shell = shell
        self.min_stroke = geometry.min_stroke
        self.max_stroke = geometry.max_stroke
        self._check_stable()

    def _check_stable(self, n=1025):
        """Refuse a parameter set whose tangent stiffness K is not positive at some stroke.

        K = p_gauge dA/ds + n p_abs A^2/V (+ K_shell) is checked on ``n`` strokes over each side
        of the admissible range; K <= 0 happens for a vacuum (p_gauge < 0) with dA/ds > 0 or a
        table whose area falls steeply.
        """
        s = np.concatenate((np.linspace(self.min_stroke, 0.0, n),
                            np.linspace(0.0, self.max_stroke, n)))
        k = self.stiffness(s)
        bad = ~(k > 0.0)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(
                f'p0_gauge = {self.p0_gauge:g} Pa gives a tangent stiffness K = {k[i]:.6g} N/m '
                f'<= 0 at stroke {s[i]:.6g} m (gauge pressure {self.pressure_gauge(s[i]):.6g} '
                f'Pa times dA/ds = {self.geometry.darea_ds(s[i]):.6g} m outweighs the gas '
                f'term): an unstable specimen; raise p0_gauge')

    def _s(self, stroke):
        return _checks.stroke_array(stroke, self.min_stroke, self.max_stroke)

    def _volume(self, s):
        return self.v0 + self.geometry.delta_volume(s)

    def _p_abs(self, s):
        return self.p0_abs * (self.v0 / self._volume(s)) ** self.gamma

    def _shell_force(self, s):
        return 0.0 if self.shell is None else self.shell.force(s)

    def delta_volume(self, stroke):
        """Volume change V(s) - v0 [m^3] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        return _checks.out(self.geometry.delta_volume(s), scalar)

    def volume(self, stroke):
        """Chamber volume V(s) = v0 + dV(s) [m^3] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        return _checks.out(self._volume(s), scalar)

    def area(self, stroke):
        """Effective area [m^2] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        return _checks.out(self.geometry.area(s), scalar)

    def darea_ds(self, stroke):
        """dA/ds [m] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        return _checks.out(self.geometry.darea_ds(s), scalar)

    def pressure_abs(self, stroke):
        """Gas-law absolute pressure [Pa] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        return _checks.out(self._p_abs(s), scalar)

    def pressure_gauge(self, stroke):
        """Gas-law gauge pressure [Pa] at a compression stroke [m].

        This is the pressure setpoint of the pseudo-dynamic test: the regulator is set to it
        after each displacement step (paper Sec. 3.3.3 and 3.4).
        """
        s, scalar = self._s(stroke)
        return _checks.out(self._p_abs(s) - self.p_ambient, scalar)

    def force(self, stroke):
        """Restoring force F = p_gauge A + R_shell [N] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        f = (self._p_abs(s) - self.p_ambient) * self.geometry.area(s) + self._shell_force(s)
        return _checks.out(f, scalar)

    def force_at_pressure(self, stroke, p_gauge):
        """Force [N] with an imposed gauge pressure: p_gauge A(s) + R_shell(s).

        :param stroke: compression stroke [m]
        :param p_gauge: regulated gauge pressure [Pa] (broadcast against stroke)
        """
        s, scalar = self._s(stroke)
        p = _checks.pressure_array(p_gauge, self.p_ambient)
        f = p * self.geometry.area(s) + self._shell_force(s)
        return _checks.out(f, scalar and p.ndim == 0)

    def stiffness(self, stroke):
        """Tangent stiffness K = dF/ds [N/m] at a compression stroke [m]."""
        s, scalar = self._s(stroke)
        p_abs = self._p_abs(s)
        area = self.geometry.area(s)
        dp_ds = -self.gamma * p_abs * self.geometry.dvolume_ds(s) / self._volume(s)
        k = (p_abs - self.p_ambient) * self.geometry.darea_ds(s) + area * dp_ds
        if self.shell is not None:
            k = k + self.shell.stiffness(s)
        return _checks.out(k, scalar)


class LinearSpring:
    """Linear spring F = k s, no gas (the paper's Malmedahl case, Sec. 3.3.2).

    :param stiffness: spring rate k [N/m]
    """

    min_stroke = -math.inf
    max_stroke = math.inf

    def __init__(self, stiffness=31200.0):
        self.k = _checks.positive('stiffness', stiffness, 'N/m')

    def _s(self, stroke):
        return _checks.stroke_array(stroke, -math.inf, math.inf)

    def force(self, stroke):
        """Restoring force k s [N] at a compression stroke [m]."""
        if type(stroke) is float and math.isfinite(stroke):
            return self.k * stroke  # the per-step scalar: the array path's value without numpy
        s, scalar = self._s(stroke)
        return _checks.out(self.k * s, scalar)

    def stiffness(self, stroke):
        """Tangent stiffness k [N/m] at a compression stroke [m]."""
        if type(stroke) is float and math.isfinite(stroke):
            return self.k  # the per-step scalar (the loop's model tangent), as below
        s, scalar = self._s(stroke)
        return _checks.out(np.full_like(s, self.k), scalar)

    def _zero(self, stroke):
        s, scalar = self._s(stroke)
        return _checks.out(np.zeros_like(s), scalar)

    def pressure_gauge(self, stroke):
        """No gas: 0 Pa gauge at every compression stroke [m]."""
        if type(stroke) is float and math.isfinite(stroke):
            return 0.0  # the nodes' per-step scalar: _zero's value without numpy
        return self._zero(stroke)

    def volume(self, stroke):
        """No gas chamber: 0 m^3 at every compression stroke [m]."""
        return self._zero(stroke)

    def area(self, stroke):
        """No gas chamber: 0 m^2 at every compression stroke [m]."""
        return self._zero(stroke)

    def force_at_pressure(self, stroke, p_gauge):
        """Force k s [N]; the pressure [Pa] has no effect on a linear spring."""
        if type(stroke) is float and type(p_gauge) is float and math.isfinite(stroke) and \
                math.isfinite(p_gauge):
            # The nodes' per-step scalars: the array path's arithmetic (k s + 0.0) without
            # numpy, bit for bit (test_spring_interface); anything else is checked below.
            return self.k * stroke + 0.0
        s, scalar = self._s(stroke)
        p = _checks.pressure_array(p_gauge, math.inf)  # any finite gauge value is accepted
        return _checks.out(self.k * s + np.zeros_like(p), scalar and p.ndim == 0)


# The registered model names (live views of airspring_core.specimens.SPECIMENS).
MODELS = MODEL_NAMES
MEMBRANE_MODELS = SHELL_MODEL_NAMES

DEFAULTS = {
    'meridian_radius': 0.05,
    'ring_radius': 0.2,
    'p0_gauge': 200000.0,
    'p_ambient': P_AMBIENT_STD,
    'v0': 0.0,
    'gamma': GAMMA_DEFAULT,
    'model': 'membrane',
    'stiffness': 31200.0,
    'table': str(NUMATICS_TABLE),
    'include_shell': False,
}


def _as_bool(name, value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ('true', '1', 'yes', 'false', '0',
                                                           'no'):
        return value.strip().lower() in ('true', '1', 'yes')
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    raise ValueError(f'{name} must be a boolean, got {value!r}')


def make_spring(params: Mapping = None):
    """Build a spring from a flat parameter mapping (CLI --set keys / ROS parameters).

    Keys (defaults in :data:`DEFAULTS`): meridian_radius [m], ring_radius [m], p0_gauge [Pa],
    p_ambient [Pa], v0 [m^3] (0 = geometric volume), gamma [1], model (a name registered in
    ``airspring_core.specimens.SPECIMENS``: 'membrane', 'membrane_exact', 'arc',
    'membrane_as_printed', 'table', 'linear' are shipped), stiffness [N/m] (linear), table (CSV
    path), include_shell (bool, the models registered with ``shell=True`` only).

    :returns: an object implementing :class:`Spring`
    """
    params = dict(params or {})
    unknown = sorted(set(params) - set(DEFAULTS))
    if unknown:
        raise ValueError(f'unknown spring parameter(s) {unknown}; expected {sorted(DEFAULTS)}')
    p = {**DEFAULTS, **{k: v for k, v in params.items() if v is not None}}
    model = SPECIMENS.get(p['model'])
    if model is None:
        raise ValueError(f'model must be one of the registered specimen models '
                         f'{", ".join(SPECIMENS)}, got {p["model"]!r}')
    p['include_shell'] = _as_bool('include_shell', p['include_shell'])
    if p['include_shell'] and not model.shell:
        raise ValueError(f'include_shell requires one of the models '
                         f'{", ".join(SHELL_MODEL_NAMES)}, got model {model.name!r}')
    return model.build(p)


def _gas(p: Mapping) -> dict:
    """The gas-law arguments of PneumaticSpring from the spring parameters."""
    v0 = _checks.non_negative('v0', p['v0'], 'm^3')
    return dict(p0_gauge=p['p0_gauge'], p_ambient=p['p_ambient'], v0=v0 or None,
                gamma=p['gamma'])


def _membrane(p: Mapping, variant: str) -> PneumaticSpring:
    """The builder of the toroidal variants and the arc: a module-level function (not a closure
    made at import), so that mutation testing reaches its body."""
    gas = _gas(p)
    if variant == 'arc':
        geometry = ArcBellows(p['meridian_radius'], p['ring_radius'])
    else:
        geometry = ToroidalBellows(p['meridian_radius'], p['ring_radius'], variant)
    shell = (ShellStiffness(p['meridian_radius'], p['ring_radius']) if p['include_shell']
             else None)
    return PneumaticSpring(geometry, shell=shell, **gas)


for _name, _variant in (('membrane', 'membrane'), ('membrane_exact', 'membrane_exact'),
                        ('arc', 'arc'), ('membrane_as_printed', 'as_printed')):
    register(_name, shell=True)(functools.partial(_membrane, variant=_variant))


@register('linear')
def _linear(p: Mapping) -> LinearSpring:
    return LinearSpring(p['stiffness'])


@register('table')
def _table(p: Mapping) -> PneumaticSpring:
    return PneumaticSpring(TabulatedBellows.from_csv(p['table']), **_gas(p))


G_STANDARD = 9.80665  # standard gravity [m/s^2]
RATE_HALF_SPAN = 0.0127  # the manufacturers' +-1/2 in about the design height [m]
RATE_EXPONENT = 1.38  # the manufacturers' polytropic exponent for a dynamic rate [1]


def dynamic_rate(spring, stroke=0.0, half_span=RATE_HALF_SPAN, exponent=RATE_EXPONENT,
                 gravity=G_STANDARD):
    """Dynamic spring rate and natural frequency the way the Firestone engineering manual
    computes them (EMDG198, "Dynamic spring rate formula"), in SI units.

    With the gauge pressure p_g at the design stroke (the spring's gas law), the internal volumes
    V1, Vc, Ve and the effective areas Ac, Ae (force / pressure at constant pressure) at the
    design stroke and half_span more (c, compressed) and less (e, extended) compressed::

        K = [(p_g + p_a) (Ac (V1/Vc)^n - Ae (V1/Ve)^n) - p_a (Ac - Ae)] / (2 half_span)

    i.e. the central difference of the force p_gauge(s) A(s) with the air compressed
    polytropically from the design stroke; the manual's 1 in span makes the division implicit.
    The natural frequency of the load F it carries at the design stroke is
    f = sqrt(K g / F) / (2 pi) [Hz] (the manual's 188 sqrt(K/L) cpm in lb and in).

    :param spring: a :class:`PneumaticSpring` (table or membrane geometry)
    :param stroke: design stroke [m], compression positive
    :param half_span: half the difference span [m] (the manuals' 1/2 in = 0.0127 m)
    :param exponent: polytropic exponent n [1] (the manuals' 1.38)
    :param gravity: g [m/s^2]
    :returns: dict of K [N/m], K_lb_per_in, f_hz, f_cpm, load [N], p_gauge [Pa], the areas
        [m^2] and volumes [m^3], and the tangent stiffness of the same spring with n
        (K_tangent, closed form p_g dA/ds + n p_abs A (-dV/ds)/V, the limit of K for a
        small half_span; A = -dV/ds for the membrane models, not for a measured table) [N/m]
    """
    if not isinstance(spring, PneumaticSpring):
        raise ValueError(f'the dynamic rate needs a gas spring (model membrane, '
                         f'membrane_exact, arc, membrane_as_printed or table), got '
                         f'{type(spring).__name__}')
    h = _checks.positive('half_span', half_span, 'm')
    n = _checks.polytropic_exponent('exponent', exponent)
    g = _checks.positive('gravity', gravity, 'm/s^2')
    s1 = _checks.finite('stroke', stroke, 'm')
    ends = (s1 + h, s1 - h)
    for s in ends:
        if not spring.min_stroke <= s <= spring.max_stroke:
            raise ValueError(f'stroke +- half_span must be within [{spring.min_stroke:.6g}, '
                             f'{spring.max_stroke:.6g}] m, got {s:.6g} m (stroke {s1:g} m, '
                             f'half_span {h:g} m)')
    geo, p_a = spring.geometry, spring.p_ambient
    v1, vc, ve = (float(spring.volume(s)) for s in (s1,) + ends)
    a1, ac, ae = (float(geo.area(s)) for s in (s1,) + ends)
    p_g = float(spring.pressure_gauge(s1))
    p_abs = p_g + p_a
    k = (p_abs * (ac * (v1 / vc) ** n - ae * (v1 / ve) ** n) - p_a * (ac - ae)) / (2.0 * h)
    load = p_g * a1
    if not k > 0.0 or not load > 0.0:
        raise ValueError(f'the dynamic rate needs a positive load and rate, got K = {k:.6g} N/m '
                         f'and load {load:.6g} N at p_gauge {p_g:.6g} Pa')
    k_tangent = p_g * float(geo.darea_ds(s1)) - n * p_abs * a1 * float(geo.dvolume_ds(s1)) / v1
    f_hz = math.sqrt(k * g / load) / (2.0 * math.pi)
    return {'K': k, 'K_lb_per_in': k * 0.0254 / 4.4482216152605, 'f_hz': f_hz,
            'f_cpm': 60.0 * f_hz, 'load': load, 'p_gauge': p_g, 'stroke': s1,
            'half_span': h, 'exponent': n, 'area': a1, 'area_compressed': ac,
            'area_extended': ae, 'volume': v1, 'volume_compressed': vc,
            'volume_extended': ve, 'K_tangent': k_tangent}
