"""The tabulated bellows: its refusals in full, the CSV columns it reads (area_m2, or force_N at
a reference gauge pressure: A = F / p), and a quadratic volume table V = V0 - A0 s - A1 s^2/2:
the second-order differences give A = A0 + A1 s exactly at the knots, and the PCHIP of those
linear knots is that line between them."""

import math

import numpy as np
import pytest

from airspring_core.specimens.tabulated import TabulatedBellows

S = [-0.02, 0.0, 0.02, 0.04]
V0, A0, A1 = 0.01, 0.03, 0.05


def _quadratic(s):
    s = np.asarray(s, dtype=float)
    return V0 - A0 * s - 0.5 * A1 * s ** 2


def _message(call, *args, **kwargs):
    with pytest.raises(ValueError) as err:
        call(*args, **kwargs)
    return str(err.value)


def test_a_quadratic_volume_table_gives_its_area_at_the_knots():
    t = TabulatedBellows(S, _quadratic(S))
    np.testing.assert_allclose(t.area_table, A0 + A1 * np.array(S), rtol=1e-12)
    np.testing.assert_allclose(t.area(np.array(S)), A0 + A1 * np.array(S), rtol=1e-12)
    assert t.volume0 == pytest.approx(V0, rel=1e-15)
    assert (t.min_stroke, t.max_stroke) == (-0.02, 0.04)
    np.testing.assert_allclose(t.delta_volume(np.array(S)), _quadratic(S) - V0, atol=1e-17)
    assert t.stroke_table.tolist() == S and t.volume_table.tolist() == _quadratic(S).tolist()
    # dV/ds is the volume interpolant's own slope (PCHIP), -A only approximately
    np.testing.assert_allclose(-t.dvolume_ds(np.array(S[1:3])), A0 + A1 * np.array(S[1:3]),
                               rtol=0.02)
    np.testing.assert_allclose(t.darea_ds(np.array([0.0, 0.01])), A1, rtol=1e-12)


@pytest.mark.parametrize('args, message', [
    (([0.0, 1.0], [2.0, 1.0]), 'stroke table needs at least 3 rows, got 2 rows'),
    (([[0.0, 1.0, 2.0]], [3.0, 2.0, 1.0]), 'stroke table needs at least 3 rows, got 3 rows'),
    ((S, [4.0, 3.0, 2.0]), 'volume table must have 4 rows, got 3 rows'),
    (([-1.0, 0.0, math.nan], [3.0, 2.0, 1.0]), 'stroke table must be finite, got nan m'),
    (([-1.0, 0.0, 1.0], [3.0, math.inf, 1.0]), 'volume table must be finite, got inf m^3'),
    (([-1.0, 0.0, 0.0, 1.0], [4.0, 3.0, 2.0, 1.0]),
     'stroke table must be strictly increasing, got 0.0 m after 0.0 m'),
    (([0.5, 1.0, 2.0], [3.0, 2.0, 1.0]), 'stroke table must contain 0 m, got [0.5, 2.0] m'),
    (([-2.0, -1.0, -0.5], [3.0, 2.0, 1.0]),
     'stroke table must contain 0 m, got [-2.0, -0.5] m'),
    (([-1.0, 0.0, 1.0], [3.0, 2.0, 0.0]), 'volume table must be positive, got 0.0 m^3'),
    (([-1.0, 0.0, 1.0, 2.0], [4.0, 3.0, 3.0, 1.0]),
     'volume table must decrease with compression stroke, got 3.0 m^3 at 1.0 m after 3.0 m^3'),
    (([-1.0, 0.0, 1.0], [3.0, 2.0, 1.0], [1.0, 2.0]), 'area table must have 3 rows, got 2 rows'),
    (([-1.0, 0.0, 1.0], [3.0, 2.0, 1.0], [1.0, 0.0, 2.0]),
     'area table must be positive and finite, got 0.0 m^2'),
    (([-1.0, 0.0, 1.0], [3.0, 2.0, 1.0], [1.0, math.nan, 2.0]),
     'area table must be positive and finite, got nan m^2'),
])
def test_table_refusals_in_full(args, message):
    assert _message(TabulatedBellows, *args) == message


def test_the_table_is_not_extrapolated():
    # a table says nothing beyond its strokes: nan there, not a PCHIP extrapolation
    t = TabulatedBellows(S, _quadratic(S))
    outside = np.array([-0.021, 0.041])
    for f in (t.delta_volume, t.dvolume_ds, t.area, t.darea_ds):
        assert np.isnan(f(outside)).all(), f
        assert np.isfinite(f(np.array(S))).all(), f


def test_a_table_whose_end_slope_turns_refuses_the_area():
    # decreasing, but steeply curved: the edge's second-order difference turns positive
    msg = _message(TabulatedBellows, [0.0, 1.0, 2.0], [10.0, 1.0, 0.5])
    assert msg.startswith('volume table must give a positive area -dV/ds, got ')
    assert msg.endswith(' m^2') and '-' in msg.split('got ')[1]


def test_csv_columns(tmp_path):
    area = tmp_path / 'area.csv'
    area.write_text('# source: a comment line, read as metadata and ignored\n'
                    'stroke_m, volume_m3, area_m2\n-0.02,0.0106,0.029\n\n0,0.01,0.03\n'
                    '0.02,0.0094,0.031\n')
    t = TabulatedBellows.from_csv(area)
    assert t.area_table.tolist() == [0.029, 0.03, 0.031]
    force = tmp_path / 'force.csv'
    force.write_text('# reference_p_gauge_pa: 200000\nstroke_m,volume_m3,force_N\n'
                     '-0.02,0.0106,5800\n0,0.01,6000\n0.02,0.0094,6200\n')
    np.testing.assert_allclose(TabulatedBellows.from_csv(force).area_table,
                               [0.029, 0.03, 0.031], rtol=1e-15)
    np.testing.assert_allclose(TabulatedBellows.from_csv(force, 4e5).area_table,
                               [0.0145, 0.015, 0.0155], rtol=1e-15)
    bare = tmp_path / 'bare.csv'
    bare.write_text('stroke_m,volume_m3,force_N\n-0.02,0.0106,5800\n0,0.01,6000\n'
                    '0.02,0.0094,6200\n')
    assert _message(TabulatedBellows.from_csv, bare) == (
        f'reference_p_gauge must be given for the force_N column of {str(bare)!r}, got None Pa')
    assert _message(TabulatedBellows.from_csv, bare, -1.0) == \
        'reference_p_gauge must be positive, got -1.0 Pa'
    volume_only = tmp_path / 'v.csv'
    volume_only.write_text('volume_m3,stroke_m\n0.0106,-0.02\n0.01,0\n0.0094,0.02\n')
    np.testing.assert_allclose(TabulatedBellows.from_csv(volume_only).area_table,
                               [0.03, 0.03, 0.03], rtol=1e-12)
    lacking = tmp_path / 'l.csv'
    lacking.write_text('stroke_m,area_m2\n0,1\n')
    assert _message(TabulatedBellows.from_csv, lacking) == (
        f"table {str(lacking)!r} must have a volume_m3 column, got columns "
        f"['stroke_m', 'area_m2']")
    missing = tmp_path / 'none.csv'
    assert _message(TabulatedBellows.from_csv, missing) == \
        f'table must be an existing CSV file, got {str(missing)!r}'


def test_table_edges_of_what_is_accepted():
    t = TabulatedBellows([-2, -1, 0], [3, 2, 1], [1, 1, 1])
    assert t.max_stroke == 0.0 and t.min_stroke == -2.0          # extension only
    assert t.stroke_table.dtype == float and t.volume_table.dtype == float
    assert t.area_table.dtype == float
    assert TabulatedBellows([-2.0, -1.0, 0.5], [3.0, 2.0, 1.0]).max_stroke == 0.5
    assert _message(TabulatedBellows, [-1.0, 0.0, 1.0], [0.0106, 0.01, 0.0]) == \
        'volume table must be positive, got 0.0 m^3'
    # an end slope of exactly zero: (V0 - 4 V1 + 3 V2) / (2 h) = 0 at the last knot
    assert _message(TabulatedBellows, [0.0, 0.25, 0.5], [0.625, 0.25, 0.125]) == \
        'volume table must give a positive area -dV/ds, got -0.0 m^2'


def test_csv_metadata_keys_and_values(tmp_path):
    for comment in ('#reference_p_gauge_pa:200000', '# reference_p_gauge_pa: 200000',
                    '#  Reference_P_Gauge_Pa :200000'):
        f = tmp_path / 'f.csv'
        f.write_text(f'{comment}\nstroke_m,volume_m3,force_N\n'
                     '-0.02,0.0106,5800\n0,0.01,6000\n0.02,0.0094,6200\n')
        np.testing.assert_allclose(TabulatedBellows.from_csv(f).area_table,
                                   [0.029, 0.03, 0.031], rtol=1e-15)


@pytest.mark.parametrize('text, message', [
    ('stroke_m,volume_m3\n-0.02,0.0106\n\n# a comment\n0, abc \n0.02,0.0094\n',
     " line 5: volume_m3 must be a number, got 'abc'"),
    ('stroke_m,volume_m3,area_m2\n-0.02,0.0106,0.03\n0,0.01,\n0.02,0.0094,0.03\n',
     " line 3: area_m2 must be a number, got ''"),
    ('stroke_m,volume_m3\n-0.02,0.0106,5\n0,0.01\n0.02,0.0094\n',
     ' line 2 must have 2 values (stroke_m,volume_m3), got 3'),
    ('# head\nstroke_m, volume_m3 ,force_N\n-0.02,0.0106,1\n0,0.01\n0.02,0.0094,1\n',
     ' line 4 must have 3 values (stroke_m,volume_m3,force_N), got 2'),
    ('stroke_m,volume_m3,stroke_m\n-0.02,0.0106,1\n0,0.01,1\n0.02,0.0094,1\n',
     ' must name each column once, got stroke_m twice'),
    ('# reference_p_gauge_pa: lots\nstroke_m,volume_m3,force_N\n-0.02,0.0106,1\n0,0.01,1\n'
     '0.02,0.0094,1\n', " reference_p_gauge_pa must be a real number [Pa], got 'lots'"),
    ('# reference_p_gauge_pa: 2e5 at 20:00\nstroke_m,volume_m3,force_N\n-0.02,0.0106,1\n0,0.01,1\n'
     '0.02,0.0094,1\n', " reference_p_gauge_pa must be a real number [Pa], got '2e5 at 20:00'"),
    ('# reference_p_gauge_pa: 0\nstroke_m,volume_m3,force_N\n-0.02,0.0106,1\n0,0.01,1\n'
     '0.02,0.0094,1\n', ' reference_p_gauge_pa must be positive, got 0.0 Pa'),
    ('stroke_m,volume_m3\n0.02,0.0094\n0,0.01\n-0.02,0.0106\n',
     ': stroke table must be strictly increasing, got 0.0 m after 0.02 m'),
    ('stroke_m,volume_m3\n-0.02,0.0106\n0,nan\n0.02,0.0094\n',
     ': volume table must be finite, got nan m^3'),
    ('stroke_m,volume_m3,force_N\n-0.02,0.0106,1\n0,0.01,-1\n0.02,0.0094,1\n',
     ': area table must be positive and finite, got -5e-06 m^2'),
    ('', ' must have a stroke_m column, got columns []'),
])
def test_bad_csv_content_is_refused_naming_the_file_line_and_column(tmp_path, text, message):
    """Every refusal of a table's content names the file, and the line and column of a bad cell
    (line numbers count the comment and blank lines)."""
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    # the force_N table given its reference pressure (2e5 Pa): -1 N is an area of -5e-6 m^2
    args = (2e5,) if 'force_N' in text and '#' not in text else ()
    assert _message(TabulatedBellows.from_csv, path, *args) == f'table {str(path)!r}{message}'
