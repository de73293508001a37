'''Pure simulations with a spring model (no ROS): one SDOF through the stepper, many SDOF systems
at once with the same kernels, and any registered scheme on an n-DOF structure (`run_scheme`).'''

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Optional
import warnings

import numpy as np

from airspring_core.schemes.newmark import (DT_MAX_FRACTION, AccuracyWarning, NewmarkStepper,
                                           _displacement, _equilibrium_acceleration,
                                           _predict_acceleration, _velocity)
from airspring_core.stiffness import StiffnessEstimator, check_source
from airspring_core.validation import finite, finite_array, positive, positive_array


@dataclass(frozen=True, eq=False)
class Series:
    '''Time series of one run; arrays of length steps + 1.

    :param t: time [s]
    :param u: stroke [m]
    :param v: stroke rate [m/s]
    :param a: acceleration [m/s^2]
    :param r: restoring force [N]
    :param k: tangent stiffness for the next step [N/m]
    '''

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    r: np.ndarray
    k: np.ndarray
    n_fallbacks: int = 0


# The most steps a simulation here keeps in memory (its series: 48 bytes a step and more).
MAX_STEPS = 100_000_000


def _n_steps(duration, dt) -> int:
    duration = positive('duration', duration, 's')
    n = int(round(duration / dt))
    if n < 1:
        raise ValueError(f'duration must be at least one step dt = {dt!r} s, got {duration!r} s')
    return _held(n, duration, dt)


def _held(n: int, duration: float, dt: float) -> int:
    """`n` steps, or a ValueError when a simulation cannot keep them in memory."""
    if n > MAX_STEPS:
        raise ValueError(f'duration {duration:g} s / dt {dt:g} s is {n:.3g} steps; a simulation '
                         f'keeps at most {MAX_STEPS:.0e} in memory: shorten duration or raise dt')
    return n


def _k_initial(k_initial, stiffness, u0):
    if k_initial is not None:
        return k_initial
    if stiffness is None:
        raise ValueError('k_initial [N/m] is required when no stiffness callable is given')
    return stiffness(u0)


def simulate(mass, damping, dt, duration, load: Callable, restoring: Callable,
             stiffness: Optional[Callable] = None, *, k_initial=None, u0=0.0, v0=0.0, t0=0.0,
             stiffness_source: str = 'model', k_min_increment: float = 1e-6,
             k_max_ratio: float = 10.0) -> Series:
    '''Integrate one SDOF system with a spring model for ``duration`` [s].

    :param mass: M [kg]
    :param damping: C [N s/m]
    :param dt: time step [s]
    :param duration: simulated time [s] (rounded to whole steps)
    :param load: callable t [s] -> F [N]
    :param restoring: callable u [m] -> R [N], e.g. ``spring.force``
    :param stiffness: callable u [m] -> K [N/m], e.g. ``spring.stiffness``
    :param k_initial: first tangent [N/m]; None = stiffness(u0)
    :param u0: initial stroke [m]
    :param v0: initial stroke rate [m/s]
    :param t0: initial time [s]
    :param stiffness_source: 'model' or 'measured' (Eq. 22 on the simulated forces)
    :returns: :class:`Series`
    '''
    stepper = NewmarkStepper(
        mass, damping, dt, load, _k_initial(k_initial, stiffness, u0), u0, v0,
        restoring(finite('u0', u0, 'm')), t0, stiffness_source=stiffness_source,
        stiffness=stiffness, k_min_increment=k_min_increment, k_max_ratio=k_max_ratio)
    n = _n_steps(duration, stepper.dt)
    out = np.empty((6, n + 1))
    s = stepper.state
    out[:, 0] = (s.t, s.u, s.v, s.a, s.r, s.k)
    for i in range(1, n + 1):
        s = stepper.step(restoring)
        out[:, i] = (s.t, s.u, s.v, s.a, s.r, s.k)
    return Series(*out, n_fallbacks=stepper.n_fallbacks)


@dataclass(frozen=True, eq=False)
class BatchSeries:
    '''Time series of N independent systems; t has shape (steps + 1,), the others
    (steps + 1, N), or None when not recorded. ``final`` holds the last state as arrays.
    '''

    t: np.ndarray
    u: Optional[np.ndarray]
    v: Optional[np.ndarray]
    a: Optional[np.ndarray]
    r: Optional[np.ndarray]
    k: Optional[np.ndarray]
    final: dict
    n_fallbacks: int = 0

    def system(self, i: int) -> Series:
        '''The recorded series of system ``i`` (all fields must have been recorded).'''
        cols = [getattr(self, name) for name in 'uvark']
        if any(c is None for c in cols):
            raise ValueError("system() needs record=('u', 'v', 'a', 'r', 'k')")
        return Series(self.t, *(c[:, i] for c in cols))


def simulate_batch(mass, damping, dt, duration, load: Callable, restoring: Callable,
                   stiffness: Optional[Callable] = None, *, k_initial=None, u0=0.0, v0=0.0,
                   t0=0.0, stiffness_source: str = 'model', k_min_increment: float = 1e-6,
                   k_max_ratio: float = 10.0,
                   record: Iterable[str] = ('u', 'v', 'a', 'r', 'k')) -> BatchSeries:
    '''Integrate N independent SDOF systems at once, vectorized over systems.

    Same arithmetic as :class:`NewmarkStepper` (same functions, same order), so each column
    equals the scalar run. mass, damping, k_initial, u0 and v0 broadcast to (N,); ``load(t)``
    returns a scalar or an (N,) array; ``restoring`` and ``stiffness`` take and return
    (N,) arrays. ``record`` names the fields kept per step (memory: 8 N bytes per field and
    step); the final state is always returned.
    '''
    dt = positive('dt', dt, 's')
    check_source(stiffness_source, stiffness)
    record = tuple(record)
    unknown = set(record) - set('uvark')
    if unknown:
        raise ValueError(f'record must name fields of u, v, a, r, k, got {sorted(unknown)}')
    u0 = finite_array('u0', u0, 'm')
    shapes = [np.shape(mass), np.shape(damping), u0.shape, np.shape(v0)]
    if k_initial is not None:
        shapes.append(np.shape(k_initial))
    shape = np.broadcast_shapes((1,), *shapes)
    m = positive_array('mass', mass, 'kg', shape)
    c = finite_array('damping', damping, 'N s/m', shape)
    if (c < 0.0).any():
        i = int(np.flatnonzero(c < 0.0)[0])
        raise ValueError(
            f'damping must be non-negative, got {float(c.flat[i])!r} N s/m (element {i})')
    u = np.broadcast_to(u0, shape).astype(float)
    k = positive_array('k_initial', _k_initial(k_initial, stiffness, u), 'N/m', shape)
    v = finite_array('v0', v0, 'm/s', shape)
    t = finite('t0', t0, 's')
    n = _n_steps(duration, dt)
    estimator = StiffnessEstimator(k_min_increment, k_max_ratio)

    def force(time):
        f = np.broadcast_to(np.asarray(load(time), dtype=float), shape)
        if not np.isfinite(f).all():
            raise ValueError(f'load returned non-finite force [N] at t = {time!r} s')
        return f

    def restore(x, time):
        r_x = np.asarray(restoring(x), dtype=float)
        if not np.isfinite(r_x).all():
            i = int(np.flatnonzero(~np.isfinite(r_x))[0])
            raise ValueError(f'restoring returned {float(r_x.flat[i])!r} N for system {i} at '
                             f't = {time!r} s')
        return r_x

    r = restore(u, t)
    a = (force(t) - c * v - r) / m
    times = np.empty(n + 1)
    rec = {name: np.empty((n + 1,) + shape) for name in record}
    # dt > dt_max  <=>  K dt^2 > (0.2 pi)^2 M: one multiply per step instead of a sqrt
    limit = (DT_MAX_FRACTION * 2.0 * np.pi) ** 2 * m
    warned = False
    for i in range(n + 1):
        times[i] = t
        current = {'u': u, 'v': v, 'a': a, 'r': r, 'k': k}
        for name, arr in rec.items():
            arr[i] = current[name]
        if not warned and (k * (dt * dt) > limit).any():
            warned = True
            warnings.warn(f'dt = {dt!r} s exceeds dt_max (Eq. 28) for some systems at '
                          f't = {t!r} s', AccuracyWarning, stacklevel=2)
        if i == n:
            break
        t1 = t + dt
        f1 = force(t1)
        a_pred = _predict_acceleration(m, c, dt, k, f1, r, v, a)
        u1 = _displacement(u, v, a, a_pred, dt)
        r1 = restore(u1, t1)
        a1 = _equilibrium_acceleration(m, c, dt, f1, r1, v, a)
        v1 = _velocity(v, a, a1, dt)
        if stiffness_source == 'measured':
            k = estimator.estimate(u, r, u1, r1, k)
        else:
            k = finite_array('stiffness(u)', stiffness(u1), 'N/m', shape)
        t, u, v, a, r = t1, u1, v1, a1, r1
    final = {'t': t, 'u': u, 'v': v, 'a': a, 'r': r, 'k': k}
    return BatchSeries(times, *(rec.get(name) for name in 'uvark'), final=final,
                       n_fallbacks=estimator.n_fallbacks)


# --- any scheme on an n-DOF structure ------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Run:
    """Time series of a simulation: t (N+1,) [s]; u, v, a (N+1, n) [m, m/s, m/s^2]; r the
    committed specimen forces, ``command`` the proposed and ``measured`` the reached strokes
    (N+1, k) [N, m, m]; ``force`` the measured forces (N+1, k) [N]; ``stability_ratio`` (N+1,)
    (nan for schemes without one). ``status`` is ``done`` or ``held``, with ``reason``."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    r: np.ndarray
    command: np.ndarray
    measured: np.ndarray
    force: np.ndarray
    stability_ratio: np.ndarray
    status: str
    reason: str = ''


def run_scheme(scheme, restoring: Callable, duration: float, hold_ratio: float = 0.95,
             reach: Optional[Callable] = None) -> Run:
    """Step ``scheme`` for ``duration`` [s], the specimens modelled by ``restoring``
    (strokes (k,) [m] -> forces (k,) [N]).

    Before each step, a scheme with a ``stability_ratio`` at or above ``hold_ratio`` holds the
    run (status ``held``): the bound is not crossed. ``reach`` (commanded strokes -> reached
    strokes) models a rig that does not reach the command; the force is measured there.
    """
    try:
        duration = float(duration)
    except (TypeError, ValueError):
        raise ValueError(f'duration must be a number [s], got {duration!r}') from None
    if not np.isfinite(duration) or duration <= 0.0:
        raise ValueError(f'duration must be positive and finite, got {duration!r} s')
    n_steps = int(round(duration / scheme.dt))
    if n_steps < 1 or abs(n_steps * scheme.dt - duration) > 1e-9 * max(duration, 1.0):
        raise ValueError(f'duration must be a whole number of steps of dt = {scheme.dt} s, '
                         f'got {duration} s')
    _held(n_steps, duration, scheme.dt)
    st = scheme.state
    rows = {'t': [st.t], 'u': [st.u], 'v': [st.v], 'a': [st.a], 'r': [st.r]}
    s0 = scheme.structure.strokes(st.u)
    command, measured, force = [s0], [s0], [st.r]
    ratio = [_ratio(scheme)]
    status, reason = 'done', ''
    for _ in range(n_steps):
        if ratio[-1] >= hold_ratio:
            status = 'held'
            reason = (f'step {st.n + 1}: stability ratio {ratio[-1]:.4g} >= hold_ratio '
                      f'{hold_ratio:g} with measured tangents {np.array2string(st.k)} N/m')
            break
        target = scheme.propose()
        reached = target if reach is None else np.asarray(reach(target), dtype=float)
        r = np.asarray(restoring(reached), dtype=float).reshape(-1)
        st = scheme.commit(r, None if reach is None else reached)
        for key in rows:
            rows[key].append(getattr(st, key))
        command.append(target)
        measured.append(reached)
        force.append(r)
        ratio.append(_ratio(scheme))
    return Run(t=np.array(rows['t']), u=np.array(rows['u']), v=np.array(rows['v']),
               a=np.array(rows['a']), r=np.array(rows['r']), command=np.array(command),
               measured=np.array(measured), force=np.array(force),
               stability_ratio=np.array(ratio), status=status, reason=reason)


def _ratio(scheme) -> float:
    ratio = getattr(scheme, 'stability_ratio', None)
    return float('nan') if ratio is None else float(ratio)
