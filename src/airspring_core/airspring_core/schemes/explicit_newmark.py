"""Explicit Newmark (beta = 0, gamma = 1/2: the central difference method).

    u_{n+1} = u_n + dt v_n + dt^2 / 2 a_n              (the command: explicit)
    (M + dt/2 C) a_{n+1} = f_{n+1} - K u_{n+1} - L^T r_{n+1} - C (v_n + dt/2 a_n)
    v_{n+1} = v_n + dt/2 (a_n + a_{n+1})

Stable while omega_max dt < 2, omega_max the highest natural frequency of (M, K + L^T K_T L)
(viscous damping does not lower the bound for gamma = 1/2). It refuses to start when the
initial stiffness already crosses it, and :attr:`ExplicitNewmark.stability_ratio`
(omega_max dt / 2 with the tangents measured and expected over the proposed step) lets the
loop hold the test before it does.
"""
from typing import Optional

import numpy as np

from airspring_core.schemes import SchemeState, register
from airspring_core.schemes.alpha_os import (_vector, check_dt, forces, initial_acceleration,
                                             predicted_tangent, secant_tangent)
from airspring_core.structure import Structure


@register('explicit_newmark')
class ExplicitNewmark:
    """Central-difference stepper (see the module docstring).

    :param structure: the virtual structure; its mass matrix must be positive definite
    :param dt: time step [s]
    :param k_initial: initial stiffness of each specimen (k,) [N/m], for the stability bound
    :param u0, v0: initial DOF displacements [m] and velocities [m/s] (n,)
    :param r0: specimen forces at the initial strokes (k,) [N]
    :param min_increment: smallest stroke increment a tangent is measured from [m]
    """

    name = 'explicit_newmark'
    beta, gamma = 0.0, 0.5  # the Newmark parameters of the central difference

    def __init__(self, structure: Structure, dt: float, k_initial, u0=None, v0=None, r0=None,
                 min_increment: float = 1e-6):
        self.structure = structure
        self.dt = check_dt(dt)
        n, k = structure.n_dofs, structure.n_specimens
        self.k_initial = _vector('k_initial', k_initial, k, 'N/m')
        if np.any(self.k_initial < 0.0):
            raise ValueError(f'k_initial must be non-negative, got {self.k_initial} N/m')
        if np.linalg.eigvalsh(structure.mass)[0] <= 0.0:
            raise ValueError(f'{structure.name}: explicit_newmark needs a positive definite '
                             f'mass matrix (no massless DOFs)')
        self.min_increment = float(min_increment)
        omega = self.omega_max(self.k_initial)
        if omega * self.dt >= 2.0:
            raise ValueError(
                f'explicit_newmark is unstable for this structure: omega_max = {omega:.6g} '
                f'rad/s, dt = {self.dt:.6g} s, omega_max dt = {omega * self.dt:.4g} >= 2; '
                f'use dt < {2.0 / omega:.6g} s')
        u = _vector('u0', u0, n, 'm')
        v = _vector('v0', v0, n, 'm/s')
        r = _vector('r0', r0, k, 'N')
        s = structure
        self._lhs_inverse = np.linalg.inv(s.mass + 0.5 * self.dt * s.damping)
        self._omega_initial = omega
        self._state = SchemeState(0, 0.0, u, v, initial_acceleration(s, u, v, r), r,
                                  self.k_initial.copy())
        self._strokes = s.strokes(u)
        self._points = [(self._strokes, r.copy())]     # the last three measurements
        self._proposal: Optional[np.ndarray] = None

    @property
    def state(self) -> SchemeState:
        """The committed state; ``r`` holds the measured forces."""
        return self._state

    def omega_max(self, tangent) -> float:
        """Highest natural frequency [rad/s] of (M, K + L^T diag(tangent) L)."""
        return self.structure.omega_max(tangent)

    @property
    def coming_tangent(self) -> np.ndarray:
        """The larger of the measured tangent and the one expected over the proposed step
        (k,) [N/m] (a parabola through the last three measurements)."""
        guess = predicted_tangent(self._points, self.propose(), self._state.k,
                                  self.min_increment)
        return np.maximum(self._state.k, guess)

    @property
    def stability_ratio(self) -> float:
        """omega_max dt / 2 with the :attr:`coming_tangent`; >= 1: the step would cross it."""
        tangent = self.coming_tangent
        if np.all(tangent <= self.k_initial + 1e-9 * np.maximum(self.k_initial, 1.0)):
            return 0.5 * self.dt * self._omega_initial
        return 0.5 * self.dt * self.omega_max(np.maximum(tangent, self.k_initial))

    def _displacement(self):
        st, dt = self._state, self.dt
        return st.u + dt * st.v + 0.5 * dt ** 2 * st.a

    def propose(self) -> np.ndarray:
        """Strokes (k,) [m] of step n+1."""
        if self._proposal is None:
            self._proposal = self.structure.strokes(self._displacement())
        return self._proposal.copy()

    def commit(self, forces_measured, strokes: Optional[np.ndarray] = None) -> SchemeState:
        """Complete step n+1 with the forces measured there (k,) [N] (and strokes reached)."""
        s, st, dt = self.structure, self._state, self.dt
        k = s.n_specimens
        r1 = forces('forces', forces_measured, k)
        s1 = self.propose()
        reached = s1 if strokes is None else forces('strokes', strokes, k, 'm')
        u1 = self._displacement()
        t1 = (st.n + 1) * dt
        rhs = (s.force(t1) - s.stiffness @ u1 - s.coupling.T @ r1
               - s.damping @ (st.v + 0.5 * dt * st.a))
        a1 = self._lhs_inverse @ rhs
        v1 = st.v + 0.5 * dt * (st.a + a1)
        tangent = secant_tangent(self._strokes, st.r, reached, r1, st.k, self.min_increment)
        self._strokes = reached
        self._points = (self._points + [(reached, r1)])[-3:]
        self._state = SchemeState(st.n + 1, t1, u1, v1, a1, r1, tangent)
        self._proposal = None
        return self._state
