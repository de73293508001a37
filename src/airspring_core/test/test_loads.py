'''Tests of the load cases and the make_load factory.'''

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from airspring_core.loads import (
    BaseExcitation, ProfileLoad, RampLoad, SineLoad, StepLoad, make_load)


def write_csv(path, header, rows):
    lines = [','.join(header)] + [','.join(repr(float(x)) for x in row) for row in rows]
    path.write_text('\n'.join(lines) + '\n')
    return path


def test_step_load():
    load = StepLoad(2720.0, t0=0.1)
    assert load(0.0999) == 0.0
    assert load(0.1) == 2720.0
    assert load(5.0) == 2720.0
    assert isinstance(load(0.2), float)
    assert_array_equal(load(np.array([0.0, 0.1, 1.0])), [0.0, 2720.0, 2720.0])


def test_ramp_load():
    load = RampLoad(1500.0, rise_time=0.02, t0=0.01)
    assert_allclose(load(np.array([0.0, 0.01, 0.02, 0.025, 0.03, 1.0])),
                    [0.0, 0.0, 750.0, 1125.0, 1500.0, 1500.0], rtol=1e-12)


def test_sine_load():
    load = SineLoad(100.0, frequency=2.0, t0=0.5)
    assert load(0.4) == 0.0
    assert load(0.5) == 0.0
    assert_allclose(load(0.5 + 0.125), 100.0, rtol=1e-12)          # quarter period
    assert_allclose(load(0.5 + 0.375), -100.0, rtol=1e-12)
    t = np.linspace(0.5, 1.5, 7)
    assert_allclose(load(t), 100.0 * np.sin(4.0 * np.pi * (t - 0.5)), atol=1e-12)


def test_profile_from_csv(tmp_path):
    path = write_csv(tmp_path / 'p.csv', ['time_s', 'force_N'],
                     [(0.0, 0.0), (0.1, 1000.0), (0.3, 500.0)])
    load = ProfileLoad.from_csv(path)
    assert_allclose(load(np.array([-1.0, 0.05, 0.1, 0.2, 0.3, 9.0])),
                    [0.0, 500.0, 1000.0, 750.0, 500.0, 500.0], rtol=1e-12)
    assert_allclose(ProfileLoad.from_csv(path, t0=1.0)(1.05), 500.0, rtol=1e-12)


def test_profile_columns_in_any_order_and_comments(tmp_path):
    path = tmp_path / 'p.csv'
    path.write_text('# recorded 2018\nforce_N, time_s\n10,0\n\n30,2\n')
    assert_allclose(ProfileLoad.from_csv(path)(1.0), 20.0)


@pytest.mark.parametrize('rows, message', [
    ([(0.0, 0.0), (0.2, 1.0), (0.2, 2.0)], 'time_s must be strictly increasing, got 0.2 s '
     'after 0.2 s at row 2'),
    ([(0.0, 0.0), (0.3, 1.0), (0.1, 2.0)], 'time_s must be strictly increasing'),
    ([(0.0, 0.0)], 'at least 2 rows'),
    ([(0.0, 0.0), (0.1, math.nan)], r"p.csv' line 3: force_N must be finite, got nan$"),
    ([(0.0, 0.0), (math.inf, 1.0)], r"p.csv' line 3: time_s must be finite, got inf$"),
])
def test_profile_validation(tmp_path, rows, message):
    path = write_csv(tmp_path / 'p.csv', ['time_s', 'force_N'], rows)
    with pytest.raises(ValueError, match=message):
        ProfileLoad.from_csv(path)


def test_profile_missing_column_and_file(tmp_path):
    path = write_csv(tmp_path / 'p.csv', ['time_s', 'force_kN'], [(0.0, 0.0), (1.0, 1.0)])
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['force_N'\]"):
        ProfileLoad.from_csv(path)
    with pytest.raises(ValueError, match='profile cannot be read'):
        ProfileLoad.from_csv(tmp_path / 'none.csv')


def test_base_relative_is_mass_times_road_acceleration(tmp_path):
    # U0 = A t^2 / 2 with A = 3 m/s^2: F_equiv = M U0'' = 300 N inside the record, 0 outside
    t = np.linspace(0.0, 1.0, 11)
    path = write_csv(tmp_path / 'road.csv', ['time_s', 'displacement_m'],
                     np.column_stack([t, 1.5 * t ** 2]))
    load = BaseExcitation.from_csv(path, mass=100.0)
    assert_allclose(load(np.array([0.0, 0.25, 0.5, 1.0])), 300.0, rtol=1e-9)
    assert load(1.5) == 0.0
    assert_allclose(load.velocity_at(0.5), 1.5, rtol=1e-12)


def test_base_absolute_is_equation_20(tmp_path):
    # U0 = 0.02 t (2 cm/s): F_equiv = K U0 + C U0' (Eq. 20)
    t = np.linspace(0.0, 1.0, 5)
    path = write_csv(tmp_path / 'road.csv', ['time_s', 'displacement_m'],
                     np.column_stack([t, 0.02 * t]))
    load = BaseExcitation.from_csv(path, stiffness=31.2e3, damping=2250.0, form='absolute')
    assert_allclose(load(0.5), 31.2e3 * 0.01 + 2250.0 * 0.02, rtol=1e-12)
    assert_allclose(load(2.0), 31.2e3 * 0.02, rtol=1e-12)       # road at rest after the end


@pytest.mark.parametrize('kwargs, message', [
    (dict(), "mass \\[kg\\] is required for base form 'relative'"),
    (dict(form='absolute'), "stiffness \\[N/m\\] is required"),
    (dict(form='sideways', mass=1.0), 'form must be one of'),
    (dict(mass=-2.0), 'mass must be positive, got -2.0 kg'),
])
def test_base_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BaseExcitation([0.0, 1.0, 2.0], [0.0, 0.0, 0.0], **kwargs)


@pytest.mark.parametrize('make, message', [
    (lambda: RampLoad(1.0, rise_time=0.0), 'rise_time must be positive, got 0.0 s'),
    (lambda: SineLoad(1.0, frequency=-5.0), 'frequency must be positive, got -5.0 Hz'),
    (lambda: StepLoad(math.inf), 'force must be finite, got inf N'),
    (lambda: StepLoad(1.0, t0='later'), r"t0 must be a real number \[s\], got 'later'"),
])
def test_load_validation(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_make_load_builds_every_case(tmp_path):
    profile = write_csv(tmp_path / 'p.csv', ['time_s', 'force_N'], [(0.0, 0.0), (1.0, 10.0)])
    road = write_csv(tmp_path / 'r.csv', ['time_s', 'displacement_m'],
                     [(0.0, 0.0), (1.0, 0.5), (2.0, 2.0)])
    cases = {
        'step': (dict(force=2720.0, t0=0.0, mass=340.0), 0.5, 2720.0),
        'ramp': (dict(force=1500.0, rise_time=0.1), 0.05, 750.0),
        'sine': (dict(force=10.0, frequency=0.25), 1.0, 10.0),
        'profile': (dict(profile=str(profile)), 0.5, 5.0),
        'base': (dict(profile=str(road), mass=50.0), 1.0, 50.0),   # U0 = t^2 / 2
    }
    for kind, (params, t, expected) in cases.items():
        load = make_load(dict(params, load=kind))
        assert_allclose(load(t), expected, rtol=1e-12, err_msg=kind)


@pytest.mark.parametrize('params, message', [
    (dict(load='impulse'), 'load must be one of'),
    (dict(), 'load must be one of'),
    (dict(load='step'), r"force \[N\] is required for load 'step'"),
    (dict(load='ramp', force=1.0), r"rise_time \[s\] is required"),
    (dict(load='sine', force=1.0), r"frequency \[Hz\] is required"),
    (dict(load='profile'), r"profile \[CSV path\] is required"),
])
def test_make_load_validation(params, message):
    with pytest.raises(ValueError, match=message):
        make_load(params)


def test_a_step_load_of_a_python_float_is_its_value_of_the_numpy_path():
    # (a float time, as the loop asks once a step, skips numpy: the same value and type)
    load = StepLoad(10_000.0, 0.002)
    for t in (-1.0, 0.0, 0.002 - 1e-18, 0.002, math.nextafter(0.002, 1.0), 5.0, math.nan,
              math.inf, -math.inf):
        fast, slow = load(t), load(np.float64(t))
        assert type(fast) is float and type(slow) is float
        assert fast == slow == (10_000.0 if t >= 0.002 else 0.0), t
    assert_array_equal(load(np.array([0.0, 0.002, 1.0])), [0.0, 10_000.0, 10_000.0])
