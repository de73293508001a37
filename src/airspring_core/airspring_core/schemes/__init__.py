"""Integration schemes for pseudo-dynamic tests behind one contract, and their registry.

In the spirit of scipy's ``OdeSolver`` and ``METHODS``: every scheme is a class with the split
step a pseudo-dynamic test needs (``propose`` the specimen strokes of step n+1, ``commit`` the
forces measured there), registered by name in :data:`SCHEMES`; ``make_scheme(name, ...)`` builds
one. The stepper state is a vector of n DOFs from the start (SDOF is n = 1). Adding a scheme is
one module with a ``@register('name')`` class plus its import below, plus its test.
"""
from dataclasses import dataclass
from typing import ClassVar, Dict, Optional, Protocol, runtime_checkable

import numpy as np

from airspring_core.structure import Structure


@dataclass(frozen=True)
class SchemeState:
    """Committed state at step n: time [s], DOF displacements, velocities, accelerations (n,),
    specimen restoring forces [N] and tangent stiffnesses [N/m] (k,)."""

    n: int
    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    r: np.ndarray
    k: np.ndarray


@runtime_checkable
class Scheme(Protocol):
    """The contract of an integration scheme (see the module docstring)."""

    name: ClassVar[str]
    structure: Structure
    dt: float

    @property
    def state(self) -> SchemeState:
        """The committed state."""

    def propose(self) -> np.ndarray:
        """Specimen strokes (k,) [m] of step n+1; pure and idempotent until commit."""

    def commit(self, forces, strokes: Optional[np.ndarray] = None) -> SchemeState:
        """Complete step n+1 with the measured forces (k,) [N] (and strokes reached, (k,) [m])."""


SCHEMES: Dict[str, type] = {}


def algorithmic_energy(scheme, dt: float) -> float:
    """c = (beta - 1/4) dt^2 [s^2] of a Newmark scheme with gamma = 1/2 (a class or an instance
    with attributes ``beta`` and ``gamma``): the factor of the stored energy c a' M a / 2 that
    its displacement update adds to the kinetic energy, so that the energy balance
    (:class:`airspring_core.comfort.EnergyBalance`) closes exactly (docs/newmark-derivation.md,
    "Energy balance"). 0 for the average-acceleration rule and for a scheme that declares no
    beta, or whose gamma is not 1/2 (alpha-OS with alpha < 0: its numerical damping is what its
    balance shows)."""
    beta, gamma = getattr(scheme, 'beta', None), getattr(scheme, 'gamma', None)
    if beta is None or gamma != 0.5:
        return 0.0
    return (float(beta) - 0.25) * float(dt) ** 2


def register(name: str):
    """Class decorator: add a scheme to :data:`SCHEMES` under ``name``."""
    def decorate(cls):
        if name in SCHEMES and SCHEMES[name] is not cls:
            raise ValueError(f'scheme {name!r} is already registered')
        cls.name = name
        SCHEMES[name] = cls
        return cls
    return decorate


def make_scheme(name: str, structure: Structure, dt: float, **options):
    """Build the scheme registered as ``name``; unknown names list the known ones."""
    try:
        cls = SCHEMES[name]
    except KeyError:
        raise ValueError(f'scheme must be one of {sorted(SCHEMES)}, got {name!r}') from None
    return cls(structure, dt, **options)


# The registered schemes (each module registers itself on import; this order is the order of
# the `scheme` parameter's choices).
from airspring_core.schemes import newmark, alpha_os, explicit_newmark  # noqa: E402,F401,I001
