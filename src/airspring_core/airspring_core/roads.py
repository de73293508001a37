"""Road inputs of vehicle structures: elevation and slope along two tracks (no ROS).

A road is a pair of tracks, left (0) and right (1), each an elevation h(x) [m] of the distance
x [m] along the road, up positive. A vehicle driving at ``speed`` [m/s] puts wheel i at
x_i(t) = speed * t + lead_i, so its road displacement is h(x_i) and its road velocity is
speed * h'(x_i). The rear wheels run at lead 0 and the front at lead = wheelbase, so the rear
follows the front by wheelbase / speed.

Kinds (parameter ``road``):

* ``iso8608``: a realisation of an ISO 8608 class (``road_class`` A-H) with displacement PSD
  Gd(n) = Gd(n0) (n / n0)^-w, Gd(n0) = 16 * 4^k * 1e-6 m^3 (k = 0 for A ... 7 for H),
  n0 = 0.1 cycles/m, waviness w = ``road_waviness`` (2). Harmonics at n_i = i / L on the band
  [``road_n_min``, ``road_n_max``] with amplitudes sqrt(2 Gd(n_i) / L) and phases drawn from
  ``seed``, independent on the two tracks; summed on a grid by an inverse FFT and interpolated by
  a periodic cubic spline. The realisation repeats every ``road_length`` L [m].
* ``sine``: h(x) = ``road_amplitude`` sin(2 pi ``road_frequency`` x / speed), the same on both
  tracks; a wheel sees a sine of ``road_frequency`` [Hz] in time.
* ``bump``: a cosine bump h = ``bump_height`` (1 - cos(2 pi (x - x0) / l)) / 2 for
  x0 <= x <= x0 + l, l = ``bump_length``, x0 = ``bump_start``, across both tracks; flat elsewhere.
* ``profile``: a CSV file ``road_profile`` with columns distance [m], left elevation [m] and
  optionally right elevation [m] (one track: both the same); cubic interpolation, and an error
  beyond its ends.
* ``flat``: no road input.
"""
import csv
import math
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Tuple

import numpy as np

from airspring_core.validation import finite as number, non_negative, not_text, positive

ISO8608_CLASSES = 'ABCDEFGH'
ISO8608_N0 = 0.1            # reference spatial frequency [cycles/m]
ROAD_KINDS = ('flat', 'iso8608', 'sine', 'bump', 'profile')
ROAD_DEFAULTS = {
    'road': 'flat', 'speed': 20.0, 'seed': 0, 'road_class': 'C', 'road_waviness': 2.0,
    'road_n_min': 0.011, 'road_n_max': 2.83, 'road_length': 1000.0,
    'road_amplitude': 0.01, 'road_frequency': 1.0,
    'bump_height': 0.05, 'bump_length': 1.0, 'bump_start': 5.0, 'road_profile': '',
}


def iso8608_psd(n, road_class: str = 'C', waviness: float = 2.0) -> np.ndarray:
    """Class-mean displacement PSD Gd(n) [m^3] of ISO 8608 at spatial frequencies n [cycles/m]."""
    k = _road_class(road_class)
    w = positive('road_waviness', waviness, '1')
    n = np.asarray(n, dtype=float)
    return 16.0 * 4.0 ** k * 1e-6 * (n / ISO8608_N0) ** (-w)


def _road_class(road_class) -> int:
    if not isinstance(road_class, str) or road_class.upper() not in ISO8608_CLASSES \
            or len(road_class) != 1:
        raise ValueError(f'road_class must be one of A-H (ISO 8608), got {road_class!r}')
    return ISO8608_CLASSES.index(road_class.upper())


@dataclass(frozen=True)
class Road:
    """Two tracks; ``elevation(track, x)`` -> (h [m], dh/dx [1]) at distances x [m]."""

    kind: str
    tracks: Tuple[Callable, Callable]
    speed: float
    length: float = math.inf          # beyond it the road is undefined (profile) [m]
    start: float = -math.inf          # before it the road is undefined (profile) [m]

    def elevation(self, track: int, x) -> Tuple[np.ndarray, np.ndarray]:
        """Elevation [m] and slope [1] of ``track`` (0 left, 1 right) at distances ``x`` [m]."""
        x = np.asarray(x, dtype=float)
        self._on_road(x)
        return self.tracks[track](x)

    def _on_road(self, x: np.ndarray) -> None:
        off = (x > self.length) | (x < self.start)
        if off.any():
            bad = x[off].flat[0]
            raise ValueError(f'road: a wheel at x = {bad:.6g} m is off the {self.kind} road, '
                             f'which runs from {self.start:.6g} m to {self.length:.6g} m')

    def wheel_input(self, t: float, tracks, leads) -> Tuple[np.ndarray, np.ndarray]:
        """Road displacement [m] and velocity [m/s] under wheels on ``tracks`` (k,) (0 left,
        1 right) at ``leads`` (k,) [m] ahead of the rear axle, at time t [s]."""
        tracks = np.asarray(tracks, dtype=int)
        if not ((tracks == 0) | (tracks == 1)).all():
            raise ValueError(f'road: a wheel\'s track must be 0 (left) or 1 (right), got '
                             f'{tracks.tolist()}')
        x = self.speed * float(t) + np.asarray(leads, dtype=float)
        self._on_road(x)
        if self.tracks[0] is self.tracks[1]:  # (one profile under both: every wheel at once)
            h, slope = self.tracks[0](x)
            return np.asarray(h, dtype=float), self.speed * np.asarray(slope, dtype=float)
        z = np.empty(x.shape)
        zdot = np.empty(x.shape)
        for track in (0, 1):
            on = tracks == track
            if on.any():
                h, slope = self.tracks[track](x[on])
                z[on] = h
                zdot[on] = self.speed * slope
        return z, zdot


def _flat(x):
    return np.zeros_like(x), np.zeros_like(x)


def iso8608_track(road_class: str, seed, length: float, n_min: float, n_max: float,
                  waviness: float = 2.0, track: int = 0) -> Callable:
    """One track of an ISO 8608 realisation (see the module docstring): x [m] -> (h, dh/dx).

    The phases of track 0 and track 1 come from independent streams of the same ``seed``.
    """
    if not 0.0 < n_min < n_max:
        raise ValueError(f'road_n_min must be positive and below road_n_max, got '
                         f'{n_min} and {n_max} cycles/m')
    if length * n_min < 1.0:
        raise ValueError(f'road_length must hold at least one wavelength of road_n_min: '
                         f'{length} m < 1 / {n_min} cycles/m')
    n_grid = 2 ** int(math.ceil(math.log2(8.0 * n_max * length)))   # >= 8 points a wavelength
    dx = length / n_grid
    i = np.arange(n_grid // 2 + 1)
    n = i / length
    band = (n >= n_min) & (n <= n_max)
    amplitude = np.zeros(n.shape)
    amplitude[band] = np.sqrt(2.0 * iso8608_psd(n[band], road_class, waviness) / length)
    rng = np.random.default_rng(np.random.SeedSequence(_seed(seed)).spawn(2)[track])
    phase = rng.uniform(0.0, 2.0 * math.pi, n.shape)
    # h(x_m) = sum_i A_i cos(2 pi n_i x_m + phi_i) = irfft(c) with c_i = A_i e^{j phi_i} N / 2
    h = np.fft.irfft(amplitude * np.exp(1j * phase) * n_grid / 2.0, n_grid)
    x = np.arange(n_grid + 1) * dx
    from scipy.interpolate import CubicSpline  # here: scipy costs a node ~1 s to import
    spline = CubicSpline(x, np.append(h, h[0]), bc_type='periodic')
    slope = spline.derivative()

    def elevation(xs):
        xs = np.mod(xs, length)
        return spline(xs), slope(xs)
    return elevation


def _seed(seed) -> int:
    if isinstance(seed, bool) or not float(number('seed', seed, '1')).is_integer() \
            or float(seed) < 0:
        raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
    return int(float(seed))


def _sine(amplitude, wavelength):
    def elevation(x):
        phase = 2.0 * math.pi * x / wavelength
        return amplitude * np.sin(phase), amplitude * 2.0 * math.pi / wavelength * np.cos(phase)
    return elevation


def _bump(height, length, start):
    def elevation(x):
        xi = (x - start) / length
        on = (xi >= 0.0) & (xi <= 1.0)
        h = np.where(on, 0.5 * height * (1.0 - np.cos(2.0 * math.pi * xi)), 0.0)
        slope = np.where(on, 0.5 * height * 2.0 * math.pi / length
                         * np.sin(2.0 * math.pi * xi), 0.0)
        return h, slope
    return elevation


def read_profile(path: str) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance [m], left and right elevation [m] from a CSV (header row optional)."""
    rows, lines = [], []
    try:
        with open(path, newline='') as f:
            reader = csv.reader(f)
            for row in reader:
                if not row or row[0].strip().startswith('#'):
                    continue
                try:
                    rows.append([float(c) for c in row])
                except ValueError:
                    if rows:
                        raise ValueError(f'road_profile {path!r} line {reader.line_num}: not '
                                         f'numbers: {row!r}') from None
                    continue  # the header
                lines.append(reader.line_num)
                bad = [c for c, v in zip(('distance', 'left', 'right'), rows[-1])
                       if not math.isfinite(v)]
                if bad:
                    raise ValueError(f'road_profile {path!r} line {reader.line_num}: {bad[0]} '
                                     f'must be finite, got {row!r} [m]')
    except OSError as e:
        raise ValueError(f'road_profile: cannot read {path!r}: {e.strerror}') from None
    except UnicodeDecodeError as e:
        raise ValueError(f'road_profile {path!r} {not_text(e)}') from None
    if len(rows) < 4 or any(len(r) not in (2, 3) or len(r) != len(rows[0]) for r in rows):
        raise ValueError(f'road_profile {path!r} must have at least 4 rows of 2 or 3 columns '
                         f'(distance [m], left [m], right [m])')
    data = np.array(rows)
    back = np.flatnonzero(np.diff(data[:, 0]) <= 0.0)
    if back.size:
        i = int(back[0]) + 1
        raise ValueError(f'road_profile {path!r} line {lines[i]}: distances must increase, got '
                         f'{float(data[i, 0])!r} m after {float(data[i - 1, 0])!r} m')
    right = data[:, 2] if data.shape[1] == 3 else data[:, 1]
    return data[:, 0], data[:, 1], right


def _spline_track(x, h):
    from scipy.interpolate import CubicSpline
    spline = CubicSpline(x, h)
    slope = spline.derivative()
    return lambda xs: (spline(xs), slope(xs))


def make_road(params: Optional[Mapping] = None) -> Road:
    """The road of the case parameters (names and defaults in :data:`ROAD_DEFAULTS`)."""
    p = dict(ROAD_DEFAULTS)
    p.update(params or {})
    kind = p['road']
    if kind not in ROAD_KINDS:
        raise ValueError(f'road must be one of {", ".join(ROAD_KINDS)}, got {kind!r}')
    speed = positive('speed', p['speed'], 'm/s')
    if kind == 'flat':
        return Road(kind, (_flat, _flat), speed)
    if kind == 'iso8608':
        args = (p['road_class'], p['seed'], positive('road_length', p['road_length'], 'm'),
                positive('road_n_min', p['road_n_min'], 'cycles/m'),
                positive('road_n_max', p['road_n_max'], 'cycles/m'),
                positive('road_waviness', p['road_waviness'], '1'))
        return Road(kind, (iso8608_track(*args, track=0), iso8608_track(*args, track=1)),
                    speed)
    if kind == 'sine':
        amplitude = non_negative('road_amplitude', p['road_amplitude'], 'm')
        wavelength = speed / positive('road_frequency', p['road_frequency'], 'Hz')
        track = _sine(amplitude, wavelength)
        return Road(kind, (track, track), speed)
    if kind == 'bump':
        track = _bump(non_negative('bump_height', p['bump_height'], 'm'),
                      positive('bump_length', p['bump_length'], 'm'),
                      number('bump_start', p['bump_start'], 'm'))
        return Road(kind, (track, track), speed)
    x, left, right = read_profile(str(p['road_profile']))
    return Road(kind, (_spline_track(x, left), _spline_track(x, right)), speed,
                length=float(x[-1]), start=float(x[0]))
