"""A virtual structure with n degrees of freedom and k physical substructures (no ROS).

Equation of motion, SI units, compression positive::

    M a + C v + K u + L^T r(L u) = f(t)

* ``u`` (n,) the DOF displacements, ``M``, ``C``, ``K`` (n, n) the mass, damping and numerical
  (linear) stiffness matrices: tyres, anti-roll bars, everything that is not on a rig;
* ``L`` (k, n) the coupling: the stroke of specimen j is ``s_j = L[j] @ u`` (compression
  positive), and its restoring force ``r_j`` acts on the DOFs as ``L^T r``;
* ``f(t)`` (n,) the external and equivalent (road) forces.

The SDOF of the paper is n = k = 1, ``L = [[1]]``, ``K = [[0]]``.
"""
from dataclasses import dataclass, field
from typing import Callable, Tuple

import numpy as np

from airspring_core.validation import all_finite


@dataclass(frozen=True)
class Structure:
    """Matrices and load of a virtual structure; see the module docstring."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    coupling: np.ndarray
    load: Callable[[float], np.ndarray]
    dofs: Tuple[str, ...] = ()
    specimens: Tuple[str, ...] = ()
    name: str = field(default='structure')
    #: (t, f(t)) of the last force(t): a scheme's step and the energy balance of that step
    #: ask for the same t
    _last_force: tuple = field(default=(None, None), init=False, repr=False, compare=False)

    def __post_init__(self):
        n = np.shape(self.mass)[0]
        for label, matrix, shape in (('mass', self.mass, (n, n)),
                                     ('damping', self.damping, (n, n)),
                                     ('stiffness', self.stiffness, (n, n))):
            array = np.asarray(matrix, dtype=float)
            if array.shape != shape or not np.all(np.isfinite(array)):
                raise ValueError(f'{self.name}: {label} must be a finite {n}x{n} matrix, '
                                 f'got shape {array.shape}')
            object.__setattr__(self, label, array)
        coupling = np.asarray(self.coupling, dtype=float)
        if coupling.ndim != 2 or coupling.shape[1] != n:
            raise ValueError(f'{self.name}: coupling must be k x {n}, got {coupling.shape}')
        object.__setattr__(self, 'coupling', coupling)
        if not self.dofs:
            object.__setattr__(self, 'dofs', tuple(f'dof{i}' for i in range(n)))
        if not self.specimens:
            object.__setattr__(self, 'specimens',
                               tuple(f'specimen{j}' for j in range(coupling.shape[0])))
        if len(self.dofs) != n or len(self.specimens) != coupling.shape[0]:
            raise ValueError(f'{self.name}: {len(self.dofs)} DOF names for {n} DOFs, '
                             f'{len(self.specimens)} specimen names for {coupling.shape[0]}')

    @property
    def n_dofs(self) -> int:
        return self.mass.shape[0]

    @property
    def n_specimens(self) -> int:
        return self.coupling.shape[0]

    def strokes(self, u) -> np.ndarray:
        """Specimen strokes s = L u [m] of the DOF displacements u."""
        return self.coupling @ np.asarray(u, dtype=float)

    def omega_max(self, tangent) -> float:
        """Highest natural frequency [rad/s] of (M, K + L^T diag(tangent) L), the specimens at
        their tangents (k,) [N/m]: the largest eigenvalue of the symmetric pencil, by NumPy
        (M = C C^T, the eigenvalues of C^-1 K C^-T; no scipy import in a node)."""
        stiffness = self.stiffness + self.coupling.T @ np.diag(np.asarray(tangent, float)) \
            @ self.coupling
        c_inv = np.linalg.inv(np.linalg.cholesky(self.mass))
        a = c_inv @ stiffness @ c_inv.T
        return float(np.sqrt(max(np.linalg.eigvalsh(0.5 * (a + a.T))[-1], 0.0)))

    def force(self, t: float) -> np.ndarray:
        """External and equivalent forces f(t) (n,) [N]. The load is a function of t: the
        forces of the last t asked for are kept and given again for the same t (callers do
        not change them)."""
        last_t, last_f = self._last_force
        if t == last_t:
            return last_f
        f = self.load(t)
        if type(f) is not np.ndarray or f.dtype != np.float64 or f.shape != (self.n_dofs,):
            f = np.asarray(f, dtype=float).reshape(self.n_dofs)
        if not all_finite(f):
            raise ValueError(f'{self.name}: load returned {f!r} N at t = {t!r} s')
        object.__setattr__(self, '_last_force', (t, f))
        return f
