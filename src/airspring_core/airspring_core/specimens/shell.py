"""Structural (shell) stiffness of the toroidal bellows wall, in parallel with the air.

Strain energy of the semi-torus under the inextensible ovalization mode of
``bellows_model`` (De Melo et al. 2018, Eq. 14-17, corrected, see docs/bellows-derivation.md):

* normal displacement ``w = -a cos(2 theta)``, meridian displacement ``v = (a/2) sin(2 theta)``
  (so that ``eps_theta = (w + dv/dtheta) / r = 0``),
* hoop strain ``eps_s = (w sin(theta) + v cos(theta)) / (R + r sin(theta))`` [1],
* meridian curvature change ``k_theta = (d2w/dtheta2 - dv/dtheta) / r**2`` [1/m]
  (the paper's extra term ``(dw/dtheta - v)**2 / (2 r**2)`` is dimensionless, i.e. a membrane
  strain, not a curvature; it is dropped, see the derivation document),
* ``U = 1/2 int_0^2pi int_0^pi (A eps_s**2 + D k_theta**2) r (R + r sin(theta)) dtheta dphi``.

Both strains are linear in ``a``, so ``U = (C_m + C_b) a**2 / 2`` and, in the actuator stroke
``s = 2 a``, ``U = (C_m + C_b) s**2 / 8``, ``R_shell = dU/ds`` and ``K_shell = (C_m + C_b) / 4``.
The coefficients are integrated numerically over theta once, at construction.
"""

from dataclasses import dataclass
import math

import numpy as np

from airspring_core import validation as _checks


@dataclass(frozen=True)
class Layer:
    """One isotropic layer of the bellows wall.

    :param thickness: layer thickness [m]
    :param youngs_modulus: Young's modulus E [Pa]
    :param poisson_ratio: Poisson's ratio nu [1]
    """

    thickness: float
    youngs_modulus: float
    poisson_ratio: float


# The paper's ABAQUS wall (Sec. 3.3.3): rubber 0.40 mm / steel 0.20 mm / rubber 0.40 mm.
PAPER_WALL = (
    Layer(0.40e-3, 0.1e9, 0.48),
    Layer(0.20e-3, 200e9, 0.30),
    Layer(0.40e-3, 0.1e9, 0.48),
)


def laminate_stiffness(layers):
    """Membrane and bending stiffness of a layered wall about its mid-plane.

    Each layer is plane-stress isotropic, ``Q = E / (1 - nu**2)``; layers are stacked from the
    inner to the outer face, and ``A = sum Q h``, ``D = sum Q (z_top**3 - z_bot**3) / 3``.
    The membrane-bending coupling ``B`` is zero for a symmetric stack and is ignored otherwise.

    :param layers: iterable of (thickness [m], E [Pa], nu [1]) tuples or :class:`Layer`
    :returns: (A [N/m], D [N m])
    """
    layers = [Layer(*layer) if not isinstance(layer, Layer) else layer for layer in layers]
    if not layers:
        raise ValueError('layers must contain at least one layer, got 0 layers')
    for i, layer in enumerate(layers):
        _checks.positive(f'layers[{i}].thickness', layer.thickness, 'm')
        _checks.positive(f'layers[{i}].youngs_modulus', layer.youngs_modulus, 'Pa')
        nu = _checks.finite(f'layers[{i}].poisson_ratio', layer.poisson_ratio, '1')
        if not -1.0 < nu < 0.5:
            raise ValueError(f'layers[{i}].poisson_ratio must be in (-1, 0.5), got {nu}')
    total = sum(layer.thickness for layer in layers)
    z_bot = -0.5 * total
    a_mem = 0.0
    d_bend = 0.0
    for layer in layers:
        q = layer.youngs_modulus / (1.0 - layer.poisson_ratio ** 2)
        z_top = z_bot + layer.thickness
        a_mem += q * layer.thickness
        d_bend += q * (z_top ** 3 - z_bot ** 3) / 3.0
        z_bot = z_top
    return a_mem, d_bend


def mode_strains(theta, meridian_radius, ring_radius):
    """Strains per unit ovalization amplitude ``a`` of the inextensible mode.

    :param theta: meridian angle [rad], 0 at the upper flange, pi at the lower one
    :param meridian_radius: meridian radius r [m]
    :param ring_radius: ring radius R [m]
    :returns: (eps_s / a [1/m], k_theta / a [1/m**2], eps_theta / a [1/m])
    """
    r = meridian_radius
    w = -np.cos(2.0 * theta)
    d2w = 4.0 * np.cos(2.0 * theta)
    v = 0.5 * np.sin(2.0 * theta)
    dv = np.cos(2.0 * theta)
    eps_s = (w * np.sin(theta) + v * np.cos(theta)) / (ring_radius + r * np.sin(theta))
    k_theta = (d2w - dv) / r ** 2
    eps_theta = (w + dv) / r
    return eps_s, k_theta, eps_theta


class ShellStiffness:
    """Elastic wall of the semi-torus as a spring in parallel with the air.

    :param meridian_radius: meridian radius r [m]
    :param ring_radius: ring radius R [m]
    :param layers: wall layers as (thickness [m], E [Pa], nu [1]); default the paper's wall
    """

    def __init__(self, meridian_radius, ring_radius, layers=PAPER_WALL):
        r = _checks.positive('meridian_radius', meridian_radius, 'm')
        big_r = _checks.positive('ring_radius', ring_radius, 'm')
        self.membrane_rigidity, self.bending_rigidity = laminate_stiffness(layers)

        def metric(theta):
            return 2.0 * math.pi * r * (big_r + r * math.sin(theta))

        def membrane(theta):
            return mode_strains(theta, r, big_r)[0] ** 2 * metric(theta)

        def bending(theta):
            return mode_strains(theta, r, big_r)[1] ** 2 * metric(theta)

        opts = dict(epsabs=0.0, epsrel=1e-12, limit=200)
        # U = (c_m + c_b) a^2 / 2 ; in stroke s = 2 a: K = (c_m + c_b) / 4.
        from scipy.integrate import quad  # here: scipy costs a node ~1 s to import
        c_m = self.membrane_rigidity * quad(membrane, 0.0, math.pi, **opts)[0]
        c_b = self.bending_rigidity * quad(bending, 0.0, math.pi, **opts)[0]
        self.membrane_stiffness = 0.25 * c_m  # [N/m]
        self.bending_stiffness = 0.25 * c_b  # [N/m]

    @property
    def stiffness_constant(self):
        """Total shell tangent stiffness d2U/ds2 [N/m] (constant for this linear mode)."""
        return self.membrane_stiffness + self.bending_stiffness

    def energy(self, stroke):
        """Strain energy U_shell [J] at a compression stroke [m] (array or float)."""
        s = np.asarray(stroke, dtype=float)
        return 0.5 * self.stiffness_constant * s * s

    def force(self, stroke):
        """Shell reaction R_shell = dU/ds [N], compression positive.

        :param stroke: compression stroke [m]
        """
        return self.stiffness_constant * np.asarray(stroke, dtype=float)

    def force_parts(self, stroke):
        """Membrane and bending parts of R_shell [N] at a compression stroke [m]."""
        s = np.asarray(stroke, dtype=float)
        return self.membrane_stiffness * s, self.bending_stiffness * s

    def stiffness(self, stroke):
        """Shell tangent stiffness K_shell = d2U/ds2 [N/m] at a compression stroke [m]."""
        s = np.asarray(stroke, dtype=float)
        return np.full_like(s, self.stiffness_constant)
