'''Load cases F(t) [N] for the SDOF suspension (no ROS).

Every load is a small immutable object, ``load(t) -> force [N]``, vectorized over ``t``
(a float in, a float out; an array in, an array out). Build one from node parameters with
:func:`make_load`.

Base excitation (road profile U0(t), Sec. 3.1). Two forms are offered, both with
compression positive:

* ``form='relative'`` (default). The unknown is the spring compression s = U0 - U1 (road end
  up by U0, body up by U1). From M U1'' = R(s) + C s' with U1'' = U0'' - s''::

      M s'' + C s' + R(s) = M U0''(t)      ->  F_equiv = M U0''

  This is exact for any nonlinear spring and keeps u = the stroke the rig imposes on the
  specimen and the stroke ``spring.force(s)`` takes; it is why it is the default.
* ``form='absolute'``, the paper's Eq. 20: M U1'' + C U1' + K U1 = K U0 + C U0', so
  F_equiv = K U0 + C U0' with u = U1. It relies on superposition, K (U1 - U0) = K U1 - K U0,
  so it is exact only for a linear spring; with an air spring K is a reference stiffness
  (e.g. the mean tangent) and the result is the linearization about it.

U0' and U0'' are taken at the samples by second-order finite differences (``np.gradient``,
exact for quadratic profiles) and linearly interpolated between them; outside the record the
road is at rest (U0 held at its end values, U0' = U0'' = 0).
'''

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
import os
from typing import Mapping, Sequence

import numpy as np

from airspring_core.validation import finite, non_negative, not_text, positive

__all__ = [
    'BaseExcitation',
    'LOAD_CASES',
    'ProfileLoad',
    'RampLoad',
    'SineLoad',
    'StepLoad',
    'make_load',
    'read_csv_columns',
]

BASE_FORMS = ('relative', 'absolute')


def _out(t: np.ndarray, value):
    return float(value) if t.ndim == 0 else value


@dataclass(frozen=True)
class StepLoad:
    '''Force applied suddenly at t0 and held: F = force for t >= t0, else 0.

    :param force: step force [N]
    :param t0: application time [s]
    '''

    force: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'force', finite('force', self.force, 'N'))
        object.__setattr__(self, 't0', finite('t0', self.t0, 's'))

    def __call__(self, t):
        if type(t) is float:  # (the loop's one time a step: the same value, without numpy)
            return self.force if t >= self.t0 else 0.0
        t = np.asarray(t, dtype=float)
        return _out(t, np.where(t >= self.t0, self.force, 0.0))


@dataclass(frozen=True)
class RampLoad:
    '''Force rising linearly from 0 at t0 to ``force`` at t0 + rise_time, then held.

    :param force: final force [N]
    :param rise_time: duration of the rise [s], > 0
    :param t0: start of the rise [s]
    '''

    force: float
    rise_time: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'force', finite('force', self.force, 'N'))
        object.__setattr__(self, 'rise_time', positive('rise_time', self.rise_time, 's'))
        object.__setattr__(self, 't0', finite('t0', self.t0, 's'))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return _out(t, self.force * np.clip((t - self.t0) / self.rise_time, 0.0, 1.0))


@dataclass(frozen=True)
class SineLoad:
    '''Harmonic force starting at t0: F = amplitude sin(2 pi frequency (t - t0)), 0 before.

    :param amplitude: force amplitude [N]
    :param frequency: frequency [Hz], > 0
    :param t0: start time [s]
    '''

    amplitude: float
    frequency: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'amplitude', finite('amplitude', self.amplitude, 'N'))
        object.__setattr__(self, 'frequency', positive('frequency', self.frequency, 'Hz'))
        object.__setattr__(self, 't0', finite('t0', self.t0, 's'))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        phase = 2.0 * np.pi * self.frequency * (t - self.t0)
        return _out(t, np.where(t >= self.t0, self.amplitude * np.sin(phase), 0.0))


def _samples(name: str, time, values, unit: str, min_rows: int):
    '''Validate a sampled signal: finite, same length, strictly increasing time.'''
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if time.ndim != 1 or time.shape != values.shape:
        raise ValueError(f'{name}: time_s and values must be 1-D of equal length, got '
                         f'shapes {time.shape} and {values.shape}')
    if time.size < min_rows:
        raise ValueError(f'{name} needs at least {min_rows} rows, got {time.size}')
    for label, arr, u in (('time_s', time, 's'), (name, values, unit)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(
                f'{label} must be finite, got {float(arr[bad[0]])!r} {u} at row {bad[0]}')
    step = np.diff(time)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f'time_s must be strictly increasing, got {float(time[i])!r} s after '
                         f'{float(time[i - 1])!r} s at row {i}')
    time.flags.writeable = False
    values.flags.writeable = False
    return time, values


def read_csv_columns(path, names: Sequence[str]):
    '''Read named float columns from a CSV file with a header row.

    Blank lines and lines starting with '#' are skipped.

    :param path: CSV file path
    :param names: column names to return, e.g. ('time_s', 'force_N')
    :returns: tuple of float ndarrays, one per name
    '''
    path = os.fspath(path)
    try:
        with open(path, newline='') as f:
            reader = csv.reader(f)
            rows = [(reader.line_num, row) for row in reader
                    if row and row[0].strip() and not row[0].lstrip().startswith('#')]
    except OSError as exc:
        raise ValueError(f'profile cannot be read: {path!r} ({exc.strerror})') from None
    except UnicodeDecodeError as exc:
        raise ValueError(f'profile {path!r} {not_text(exc)}') from None
    if not rows:
        raise ValueError(f'profile {path!r} is empty')
    header = [h.strip() for h in rows[0][1]]
    missing = [n for n in names if n not in header]
    if missing:
        raise ValueError(f'profile {path!r} lacks column(s) {missing}; header is {header}')
    cols = [header.index(n) for n in names]
    data = np.empty((len(rows) - 1, len(names)))
    for i, (number, row) in enumerate(rows[1:]):
        try:
            data[i] = [float(row[j]) for j in cols]
        except (IndexError, ValueError):
            raise ValueError(f'profile {path!r} line {number}: not numbers: {row!r}') from None
        for name, value in zip(names, data[i]):
            if not math.isfinite(value):  # the column's name carries its unit: force_N
                raise ValueError(f'profile {path!r} line {number}: {name} must be finite, '
                                 f'got {float(value)!r}')
    return tuple(data[:, j] for j in range(len(names)))


@dataclass(frozen=True, eq=False)
class ProfileLoad:
    '''Force history by linear interpolation of samples; end values held outside.

    :param time: sample times [s], strictly increasing
    :param force: sampled force [N]
    :param t0: shift: F(t) = profile(t - t0) [s]
    '''

    time: np.ndarray
    force: np.ndarray
    t0: float = 0.0

    def __post_init__(self):
        time, force = _samples('force_N', self.time, self.force, 'N', 2)
        object.__setattr__(self, 'time', time)
        object.__setattr__(self, 'force', force)
        object.__setattr__(self, 't0', finite('t0', self.t0, 's'))

    @classmethod
    def from_csv(cls, path, t0: float = 0.0) -> 'ProfileLoad':
        '''Read columns time_s, force_N.'''
        return cls(*read_csv_columns(path, ('time_s', 'force_N')), t0=t0)

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return _out(t, np.interp(t - self.t0, self.time, self.force))


@dataclass(frozen=True, eq=False)
class BaseExcitation:
    '''Equivalent force of a base (road) displacement U0(t); see the module docstring.

    :param time: sample times [s], strictly increasing, at least 3
    :param displacement: road displacement U0, upward positive [m]
    :param mass: M [kg], needed for form 'relative'
    :param stiffness: reference K [N/m], needed for form 'absolute'
    :param damping: C [N s/m], used by form 'absolute'
    :param form: 'relative' (F = M U0'') or 'absolute' (Eq. 20, F = K U0 + C U0')
    :param t0: shift: U0(t) = profile(t - t0) [s]
    '''

    time: np.ndarray
    displacement: np.ndarray
    mass: float = None
    stiffness: float = None
    damping: float = 0.0
    form: str = 'relative'
    t0: float = 0.0
    _rate: np.ndarray = field(init=False, repr=False)
    _accel: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        time, disp = _samples('displacement_m', self.time, self.displacement, 'm', 3)
        object.__setattr__(self, 'time', time)
        object.__setattr__(self, 'displacement', disp)
        if self.form not in BASE_FORMS:
            raise ValueError(f'form must be one of {BASE_FORMS}, got {self.form!r}')
        if self.form == 'relative':
            if self.mass is None:
                raise ValueError("mass [kg] is required for base form 'relative'")
            object.__setattr__(self, 'mass', positive('mass', self.mass, 'kg'))
        else:
            if self.stiffness is None:
                raise ValueError("stiffness [N/m] is required for base form 'absolute'")
            object.__setattr__(self, 'stiffness', positive('stiffness', self.stiffness, 'N/m'))
        object.__setattr__(self, 'damping', non_negative('damping', self.damping, 'N s/m'))
        object.__setattr__(self, 't0', finite('t0', self.t0, 's'))
        rate = np.gradient(disp, time, edge_order=2)
        object.__setattr__(self, '_rate', rate)
        object.__setattr__(self, '_accel', np.gradient(rate, time, edge_order=2))

    @classmethod
    def from_csv(cls, path, **kwargs) -> 'BaseExcitation':
        '''Read columns time_s, displacement_m; keyword arguments as the constructor.'''
        return cls(*read_csv_columns(path, ('time_s', 'displacement_m')), **kwargs)

    def displacement_at(self, t):
        '''Road displacement U0(t) [m].'''
        t = np.asarray(t, dtype=float)
        return _out(t, np.interp(t - self.t0, self.time, self.displacement))

    def velocity_at(self, t):
        '''Road velocity U0'(t) [m/s], 0 outside the record.'''
        t = np.asarray(t, dtype=float)
        return _out(t, np.interp(t - self.t0, self.time, self._rate, left=0.0, right=0.0))

    def acceleration_at(self, t):
        '''Road acceleration U0''(t) [m/s^2], 0 outside the record.'''
        t = np.asarray(t, dtype=float)
        return _out(t, np.interp(t - self.t0, self.time, self._accel, left=0.0, right=0.0))

    def __call__(self, t):
        if self.form == 'relative':
            return self.mass * self.acceleration_at(t)
        return self.stiffness * self.displacement_at(t) + self.damping * self.velocity_at(t)


#: load name -> class, as selected by the ``load`` parameter.
LOAD_CASES: Mapping[str, type] = {
    'step': StepLoad,
    'ramp': RampLoad,
    'sine': SineLoad,
    'profile': ProfileLoad,
    'base': BaseExcitation,
}


def _need(params: Mapping, name: str, kind: str, unit: str):
    if params.get(name) is None:
        raise ValueError(f'{name} [{unit}] is required for load {kind!r}')
    return params[name]


def make_load(params: Mapping):
    '''Build a load case from parameters (other keys are ignored).

    :param params: mapping with ``load`` ('step' | 'ramp' | 'sine' | 'profile' | 'base') and,
        as needed, ``force`` [N] (amplitude for 'sine'), ``rise_time`` [s], ``frequency``
        [Hz], ``profile`` (CSV path), ``t0`` [s]; for 'base' also ``base_form``
        ('relative' | 'absolute'), ``mass`` [kg], ``stiffness`` [N/m], ``damping`` [N s/m]
    '''
    kind = params.get('load')
    if kind not in LOAD_CASES:
        raise ValueError(f'load must be one of {tuple(LOAD_CASES)}, got {kind!r}')
    t0 = params.get('t0', 0.0)
    if kind == 'step':
        return StepLoad(_need(params, 'force', kind, 'N'), t0)
    if kind == 'ramp':
        return RampLoad(_need(params, 'force', kind, 'N'),
                        _need(params, 'rise_time', kind, 's'), t0)
    if kind == 'sine':
        return SineLoad(_need(params, 'force', kind, 'N'),
                        _need(params, 'frequency', kind, 'Hz'), t0)
    path = _need(params, 'profile', kind, 'CSV path')
    if kind == 'profile':
        return ProfileLoad.from_csv(path, t0)
    return BaseExcitation.from_csv(
        path, mass=params.get('mass'), stiffness=params.get('stiffness'),
        damping=params.get('damping', 0.0), form=params.get('base_form', 'relative'), t0=t0)
