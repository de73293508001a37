'''Newmark constant-average-acceleration integration, registered as scheme ``newmark`` (no ROS).

:class:`NewmarkScheme` integrates a :class:`~airspring_core.structure.Structure` of n DOFs;
:class:`NewmarkStepper` is its SDOF view in scalars (the paper's case, used by the loop), and
:func:`airspring_core.simulation.simulate_batch` runs many independent SDOF systems with the same
kernels.

For the SDOF:

Equation of motion (De Melo et al. 2018, Eq. 23), SI units, compression positive::

    M a + C v + R(u) = F(t)

``u`` is the spring compression stroke [m], ``R`` the restoring force of the spring [N]
(from a model or measured by the rig's load cell), ``F`` the external or equivalent force [N].

The step is written in incremental form with the tangent stiffness ``K`` of the step
(``R_{n+1} ~ R_n + K (u_{n+1} - u_n)``, Eq. 25) and beta = 1/4, gamma = 1/2::

    (M + dt/2 C + dt^2/4 K) a_{n+1} = F_{n+1} - R_n - (C + dt K) v_n - (dt/2 C + dt^2/4 K) a_n

This is the corrected Eq. 27 (derivation in docs/newmark-derivation.md). The step is split
for the pseudo-dynamic test: :meth:`NewmarkStepper.propose` returns the displacement command
``u_{n+1}``; the rig imposes it and measures ``R_{n+1}``; :meth:`NewmarkStepper.commit`
then recomputes ``a_{n+1}`` so that equilibrium holds with the measured force.
'''

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import math
import os
import sys
from typing import Callable, Mapping, Optional
import warnings

import numpy as np

from airspring_core.schemes import SchemeState, make_scheme, register
from airspring_core.stiffness import StiffnessEstimator, check_source
from airspring_core.structure import Structure
from airspring_core.structures import sdof
from airspring_core.validation import (all_finite, finite, finite_array, non_negative, positive,
                                      positive_array)

__all__ = [
    'AccuracyWarning',
    'NewmarkScheme',
    'NewmarkState',
    'NewmarkStepper',
    'dt_max',
]

#: Newmark parameters of the constant-average-acceleration (trapezoidal) rule.
BETA = 0.25
GAMMA = 0.5
#: Eq. 28: dt_max = DT_MAX_FRACTION * 2 pi sqrt(M / K).
DT_MAX_FRACTION = 0.1


#: The airspring_core package's directory: a warning points at the first caller outside it.
_CORE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) + os.sep


def _caller_stacklevel() -> int:
    '''`warnings.warn`'s stacklevel, for the function that calls this one, of the first frame
    outside airspring_core: the user's line that built or stepped the scheme, whichever path
    (a stepper, `make_scheme`, `commit` or `step`) led there.'''
    level, frame = 1, sys._getframe(1)
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_CORE_DIR):
        frame = frame.f_back
        level += 1
    return level


class AccuracyWarning(UserWarning):
    '''The time step exceeds the accuracy limit of Eq. 28 for the current tangent stiffness.

    Average acceleration is unconditionally stable, so the run continues, but the period
    elongation grows quickly above dt_max = T/10.
    '''


# --- the scheme (one implementation for scalars and arrays) -------------------------------

def dt_max(mass, stiffness):
    '''Accuracy limit of Eq. 28, one tenth of the natural period [s].

    :param mass: mass M [kg]
    :param stiffness: tangent stiffness K [N/m]; K <= 0 gives inf (no oscillation)
    :returns: dt_max = 0.1 * 2 pi sqrt(M / K) [s], float or ndarray
    '''
    if type(stiffness) is float and type(mass) is float:
        # one DOF (the scheme's every step): the array path's value without numpy's errstate
        # and where, bit for bit (test_newmark_scalar_path)
        return float(_tenth_period(mass, stiffness)) if stiffness > 0.0 else math.inf
    k = np.asarray(stiffness, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        out = np.where(k > 0.0, _tenth_period(mass, k), np.inf)
    return float(out) if out.ndim == 0 else out


def _tenth_period(mass, stiffness):
    '''Eq. 28's 0.1 * 2 pi sqrt(M / K) [s] (K > 0).'''
    return DT_MAX_FRACTION * 2.0 * np.pi * np.sqrt(mass / stiffness)


class _Elementwise:
    """Kernel algebra for scalars and arrays of independent SDOF systems (the batch path)."""

    @staticmethod
    def apply(matrix, x):
        return matrix * x

    @staticmethod
    def solve(matrix, b):
        return b / matrix


class _Scalar:
    """Kernel algebra for one DOF and one specimen in floats (the SDOF scheme's every step):
    _Matrix's results on 1 x 1 arrays bit for bit, without numpy's cost on tiny arrays. A
    product summed by numpy's @ starts from +0.0, hence the `0.0 +` (it turns a -0.0 into
    0.0, as @ does)."""

    @staticmethod
    def apply(matrix, x):
        return 0.0 + matrix * x

    @staticmethod
    def solve(matrix, b):
        return b / matrix


class _Matrix:
    """Kernel algebra for one system of n DOFs: (n, n) matrices times (n,) vectors.

    A 1 x 1 system is solved by a division, so SDOF results are those of the scalar path bit
    for bit.
    """

    @staticmethod
    def apply(matrix, x):
        return matrix @ x

    @staticmethod
    def solve(matrix, b):
        if matrix.shape == (1, 1):
            return b / matrix[0, 0]
        return np.linalg.solve(matrix, b)


def _predict_acceleration(mass, damping, dt, k, force, r, v, a, ops=_Elementwise):
    '''Corrected Eq. 27: a_{n+1} of the linearized step with tangent stiffness k (``r`` the
    restoring force at step n on the DOFs).'''
    h = 0.5 * dt
    q = 0.25 * dt * dt
    rhs = force - r - ops.apply(damping + dt * k, v) - ops.apply(h * damping + q * k, a)
    return ops.solve(_effective_mass(mass, damping, dt, k), rhs)


def _effective_mass(mass, damping, dt, stiffness):
    '''M + dt/2 C + dt^2/4 K of the trapezoidal rule (matrices, or floats on the scalar path).'''
    return mass + 0.5 * dt * damping + 0.25 * dt * dt * stiffness


def _positive_definite(matrix, margin: float = 0.0) -> bool:
    '''True when every eigenvalue of the symmetric part of ``matrix`` (n, n) exceeds
    ``margin``.'''
    return bool(np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min() > margin)


def _restoring(stiffness, coupling_t, u, r, ops=_Elementwise):
    '''Restoring forces on the DOFs, K u + L^T r [N] (``r`` the specimen forces).'''
    return ops.apply(stiffness, u) + ops.apply(coupling_t, r)


def _displacement(u, v, a, a_next, dt):
    '''Newmark displacement update, beta = 1/4 [m].'''
    return u + dt * v + (0.25 * dt * dt) * (a + a_next)


def _equilibrium_acceleration(mass, damping, dt, force, r_next, v, a, ops=_Elementwise):
    '''a_{n+1} from M a + C v_{n+1}(a) + R_{n+1} = F_{n+1}, v_{n+1} by the trapezoid rule.'''
    h = 0.5 * dt
    return ops.solve(mass + h * damping, force - r_next - ops.apply(damping, v + h * a))


def _velocity(v, a, a_next, dt):
    '''Newmark velocity update, gamma = 1/2 [m/s].'''
    return v + (0.5 * dt) * (a + a_next)


# --- state --------------------------------------------------------------------------------

@dataclass(frozen=True)
class NewmarkState:
    '''State of the integrator after step ``n`` (serializable, e.g. into a bag record).

    :param n: step index (0 = initial state)
    :param t: time [s]
    :param u: compression stroke [m]
    :param v: stroke rate [m/s]
    :param a: stroke acceleration [m/s^2]
    :param r: restoring force at ``u`` [N]
    :param k: tangent stiffness for the next step [N/m]
    '''

    n: int
    t: float
    u: float
    v: float
    a: float
    r: float
    k: float

    def to_dict(self) -> dict:
        '''Plain dict of builtin numbers (JSON/YAML friendly).'''
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping) -> 'NewmarkState':
        '''Build a validated state from a mapping with keys n, t, u, v, a, r, k.'''
        names = [f.name for f in fields(cls)]
        missing = [name for name in names if name not in data]
        if missing:
            raise ValueError(f'state record is missing {missing}')
        n = data['n']
        try:
            ok = not isinstance(n, (bool, np.bool_)) and float(n).is_integer() and n >= 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f'n must be a non-negative integer, got {n!r}')
        units = {'t': 's', 'u': 'm', 'v': 'm/s', 'a': 'm/s^2', 'r': 'N', 'k': 'N/m'}
        values = {name: finite(name, data[name], unit) for name, unit in units.items()}
        return cls(n=int(n), **values)


# --- the scheme: n DOFs, k specimens --------------------------------------------------------

def _mass_floor(mass, stiffness) -> Optional[float]:
    '''The smallest eigenvalue of M [kg] for :meth:`NewmarkScheme._surely_accurate`, when M
    and K are symmetric, M positive definite and n > 1; else None (the eigenvalues every
    step).'''
    if mass.shape[0] < 2 or not (np.array_equal(mass, mass.T)
                                 and np.array_equal(stiffness, stiffness.T)):
        return None
    floor = float(np.linalg.eigvalsh(mass).min())
    return floor if floor > 0.0 else None


def _text(x) -> str:
    x = np.asarray(x, dtype=float)
    return repr(float(x.flat[0])) if x.size == 1 else repr(x.tolist())


@register('newmark')
class NewmarkScheme:
    '''Average-acceleration Newmark with the specimens' tangent stiffness, for n DOFs.

    On a :class:`~airspring_core.structure.Structure` (``M a + C v + K u + L^T r(L u) = f``)
    the predictor solves the linearized step with the effective tangent
    ``K_t = K + L^T diag(k) L`` (corrected Eq. 27)::

        (M + dt/2 C + dt^2/4 K_t) a_{n+1} = f_{n+1} - (K u_n + L^T r_n) - (C + dt K_t) v_n
                                            - (dt/2 C + dt^2/4 K_t) a_n

    :meth:`propose` returns the specimen strokes ``L u_{n+1}``; :meth:`commit` takes the
    measured forces and recomputes ``a_{n+1}`` from equilibrium with them, so the unbalance of
    the linearized step goes into the acceleration. The kernels are those of the scalar and
    batch paths; SDOF (n = k = 1) gives their results bit for bit.

    One DOF and one specimen (the paper's SDOF, the loop's every step) run the same kernels
    on floats (``_Scalar``, ``scalar_path``), the 1 x 1 arrays' results bit for bit
    (test_newmark_scalar_path); the state is kept as arrays either way. The tangent and its
    Eq. 28 limit are computed once per tangent.

    :param structure: the virtual structure
    :param dt: time step [s], > 0
    :param k_initial: specimen tangents for the first step (k,) [N/m], > 0
    :param u0: initial DOF displacements (n,) [m]; None = 0
    :param v0: initial DOF velocities (n,) [m/s]; None = 0
    :param r0: specimen forces at u0 (k,) [N]; None = k_initial * L u0
    :param t0: initial time [s]
    :param stiffness_source: 'measured' (Eq. 22 per specimen) or 'model'
    :param stiffness: callable strokes (k,) [m] -> tangents (k,) [N/m], needed for 'model'
    :param k_min_increment: Eq. 22 guard, smallest stroke increment [m]
    :param k_max_ratio: Eq. 22 guard, largest factor between successive tangents [-]
    :param t_end: time at which status becomes 'finished' [s]; None = never
    '''

    scalar_path = True  # (False: numpy for one DOF too, the reference of the float path)

    def __init__(self, structure: Structure, dt, *, k_initial, u0=None, v0=None, r0=None,
                 t0=0.0, stiffness_source: str = 'measured', stiffness: Optional[Callable] = None,
                 k_min_increment: float = 1e-6, k_max_ratio: float = 10.0, t_end=None):
        self.structure = structure
        n, k = structure.n_dofs, structure.n_specimens
        self.dt = positive('dt', dt, 's')
        self.mass, self.damping = structure.mass, structure.damping
        self.stiffness_matrix, self.coupling = structure.stiffness, structure.coupling
        # the algebra's operands: M, C, K, L and L^T as floats on the scalar path
        self._one = self.scalar_path and n == 1 and k == 1
        self._ops = _Scalar if self._one else _Matrix
        matrices = (self.mass, self.damping, self.stiffness_matrix, self.coupling,
                    self.coupling.T)
        self._m, self._c, self._k, self._l, self._lt = (
            tuple(float(x[0, 0]) for x in matrices) if self._one else matrices)
        k0 = positive_array('k_initial', k_initial, 'N/m', (k,))
        u0 = finite_array('u0', 0.0 if u0 is None else u0, 'm', (n,))
        v0 = finite_array('v0', 0.0 if v0 is None else v0, 'm/s', (n,))
        r0 = k0 * structure.strokes(u0) if r0 is None else finite_array('r0', r0, 'N', (k,))
        t0 = finite('t0', t0, 's')
        self.stiffness_source = check_source(stiffness_source, stiffness)
        self.stiffness = stiffness
        self.estimator = StiffnessEstimator(k_min_increment, k_max_ratio)
        self.t_end = None if t_end is None else finite('t_end', t_end, 's')
        f0 = structure.force(t0)
        a0 = _Matrix.solve(self.mass, f0 - self.damping @ v0 - _restoring(
            self.stiffness_matrix, self.coupling.T, u0, r0, _Matrix))
        self.n_steps = 0
        self.n_accuracy_warnings = 0
        self._dt_exceeded = False
        self._mass_floor = _mass_floor(self.mass, self.stiffness_matrix)
        # M + dt/2 C + dt^2/4 K positive definite by a margin far beyond rounding: then so is
        # the effective mass of every tangent k >= 0 (_next_stiffness)
        static = _effective_mass(self.mass, self.damping, self.dt, self.stiffness_matrix)
        self._static_effective_positive = self._one or _positive_definite(
            static, 1e-9 * np.abs(static).max())
        self.state = SchemeState(0, t0, u0, v0, a0, r0, k0)
        self._check_accuracy(self._current()[4])

    @property
    def state(self) -> SchemeState:
        '''Current (committed) state.'''
        return self._state

    @state.setter
    def state(self, state: SchemeState) -> None:
        '''Resume from a recorded state (nothing pending).'''
        self._state = state
        self._proposal = None
        self._floats = None       # the state's values on the scalar path, from it when asked
        self._tangent_of = None   # (k, K_t): the last tangent
        self._limit_of = None     # (K_t, dt_max): its Eq. 28 limit

    @property
    def status(self) -> str:
        '''`'ready'` for propose, `'pending'` awaiting commit, `'finished'` past t_end.'''
        if self._proposal is not None:
            return 'pending'
        if self.t_end is not None and self._state.t >= self.t_end - 1e-9 * self.dt:
            return 'finished'
        return 'ready'

    @property
    def proposal(self) -> Optional[np.ndarray]:
        '''Pending specimen strokes (k,) [m], or None.'''
        return None if self._proposal is None else self._array(self._strokes(self._proposal[2]))

    def tangent(self, k) -> np.ndarray:
        '''Effective tangent stiffness K + L^T diag(k) L (n, n) [N/m].'''
        return self.stiffness_matrix + self.coupling.T @ (np.asarray(k)[:, None] * self.coupling)

    def dt_max(self) -> float:
        '''Eq. 28 accuracy limit for the current tangent: a tenth of the shortest period [s].'''
        return self._dt_max(self._current()[4])

    def propose(self) -> np.ndarray:
        '''Specimen strokes (k,) [m] of step n+1; pure and idempotent until commit.'''
        if self._proposal is None:
            if self.status == 'finished':
                raise RuntimeError(f'stepper finished at t = {self._state.t!r} s (t_end)')
            t1 = self._state.t + self.dt
            f1 = self._vector(self.structure.force(t1))
            u, v, a, r, k = self._current()
            a_pred = _predict_acceleration(self._m, self._c, self.dt, self._tangent(k), f1,
                                           self._restoring(u, r), v, a, self._ops)
            u1 = _displacement(u, v, a, a_pred, self.dt)
            if not (math.isfinite(u1) if self._one else all_finite(u1)):
                raise FloatingPointError(f'displacement command is {_text(u1)} m at t = {t1!r} s')
            self._proposal = (t1, f1, u1)
        return self.proposal

    def commit(self, forces, strokes=None) -> SchemeState:
        '''Complete step n+1 with the forces (k,) [N] measured at the commanded strokes.

        :param strokes: specimen strokes reached (k,) [m]; None = the command. With a square
            coupling they set the DOF displacements; otherwise only the tangent estimate.
        Nothing is changed if an argument is invalid.
        '''
        if self._proposal is None:
            raise RuntimeError('commit() called without a pending propose()')
        k = self.structure.n_specimens
        r1 = finite_array('r_measured', forces, 'N', (k,))
        s1 = None if strokes is None else finite_array('u_measured', strokes, 'm', (k,))
        return self._commit(r1, s1)

    # -- internals
    def _commit(self, r1, s1=None) -> SchemeState:
        '''commit() of checked forces and strokes ((k,) arrays, or floats on the scalar path):
        the one home of the corrector.'''
        if self._proposal is None:
            raise RuntimeError('commit() called without a pending propose()')
        r1 = self._vector(r1)
        t1, f1, u1 = self._proposal
        if s1 is not None:
            s1 = self._vector(s1)
            if self.coupling.shape[0] == self.coupling.shape[1]:
                u1 = self._ops.solve(self._l, s1)
        else:
            s1 = self._strokes(u1)
        u, v, a, r, k = self._current()
        a1 = _equilibrium_acceleration(self._m, self._c, self.dt, f1, self._restoring(u1, r1),
                                       v, a, self._ops)
        v1 = _velocity(v, a, a1, self.dt)
        k1 = self._next_stiffness(u, r, k, s1, r1)
        values = (u1, v1, a1, r1, k1)
        self._state = SchemeState(self._state.n + 1, t1, *map(self._array, values))
        self._floats = values if self._one else None
        self._proposal = None
        self.n_steps += 1
        self._check_accuracy(k1)
        return self._state

    def _current(self) -> tuple:
        '''The committed u, v, a, r, k: floats on the scalar path, else the state's arrays.'''
        if not self._one:
            s = self._state
            return s.u, s.v, s.a, s.r, s.k
        if self._floats is None:
            s = self._state
            self._floats = tuple(float(np.reshape(x, -1)[0]) for x in (s.u, s.v, s.a, s.r, s.k))
        return self._floats

    def _vector(self, x):
        '''A (1,) array (or a float) as a float on the scalar path; else an (n,) array.'''
        if not self._one:
            return x if type(x) is np.ndarray else np.array(x, dtype=float).reshape(-1)
        return x if type(x) is float else float(x[0])

    def _array(self, x) -> np.ndarray:
        '''An internal value as the state's (1,) or (n,) array.'''
        return np.array([x]) if self._one else x

    def _strokes(self, u):
        '''Specimen strokes L u [m] of internal DOF displacements.'''
        return self._ops.apply(self._l, u) if self._one else self.structure.strokes(u)

    def _restoring(self, u, r):
        return _restoring(self._k, self._lt, u, r, self._ops)

    def _tangent(self, k):
        '''K + L^T diag(k) L of internal tangents k: :meth:`tangent`, a float on the scalar
        path, computed once per tangent (the same array, or on the scalar path the same
        value, as the last one's gives the last result).'''
        last = self._tangent_of
        if last is not None and (last[0] is k or (self._one and last[0] == k)):
            return last[1]
        kt = self._k + self._ops.apply(self._lt, k * self._l) if self._one else self.tangent(k)
        self._tangent_of = (k, kt)
        return kt

    def _next_stiffness(self, u, r, k, s1, r1):
        if self.stiffness_source == 'measured':
            s0 = self._strokes(u)
            if self._one:
                return self.estimator.estimate(s0, r, s1, r1, k)
            return np.array([self.estimator.estimate(float(s0[j]), float(r[j]), float(s1[j]),
                                                     float(r1[j]), float(k[j]))
                             for j in range(s1.size)])
        size = self.structure.n_specimens
        k1 = self._vector(finite_array('stiffness(u)', self.stiffness(self._array(s1)), 'N/m',
                                       (size,)))
        effective = _effective_mass(self._m, self._c, self.dt, self._tangent(k1))
        if self._one:
            bad = effective <= 0.0
        elif effective.shape == (1, 1):
            bad = effective[0, 0] <= 0.0
        elif self._static_effective_positive and np.all(k1 >= 0.0):
            # M + dt/2 C + dt^2/4 K is positive definite and L^T diag(k1) L, k1 >= 0, is
            # positive semi-definite: so is their sum, without its eigenvalues.
            bad = False
        else:
            bad = not _positive_definite(effective)
        if bad:
            raise ValueError(
                f'stiffness(u) = {_text(k1)} N/m at u = {_text(s1)} m makes the effective mass '
                'M + dt/2 C + dt^2/4 K non-positive')
        return k1

    def _dt_max(self, k) -> float:
        kt = self._tangent(k)
        last = self._limit_of
        if last is not None and last[0] is kt:
            return last[1]
        if self._one:
            limit = dt_max(self._m, kt)
        elif kt.shape == (1, 1):
            limit = dt_max(float(self.mass[0, 0]), float(kt[0, 0]))
        else:
            omega2 = np.linalg.eigvals(np.linalg.solve(self.mass, kt)).real.max()
            limit = dt_max(1.0, omega2)
        self._limit_of = (kt, limit)
        return limit

    def _surely_accurate(self, k) -> bool:
        '''True when dt is below Eq. 28's limit for the tangent of k by a margin, without its
        eigenvalues: for symmetric M > 0 and K_t, omega_max^2 <= lambda_max(K_t) / lambda_min(M)
        <= ||K_t||_inf / lambda_min(M) (Rayleigh), and dt within half the limit of that bound
        (a factor 4 in omega^2, far beyond rounding) is within the limit itself.'''
        if self._mass_floor is None:
            return False
        bound = float(np.abs(self._tangent(k)).sum(axis=1).max()) / self._mass_floor
        return self.dt <= 0.5 * dt_max(1.0, bound)

    def _check_accuracy(self, k) -> None:
        if self._surely_accurate(k):
            self._dt_exceeded = False
            return
        limit = self._dt_max(k)
        if self.dt > limit:
            if not self._dt_exceeded:
                self.n_accuracy_warnings += 1
                kt = np.reshape(self._tangent(k), (self.structure.n_dofs,) * 2)
                what = (f'K = {float(kt[0, 0]):.6g} N/m, M = {float(self.mass[0, 0])!r} kg'
                        if kt.shape == (1, 1) else f'the {kt.shape[0]}-DOF tangent')
                warnings.warn(f'dt = {self.dt!r} s exceeds dt_max = {limit:.6g} s (Eq. 28) for '
                              f'{what}', AccuracyWarning, stacklevel=_caller_stacklevel())
            self._dt_exceeded = True
        else:
            self._dt_exceeded = False


# --- the SDOF stepper ------------------------------------------------------------------------

class NewmarkStepper:
    '''The SDOF view of a scheme (default :class:`NewmarkScheme`), in scalars.

    Typical pseudo-dynamic loop (the node never blocks)::

        u_cmd = stepper.propose()          # send to the rig
        ...                                # later, in the measurement callback:
        stepper.commit(r_measured, u_measured)

    and for a pure simulation ``stepper.step(spring.force)``. Both paths run the same
    arithmetic, so a noise-free pseudo-dynamic run equals the simulation bit for bit.

    On commit the stroke ``u_{n+1}`` is kept as imposed (or as measured, if ``u_measured`` is
    given), and the acceleration is recomputed from equilibrium with the measured force::

        (M + dt/2 C) a_{n+1} = F_{n+1} - R_meas - C (v_n + dt/2 a_n),  v_{n+1} by the trapezoid

    so the unbalance of the linearized step goes into the acceleration instead of being
    carried over. For a linear spring with the exact K, R_meas equals the linearized force and
    the step is plain Newmark.

    :param mass: mass M [kg], > 0
    :param damping: viscous damping C [N s/m], >= 0
    :param dt: time step [s], > 0
    :param load: callable t [s] -> external or equivalent force F [N]
    :param k_initial: tangent stiffness for the first step [N/m], > 0
    :param u0: initial stroke [m]
    :param v0: initial stroke rate [m/s]
    :param r0: restoring force at u0 [N]; None means k_initial * u0
    :param t0: initial time [s]
    :param stiffness_source: 'measured' (Eq. 22 from increments) or 'model'
    :param stiffness: callable u [m] -> tangent stiffness [N/m], needed for 'model'
    :param k_min_increment: Eq. 22 guard, smallest stroke increment [m]
    :param k_max_ratio: Eq. 22 guard, largest factor between successive tangents [-]
    :param t_end: time at which status becomes 'finished' [s]; None = never
    :param scheme: name of the scheme in :data:`~airspring_core.schemes.SCHEMES`; a scheme
        other than newmark takes k_initial, u0, v0, r0, ``min_increment`` = k_min_increment and
        ``scheme_options`` (e.g. alpha), starts at t0 = 0 and counts no accuracy warnings
    :param scheme_options: further keyword arguments of that scheme
    '''

    def __init__(self, mass, damping, dt, load: Callable, k_initial, u0=0.0, v0=0.0, r0=None,
                 t0=0.0, *, stiffness_source: str = 'measured',
                 stiffness: Optional[Callable] = None, k_min_increment: float = 1e-6,
                 k_max_ratio: float = 10.0, t_end=None, scheme: str = 'newmark',
                 scheme_options: Optional[Mapping] = None):
        self.mass = positive('mass', mass, 'kg')
        self.damping = non_negative('damping', damping, 'N s/m')
        self.dt = positive('dt', dt, 's')
        if not callable(load):
            raise ValueError(f'load must be callable t [s] -> force [N], got {load!r}')
        self.load = load
        k0 = positive('k_initial', k_initial, 'N/m')
        u0 = finite('u0', u0, 'm')
        v0 = finite('v0', v0, 'm/s')
        r0 = k0 * u0 if r0 is None else finite('r0', r0, 'N')
        t0 = finite('t0', t0, 's')
        self.stiffness_source = check_source(stiffness_source, stiffness)
        self.stiffness = stiffness
        self.t_end = None if t_end is None else finite('t_end', t_end, 's')
        model = None if stiffness is None else self._model_stiffness
        structure = sdof({'mass': self.mass, 'damping': self.damping}, self._force)
        if scheme == 'newmark':
            options = dict(t0=t0, stiffness_source=stiffness_source, stiffness=model,
                           k_min_increment=k_min_increment, k_max_ratio=k_max_ratio,
                           t_end=t_end)
        else:
            if t0 != 0.0:
                raise ValueError(f'scheme {scheme} starts at t0 = 0 s, got {t0!r} s')
            options = dict(min_increment=k_min_increment, **(scheme_options or {}))
        self.scheme = make_scheme(scheme, structure, self.dt, k_initial=[k0], u0=[u0], v0=[v0],
                                  r0=[r0], **options)
        self.estimator = getattr(self.scheme, 'estimator', None)
        self._pending = False

    @classmethod
    def from_state(cls, state, mass, damping, dt, load, **kwargs) -> 'NewmarkStepper':
        '''Resume from a :class:`NewmarkState` (or its dict) recorded by an earlier run.

        Keyword arguments are those of the constructor after ``k_initial``, except u0, v0,
        r0 and t0, which come from the state.
        '''
        if not isinstance(state, NewmarkState):
            state = NewmarkState.from_dict(state)
        stepper = cls(mass, damping, dt, load, state.k, state.u, state.v, state.r, state.t,
                      **kwargs)
        stepper.scheme.state = SchemeState(state.n, state.t, *(
            np.array([getattr(state, name)], dtype=float) for name in 'uvark'))
        return stepper

    # -- properties
    @property
    def state(self) -> NewmarkState:
        '''Current (committed) state.'''
        s = self.scheme.state
        return NewmarkState(s.n, s.t, float(s.u[0]), float(s.v[0]), float(s.a[0]),
                            float(s.r[0]), float(s.k[0]))

    @property
    def status(self) -> str:
        '''`'ready'` for propose, `'pending'` awaiting commit, `'finished'` past t_end.'''
        status = getattr(self.scheme, 'status', None)
        if status is not None:
            return status
        if self._pending:
            return 'pending'
        t_end = self.t_end
        return 'finished' if t_end is not None and \
            self.scheme.state.t >= t_end - 1e-9 * self.dt else 'ready'

    @property
    def n_steps(self) -> int:
        return self.scheme.state.n

    @property
    def n_accuracy_warnings(self) -> int:
        return getattr(self.scheme, 'n_accuracy_warnings', 0)

    @property
    def n_fallbacks(self) -> int:
        '''Number of rejected Eq. 22 estimates (previous tangent kept).'''
        return 0 if self.estimator is None else self.estimator.n_fallbacks

    @property
    def dt_max(self) -> float:
        '''Eq. 28 accuracy limit for the current tangent [s].'''
        if hasattr(self.scheme, 'dt_max'):
            return self.scheme.dt_max()
        return dt_max(self.mass, float(self.scheme.state.k[0]))

    @property
    def proposal(self) -> Optional[float]:
        '''Pending displacement command [m], or None.'''
        if not hasattr(self.scheme, 'proposal'):
            return float(self.scheme.propose()[0]) if self._pending else None
        p = self.scheme.proposal
        return None if p is None else float(p[0])

    @property
    def stability_ratio(self) -> float:
        '''The scheme's stability ratio for the proposed step (>= 1: it would cross its
        bound); nan for an unconditionally stable scheme.'''
        ratio = getattr(self.scheme, 'stability_ratio', None)
        return math.nan if ratio is None else float(ratio)

    def stability_reason(self) -> str:
        '''The bound, the tangent expected over the proposed step and the step, in words.'''
        s = self.scheme
        step = s.state.n + 1
        tangent = float(s.coming_tangent[0])
        if hasattr(s, 'tangent_limit'):
            bound = (f'tangent limit {float(s.tangent_limit[0]):.6g} N/m above k_initial '
                     f'{float(s.k_initial[0]):.6g} N/m')
        else:
            bound = f'omega dt = 2 (omega_max dt = {2.0 * self.stability_ratio:.4g})'
        return (f'step {step}: {s.name} stability ratio {self.stability_ratio:.4g}: measured '
                f'tangent {tangent:.6g} N/m against the {bound}, dt = {self.dt:g} s')

    # -- the split step
    def propose(self) -> float:
        '''Return the displacement command u_{n+1} [m]; pure and idempotent until commit.'''
        if self.status == 'finished':
            raise RuntimeError(f'stepper finished at t = {self.scheme.state.t!r} s (t_end)')
        u = float(self.scheme.propose()[0])
        self._pending = True
        return u

    def commit(self, r_measured, u_measured=None) -> NewmarkState:
        '''Complete step n+1 with the restoring force measured at the commanded stroke.

        Nothing is changed if an argument is invalid.

        :param r_measured: restoring force at step n+1 [N]
        :param u_measured: stroke actually reached [m]; None = the command
        :returns: the new state
        '''
        if self.status != 'pending':
            raise RuntimeError('commit() called without a pending propose()')
        r1 = finite('r_measured', r_measured, 'N')
        u1 = None if u_measured is None else finite('u_measured', u_measured, 'm')
        if isinstance(self.scheme, NewmarkScheme):
            self.scheme._commit(r1, u1)  # checked above: the scheme takes them as they are
        else:
            self.scheme.commit([r1], None if u1 is None else [u1])
        self._pending = False
        return self.state

    def step(self, restoring: Callable) -> NewmarkState:
        '''propose() + restoring(u) + commit(): one step of the pure simulation.

        :param restoring: callable u [m] -> restoring force R [N]
        '''
        u1 = self.propose()
        return self.commit(restoring(u1))

    # -- internals
    def _force(self, t: float) -> float:
        f = self.load(t)
        try:
            f = float(f)
        except (TypeError, ValueError):
            raise ValueError(f'load must return a force [N], got {f!r} at t = {t!r} s') from None
        if not math.isfinite(f):
            raise ValueError(f'load returned {f!r} N at t = {t!r} s')
        return f

    def _model_stiffness(self, strokes) -> list:
        return [finite('stiffness(u)', self.stiffness(float(strokes[0])), 'N/m')]
