"""Air-spring chamber geometry from a volume table (manufacturer style), no ROS.

CSV format: '#' comment lines, then a header row with ``stroke_m`` and ``volume_m3`` and
optionally ``area_m2`` (effective area) or ``force_N`` (force at a reference gauge pressure,
stated in a comment line ``# reference_p_gauge_pa: 400000``).  Compression stroke positive.
"""

import csv
from pathlib import Path

import numpy as np

from airspring_core import validation as _checks

DATA_DIR = Path(__file__).resolve().parent / 'data'
NUMATICS_TABLE = DATA_DIR / 'numatics_volume.csv'


class TabulatedBellows:
    """Chamber whose volume (and optionally effective area) come from a table.

    Volume V(s) is a monotone C1 interpolant (PCHIP) of the table.  The effective area is a
    second PCHIP interpolant through knot values: the given area, or ``-dV/ds`` at the knots by
    second-order finite differences of the table.  Interpolating the area (instead of
    differentiating V) keeps A(s) C1, so the tangent stiffness is continuous.  A is therefore an
    estimate of -dV/ds, not its exact derivative (relative gap ~3e-5 on the membrane samples of
    the tests); dp/ds uses the exact derivative of the V interpolant, so K = dF/ds holds.

    :param stroke: table strokes [m], strictly increasing, must bracket 0
    :param volume: chamber volume at each stroke [m^3], positive, strictly decreasing
    :param area: effective area at each stroke [m^2] (optional, positive)
    """

    def __init__(self, stroke, volume, area=None):
        s = np.asarray(stroke, dtype=float)
        vol = np.asarray(volume, dtype=float)
        if s.ndim != 1 or s.size < 3:
            raise ValueError(f'stroke table needs at least 3 rows, got {s.size} rows')
        if vol.shape != s.shape:
            raise ValueError(f'volume table must have {s.size} rows, got {vol.size} rows')
        for name, arr, unit in (('stroke', s, 'm'), ('volume', vol, 'm^3')):
            bad = ~np.isfinite(arr)
            if bad.any():
                raise ValueError(f'{name} table must be finite, got {arr[bad][0]} {unit}')
        if np.any(np.diff(s) <= 0.0):
            i = int(np.argmax(np.diff(s) <= 0.0))
            raise ValueError(f'stroke table must be strictly increasing, got {s[i + 1]} m '
                             f'after {s[i]} m')
        if not s[0] <= 0.0 <= s[-1]:
            raise ValueError(f'stroke table must contain 0 m, got [{s[0]}, {s[-1]}] m')
        if np.any(vol <= 0.0):
            raise ValueError(f'volume table must be positive, got {vol[vol <= 0.0][0]} m^3')
        if np.any(np.diff(vol) >= 0.0):
            i = int(np.argmax(np.diff(vol) >= 0.0))
            raise ValueError(f'volume table must decrease with compression stroke, got '
                             f'{vol[i + 1]} m^3 at {s[i + 1]} m after {vol[i]} m^3')
        from scipy.interpolate import PchipInterpolator  # here: scipy costs a node ~1 s to import
        self._volume = PchipInterpolator(s, vol, extrapolate=False)
        self._dvolume = self._volume.derivative()
        if area is None:
            # Second-order differences (exact for a quadratic V); interior weights are positive,
            # so a decreasing table gives positive interior areas.
            knots = -np.gradient(vol, s, edge_order=2)
            if np.any(knots <= 0.0):
                raise ValueError(f'volume table must give a positive area -dV/ds, got '
                                 f'{knots[knots <= 0.0][0]} m^2')
        else:
            knots = np.asarray(area, dtype=float)
            if knots.shape != s.shape:
                raise ValueError(f'area table must have {s.size} rows, got {knots.size} rows')
            if np.any(~np.isfinite(knots) | (knots <= 0.0)):
                bad = knots[~np.isfinite(knots) | (knots <= 0.0)][0]
                raise ValueError(f'area table must be positive and finite, got {bad} m^2')
        self._area = PchipInterpolator(s, knots, extrapolate=False)
        self._darea = self._area.derivative()
        self.min_stroke = float(s[0])
        self.max_stroke = float(s[-1])
        self.volume0 = float(self._volume(0.0))
        self.stroke_table = s
        self.volume_table = vol
        self.area_table = knots

    @classmethod
    def from_csv(cls, path=NUMATICS_TABLE, reference_p_gauge=None):
        """Read a table; see the module docstring for the format.

        :param path: CSV file path
        :param reference_p_gauge: gauge pressure of a ``force_N`` column [Pa]; default from the
            file's ``# reference_p_gauge_pa:`` comment
        """
        path = Path(path)
        if not path.is_file():
            raise ValueError(f'table must be an existing CSV file, got {str(path)!r}')
        where = f'table {str(path)!r}'
        meta = {}
        rows = []
        try:
            with path.open(newline='') as f:
                for number, line in enumerate(f, start=1):
                    text = line.strip()
                    if not text:
                        continue
                    if text.startswith('#'):
                        key, sep, value = text[1:].partition(':')
                        if sep:
                            meta[key.strip().lower()] = value.strip()
                        continue
                    rows.append((number, next(csv.reader([text]))))
        except UnicodeDecodeError as exc:
            raise ValueError(f'{where} {_checks.not_text(exc)}') from None
        header = [name.strip() for name in rows[0][1]] if rows else []
        for needed in ('stroke_m', 'volume_m3'):
            if needed not in header:
                raise ValueError(f'{where} must have a {needed} column, got columns {header}')
        for i, name in enumerate(header):
            if name in header[:i]:
                raise ValueError(f'{where} must name each column once, got {name} twice')
        cols = {name: [] for name in header}
        for number, row in rows[1:]:
            if len(row) != len(header):
                raise ValueError(f'{where} line {number} must have {len(header)} values '
                                 f'({",".join(header)}), got {len(row)}')
            for name, value in zip(header, row):
                try:
                    cols[name].append(float(value))
                except ValueError:
                    raise ValueError(f'{where} line {number}: {name} must be a number, '
                                     f'got {value.strip()!r}') from None
        area = None
        if 'area_m2' in cols:
            area = cols['area_m2']
        elif 'force_N' in cols:
            name = 'reference_p_gauge'
            if reference_p_gauge is None:
                if 'reference_p_gauge_pa' not in meta:
                    raise ValueError(f'reference_p_gauge must be given for the force_N column '
                                     f'of {str(path)!r}, got None Pa')
                name = f'{where} reference_p_gauge_pa'
                reference_p_gauge = meta['reference_p_gauge_pa']
            p_ref = _checks.positive(name, reference_p_gauge, 'Pa')
            area = np.asarray(cols['force_N']) / p_ref
        try:
            return cls(cols['stroke_m'], cols['volume_m3'], area)
        except ValueError as exc:
            raise ValueError(f'{where}: {exc}') from None

    def delta_volume(self, stroke):
        """Volume change V(s) - V(0) [m^3] at a compression stroke [m] (array or float)."""
        return self._volume(stroke) - self.volume0

    def dvolume_ds(self, stroke):
        """dV/ds [m^2] (negative in compression) at a compression stroke [m]."""
        return self._dvolume(stroke)

    def area(self, stroke):
        """Effective area [m^2] at a compression stroke [m]."""
        return self._area(stroke)

    def darea_ds(self, stroke):
        """dA/ds [m] at a compression stroke [m]."""
        return self._darea(stroke)
