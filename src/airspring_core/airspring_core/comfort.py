"""What a suspension engineer reads from a vehicle test, and how good the test was (no ROS).

* Body acceleration RMS, unweighted and ISO 2631-1 Wk-weighted. Wk is the standard's filter
  (ISO 2631-1:1997 / ISO 8041 parameters: band limiting f1 = 0.4 Hz, f2 = 100 Hz,
  Q1 = Q2 = 1/sqrt(2); acceleration-velocity transition f3 = f4 = 12.5 Hz, Q4 = 0.63; upward
  step f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91), applied with its exact transfer
  function in the frequency domain.
* Per corner: suspension travel (stroke) RMS and peak [m], dynamic tyre load RMS [N], and the
  share of time a wheel leaves the ground (static plus dynamic tyre load <= 0).
* Energy balance error: input work against kinetic energy + dissipated energy + restoring work
  (of the numerical springs and of the specimens), each step, normalised by the largest input
  work so far; trapezoidal increments, so the average-acceleration rule balances exactly
  (:class:`EnergyBalance`, stepped after the fact here and online by the lockstep loop).
* Displacement tracking error per specimen: commanded against measured stroke, as NRMS (RMS
  over the commanded range) and peak [m].
"""
import math
from typing import Dict, Optional, Sequence

import numpy as np

WK = {'f1': 0.4, 'q1': 1.0 / math.sqrt(2.0), 'f2': 100.0, 'q2': 1.0 / math.sqrt(2.0),
      'f3': 12.5, 'f4': 12.5, 'q4': 0.63, 'f5': 2.37, 'q5': 0.91, 'f6': 3.35, 'q6': 0.91}
METRIC_KEYS = ('body_acceleration_rms', 'body_acceleration_wk_rms', 'suspension_travel_rms',
               'suspension_travel_peak', 'tyre_load_rms', 'wheel_lift_fraction')


def wk_response(f) -> np.ndarray:
    """ISO 2631-1 Wk transfer function H(j 2 pi f) at frequencies f [Hz] (complex, 1)."""
    p = 2j * math.pi * np.asarray(f, dtype=float)
    w = {k: 2.0 * math.pi * v for k, v in WK.items() if k.startswith('f')}
    high = p ** 2 / (p ** 2 + p * w['f1'] / WK['q1'] + w['f1'] ** 2)
    low = w['f2'] ** 2 / (p ** 2 + p * w['f2'] / WK['q2'] + w['f2'] ** 2)
    transition = ((1.0 + p / w['f3'])
                  / (1.0 + p / (WK['q4'] * w['f4']) + (p / w['f4']) ** 2))
    step = ((p ** 2 + p * w['f5'] / WK['q5'] + w['f5'] ** 2)
            / (p ** 2 + p * w['f6'] / WK['q6'] + w['f6'] ** 2))
    return high * low * transition * step


def wk_weighted(acceleration, dt: float) -> np.ndarray:
    """The Wk-weighted acceleration [m/s^2] of a uniformly sampled record (period dt [s]):
    its spectrum times the exact transfer function (the record taken as one period)."""
    a = np.asarray(acceleration, dtype=float)
    spectrum = np.fft.rfft(a)
    f = np.fft.rfftfreq(len(a), dt)
    return np.fft.irfft(spectrum * wk_response(f), len(a))


def acceleration_psd(acceleration, dt: float, segment: float = 2.0):
    """One-sided power spectral density of an acceleration record: (frequency [Hz], PSD
    [(m/s^2)^2/Hz]). Welch's method with half-overlapping Hann windows of ``segment`` [s] (a
    random road's stationary response), or, for a record shorter than one segment (a bump's
    transient), its plain periodogram, whose sum over frequency is exactly the record's
    variance whatever the signal. Either way the integral over frequency is the variance."""
    from scipy.signal import welch

    x = np.asarray(acceleration, dtype=float)
    if x.ndim != 1 or x.size < 8 or not dt > 0.0:
        raise ValueError(f'acceleration must be 1-D with at least 8 samples and dt > 0 s, got '
                         f'shape {x.shape} and dt = {dt} s')
    nperseg = int(max(8, round(segment / dt)))
    if x.size <= nperseg:
        return welch(x, fs=1.0 / dt, window='boxcar', nperseg=x.size)
    return welch(x, fs=1.0 / dt, nperseg=nperseg)


def _rms(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


def vehicle_metrics(vehicle, run, start: float = 0.0) -> Dict[str, object]:
    """The suspension engineer's figures of a run (keys :data:`METRIC_KEYS`) over t >= start:
    body figures are numbers, per-corner figures mappings from corner name to value."""
    keep = run.t >= start
    if np.count_nonzero(keep) < 2:
        raise ValueError(f'start must leave at least 2 samples, got {start} s')
    t, u, v, a = run.t[keep], run.u[keep], run.v[keep], run.a[keep]
    dt = float(t[1] - t[0])
    body = a[:, vehicle.body]
    travel = u @ vehicle.structure.coupling.T
    tyre = vehicle.tyre_load(t, u, v)
    lifted = vehicle.static_tyre_load + tyre <= 0.0
    corners = list(vehicle.corners)

    def per_corner(values):
        return {c: float(values[vehicle.corners[c]]) for c in corners}
    return {
        'body_acceleration_rms': float(_rms(body)),
        'body_acceleration_wk_rms': float(_rms(wk_weighted(body, dt))),
        'suspension_travel_rms': per_corner(_rms(travel)),
        'suspension_travel_peak': per_corner(np.max(np.abs(travel), axis=0)),
        'tyre_load_rms': per_corner(_rms(tyre)),
        'wheel_lift_fraction': per_corner(np.mean(lifted, axis=0)),
    }


class EnergyBalance:
    """The energy balance error of a run, one committed step at a time (the one home of the
    formula: :func:`energy_balance` and the lockstep loop both step it).

    error = (W_in - T - D - E_K - W_r) / max |W_in| so far [1], with W_in = sum of
    (f_n + f_n+1)/2 . du, T = v' M v / 2 + c a' M a / 2 (from its initial value), D = sum of
    du' C (v_n + v_n+1)/2, E_K = u' K u / 2 (numerical springs, from its initial value),
    W_r = sum of (r_n + r_n+1)/2 . ds with the committed specimen forces and strokes
    s = L u. ``static`` (k,) [N], the static specimen loads, is taken from both f (as
    L^T static) and r, so the weights do not count as input. Trapezoidal increments: the
    average-acceleration rule balances exactly. 0 while no work has been put in.

    ``algorithmic`` c = (beta - 1/4) dt^2 [s^2] is the Newmark scheme's own stored energy
    (gamma = 1/2; :func:`airspring_core.schemes.algorithmic_energy`): its update
    du = dt (v_n + v_n+1)/2 + (beta - 1/4) dt^2 (a_n+1 - a_n) makes T + c a' M a / 2 the
    kinetic term that balances exactly with any restoring forces (docs/newmark-derivation.md,
    "Energy balance"); c = 0 for the average-acceleration rule, -dt^2/4 for the central
    difference (explicit_newmark), whose plain T is off by O(omega dt)^2 from step 1 on. With
    c != 0 the accelerations a (n,) [m/s^2] are passed too.

    :param structure: the virtual structure (M, C, K, L, f(t))
    :param t0, u0, v0, r0: the initial time [s], DOF displacements and velocities (n,) [m, m/s]
        and specimen forces (k,) [N]
    :param a0: the initial DOF accelerations (n,) [m/s^2] (needed when ``algorithmic`` != 0)
    """

    scalar_path = True  # (False: numpy for one DOF too, the reference of the scalar path)

    def __init__(self, structure, t0, u0, v0, r0, static: Optional[Sequence[float]] = None,
                 a0=None, algorithmic: float = 0.0):
        self.structure = structure
        self._c = float(algorithmic)
        if self._c != 0.0 and a0 is None:
            raise ValueError('EnergyBalance: algorithmic = '
                             f'{self._c:g} s^2 needs the accelerations a0 [m/s^2]')
        self._static = None if static is None else np.asarray(static, dtype=float)
        # One DOF and one specimen (the SDOF of the lockstep loop, every step): the same
        # arithmetic on floats, bit for bit (test_energy_scalar_path), without numpy's cost
        # on 1 x 1 arrays.
        self._one = None
        if self.scalar_path and structure.n_dofs == 1 and structure.n_specimens == 1:
            self._one = tuple(float(np.asarray(x)[0, 0]) for x in (
                structure.mass, structure.damping, structure.stiffness, structure.coupling))
            if self._static is not None:
                self._one += (float(self._static.reshape(1)[0]),)
        self._t, self._u, self._v, self._f, self._r = self._row(t0, u0, v0, r0)
        self._stored_algorithmic = self._algorithmic(a0)  # c a' M a / 2 of the last step [J]
        self._e0 = self._stored(self._u, self._v) + self._stored_algorithmic
        self.w_in = self.dissipated = self.w_r = self.scale = 0.0
        self.error = 0.0

    def _row(self, t, u, v, r):
        s = self.structure
        f = s.force(t)
        if self._one is not None:
            return self._row_one(t, u, v, f, r)
        r = np.asarray(r, dtype=float).reshape(s.n_specimens)
        if self._static is not None:
            f = f - s.coupling.T @ self._static
            r = r - self._static
        return (float(t), np.asarray(u, float).reshape(s.n_dofs),
                np.asarray(v, float).reshape(s.n_dofs), f, r)

    def _row_one(self, t, u, v, f, r):
        """_row of a 1-DOF, 1-specimen structure in floats. A product summed by numpy (@, sum)
        starts from +0.0, hence the `0.0 +` (it turns a -0.0 into 0.0, as numpy does)."""
        f, r = float(f[0]), _one_float(r)
        if self._static is not None:
            static = self._one[4]
            f = f - (0.0 + self._one[3] * static)
            r = r - static
        return float(t), _one_float(u), _one_float(v), f, r

    def _stored(self, u, v) -> float:
        if self._one is not None:
            m, _, k, _ = self._one[:4]
            return 0.5 * (0.0 + (0.0 + v * m) * v) + 0.5 * (0.0 + (0.0 + u * k) * u)
        s = self.structure
        return 0.5 * float(v @ s.mass @ v) + 0.5 * float(u @ s.stiffness @ u)

    def _algorithmic(self, a) -> float:
        """c a' M a / 2 [J] (0 when c = 0)."""
        if self._c == 0.0:
            return 0.0
        a = np.asarray(a, dtype=float).reshape(self.structure.n_dofs)
        return 0.5 * self._c * float(a @ self.structure.mass @ a)

    def add(self, t, u, v, r, a=None) -> float:
        """Take the committed step at time t [s] (u, v (n,), r (k,); a (n,) when the balance
        has an algorithmic term); returns its error [1]."""
        s = self.structure
        if self._c != 0.0:
            if a is None:
                raise ValueError('EnergyBalance.add: the accelerations a [m/s^2] are needed '
                                 f'(algorithmic = {self._c:g} s^2)')
            self._stored_algorithmic = self._algorithmic(a)
        t, u, v, f, r = self._row(t, u, v, r)
        if self._one is not None:
            _, c, _, coupling = self._one[:4]
            du = u - self._u
            self.w_in += 0.0 + 0.5 * (f + self._f) * du
            self.dissipated += 0.0 + du * (0.0 + c * (0.5 * (v + self._v)))
            self.w_r += 0.0 + 0.5 * (r + self._r) * (0.0 + coupling * du)
            return self._close(t, u, v, f, r)
        du = u - self._u
        self.w_in += float(np.sum(0.5 * (f + self._f) * du))
        self.dissipated += float(np.sum(du * (s.damping @ (0.5 * (v + self._v)))))
        self.w_r += float(np.sum(0.5 * (r + self._r) * (s.coupling @ du)))
        return self._close(t, u, v, f, r)

    def _close(self, t, u, v, f, r) -> float:
        stored = self._stored(u, v)
        if self._c != 0.0:
            stored += self._stored_algorithmic
        residual = self.w_in - (stored - self._e0) - self.dissipated - self.w_r
        self.scale = max(self.scale, abs(self.w_in))
        self.error = residual / self.scale if self.scale > 0.0 else 0.0
        self._t, self._u, self._v, self._f, self._r = t, u, v, f, r
        return self.error


def _one_float(x) -> float:
    """The one value of a 1-element array or sequence; the array path's reshape error else."""
    if type(x) is np.ndarray and x.shape == (1,) and x.dtype == np.float64:
        return float(x[0])
    return float(np.asarray(x, dtype=float).reshape(1)[0])


def energy_balance(structure, run, static: Optional[Sequence[float]] = None,
                   algorithmic: float = 0.0) -> np.ndarray:
    """Energy balance error (N+1,) [1] of a run (t, u, v, r; and a when ``algorithmic``, the
    scheme's c [s^2], is not 0), step by step by :class:`EnergyBalance`."""
    t = np.asarray(run.t, dtype=float)
    u, v, r = (np.asarray(x, dtype=float).reshape(len(t), -1) for x in (run.u, run.v, run.r))
    if algorithmic == 0.0:
        balance = EnergyBalance(structure, t[0], u[0], v[0], r[0], static)
        return np.array([0.0] + [balance.add(t[i], u[i], v[i], r[i]) for i in range(1, len(t))])
    a = np.asarray(run.a, dtype=float).reshape(len(t), -1)
    balance = EnergyBalance(structure, t[0], u[0], v[0], r[0], static, a[0], algorithmic)
    return np.array([0.0] + [balance.add(t[i], u[i], v[i], r[i], a[i])
                             for i in range(1, len(t))])


def tracking_error(command, measured, names: Sequence[str]) -> Dict[str, Dict[str, float]]:
    """Per specimen: ``nrms`` = RMS(command - measured) / (max - min of command) [1] and
    ``peak`` = max |command - measured| [m]."""
    command = np.asarray(command, dtype=float)
    error = command - np.asarray(measured, dtype=float)
    span = np.ptp(command, axis=0)
    with np.errstate(divide='ignore', invalid='ignore'):
        nrms = np.where(span > 0.0, _rms(error) / span, 0.0)
    peak = np.max(np.abs(error), axis=0)
    return {'nrms': {n: float(nrms[j]) for j, n in enumerate(names)},
            'peak': {n: float(peak[j]) for j, n in enumerate(names)}}


def quality_figures(energy, command, measured, names: Sequence[str]) -> Dict[str, object]:
    """The figures of how good a test was, from its energy balance errors (N+1,) [1] and its
    commanded and measured strokes (N+1, k) [m]: keys ``energy_error_nrms`` (RMS over the
    steps), ``energy_error_peak`` (largest |error|), ``tracking_error_nrms`` and
    ``tracking_error_peak`` (per specimen, :func:`tracking_error`)."""
    energy = np.asarray(energy, dtype=float)
    tracking = tracking_error(command, measured, names)
    return {'energy_error_nrms': float(_rms(energy)),
            'energy_error_peak': float(np.max(np.abs(energy))),
            'tracking_error_nrms': tracking['nrms'], 'tracking_error_peak': tracking['peak']}


def run_quality(structure, run, static=None, algorithmic: float = 0.0) -> Dict[str, object]:
    """Energy balance error as NRMS and peak, and the tracking error per specimen, of a run
    (:func:`quality_figures`; ``algorithmic`` as in :class:`EnergyBalance`)."""
    return quality_figures(energy_balance(structure, run, static, algorithmic), run.command,
                           run.measured, structure.specimens)
