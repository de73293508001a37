"""Every load refusal names the parameter, the value and the unit, in full; make_load passes
every parameter through (t0 of every kind, the base form's damping and defaults); every load
returns a float for a float time and an array of floats for an array."""

import math

import numpy as np
import pytest

from airspring_core.loads import (
    BaseExcitation, ProfileLoad, RampLoad, SineLoad, StepLoad, make_load, read_csv_columns)

T3 = np.array([0.0, 1.0, 2.0])


def _message(call, *args, **kwargs):
    with pytest.raises(ValueError) as err:
        call(*args, **kwargs)
    return str(err.value)


@pytest.mark.parametrize('call, message', [
    (lambda: StepLoad('a'), "force must be a real number [N], got 'a'"),
    (lambda: StepLoad(1.0, math.inf), 't0 must be finite, got inf s'),
    (lambda: RampLoad(math.nan, 1.0), 'force must be finite, got nan N'),
    (lambda: RampLoad(1.0, 0.0), 'rise_time must be positive, got 0.0 s'),
    (lambda: RampLoad(1.0, 1.0, 'x'), "t0 must be a real number [s], got 'x'"),
    (lambda: SineLoad(math.inf, 1.0), 'amplitude must be finite, got inf N'),
    (lambda: SineLoad(1.0, -2.0), 'frequency must be positive, got -2.0 Hz'),
    (lambda: SineLoad(1.0, 1.0, math.nan), 't0 must be finite, got nan s'),
    (lambda: ProfileLoad([0.0, 1.0], [0.0, 1.0], t0=math.inf), 't0 must be finite, got inf s'),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0]),
     "mass [kg] is required for base form 'relative'"),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], mass=0.0), 'mass must be positive, got 0.0 kg'),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], form='absolute'),
     "stiffness [N/m] is required for base form 'absolute'"),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], form='absolute', stiffness=-1.0),
     'stiffness must be positive, got -1.0 N/m'),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], mass=1.0, damping=-1.0),
     'damping must be non-negative, got -1.0 N s/m'),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], mass=1.0, t0=math.inf),
     't0 must be finite, got inf s'),
    (lambda: BaseExcitation(T3, [0.0, 0.0, 0.0], mass=1.0, form='road'),
     "form must be one of ('relative', 'absolute'), got 'road'"),
])
def test_load_refusals_in_full(call, message):
    assert _message(call) == message


@pytest.mark.parametrize('cls, name, unit, rows', [
    (ProfileLoad, 'force_N', 'N', 2), (BaseExcitation, 'displacement_m', 'm', 3)])
def test_sample_refusals_name_the_column_the_row_and_the_unit(cls, name, unit, rows):
    kw = {'mass': 1.0} if cls is BaseExcitation else {}
    ok = np.arange(float(rows))
    assert _message(cls, ok[:-1], ok[:-1] * 0, **kw) == f'{name} needs at least {rows} rows, ' \
                                                        f'got {rows - 1}'
    assert _message(cls, ok, ok[:-1], **kw) == (
        f'{name}: time_s and values must be 1-D of equal length, got shapes ({rows},) and '
        f'({rows - 1},)')
    assert _message(cls, ok.reshape(1, -1), ok.reshape(1, -1), **kw).startswith(
        f'{name}: time_s and values must be 1-D')
    bad = ok.copy()
    bad[1] = math.nan
    assert _message(cls, bad, ok, **kw) == 'time_s must be finite, got nan s at row 1'
    assert _message(cls, ok, bad, **kw) == f'{name} must be finite, got nan {unit} at row 1'
    back = ok.copy()
    back[-1] = back[-2]
    assert _message(cls, back, ok, **kw) == (
        f'time_s must be strictly increasing, got {float(back[-1])!r} s after '
        f'{float(back[-2])!r} s at row {rows - 1}')
    load = cls(ok.copy(), ok.copy(), **kw)
    for samples in (load.time, getattr(load, 'force', getattr(load, 'displacement', None))):
        with pytest.raises(ValueError, match='read-only'):
            samples[0] = 5.0        # the samples are frozen with the load


def test_csv_refusals(tmp_path):
    missing = tmp_path / 'none.csv'
    assert _message(read_csv_columns, missing, ('time_s',)) == (
        f"profile cannot be read: {str(missing)!r} (No such file or directory)")
    empty = tmp_path / 'empty.csv'
    empty.write_text('# only a comment\n\n')
    assert _message(read_csv_columns, empty, ('time_s',)) == f'profile {str(empty)!r} is empty'
    f = tmp_path / 'p.csv'
    f.write_text('time_s, force_N\n0, 1\n#skip,me\n\n1, x\n')
    assert _message(read_csv_columns, f, ('time_s', 'speed')) == (
        f"profile {str(f)!r} lacks column(s) ['speed']; header is ['time_s', 'force_N']")
    assert _message(read_csv_columns, f, ('time_s', 'force_N')) == (
        f"profile {str(f)!r} line 5: not numbers: ['1', ' x']")
    short = tmp_path / 's.csv'
    short.write_text('time_s,force_N\n0,1\n1\n')
    assert _message(read_csv_columns, short, ('force_N',)) == (
        f"profile {str(short)!r} line 3: not numbers: ['1']")
    nan = tmp_path / 'n.csv'
    nan.write_text('time_s,force_N\n# c\n0,1\n\n1,nan\n')
    assert _message(read_csv_columns, nan, ('time_s', 'force_N')) == (
        f"profile {str(nan)!r} line 5: force_N must be finite, got nan")
    good = tmp_path / 'g.csv'
    good.write_text('force_N,time_s\n5,0\n  # indented comment\n7,2\n')
    t, force = read_csv_columns(good, ('time_s', 'force_N'))
    assert t.tolist() == [0.0, 2.0] and force.tolist() == [5.0, 7.0]


def _csv(tmp_path, header, rows):
    p = tmp_path / f'{header[1]}.csv'
    p.write_text('\n'.join([','.join(header)] + [f'{a},{b}' for a, b in rows]) + '\n')
    return str(p)


def test_make_load_passes_t0_and_every_parameter(tmp_path):
    assert make_load({'load': 'step', 'force': 5.0, 't0': 1.0})(0.999) == 0.0
    assert make_load({'load': 'step', 'force': 5.0, 't0': 1.0})(1.0) == 5.0
    ramp = make_load({'load': 'ramp', 'force': 8.0, 'rise_time': 2.0, 't0': 1.0})
    assert (ramp(1.0), ramp(2.0), ramp(3.0)) == (0.0, 4.0, 8.0)
    sine = make_load({'load': 'sine', 'force': 2.0, 'frequency': 0.25, 't0': 1.0})
    assert sine(0.5) == 0.0 and sine(2.0) == pytest.approx(2.0, rel=1e-15)
    profile = make_load({'load': 'profile', 'profile': _csv(tmp_path, ('time_s', 'force_N'),
                                                            [(0, 0), (1, 10)]), 't0': 1.0})
    assert (profile(1.0), profile(1.5), profile(9.0)) == (0.0, 5.0, 10.0)
    road = _csv(tmp_path, ('time_s', 'displacement_m'), [(0, 0), (1, 1), (2, 4), (3, 9)])
    rel = make_load({'load': 'base', 'profile': road, 'mass': 3.0, 't0': 1.0})
    assert rel.form == 'relative' and rel.damping == 0.0 and rel.t0 == 1.0
    assert rel(2.5) == pytest.approx(3.0 * 2.0, rel=1e-12)     # M U0'' of U0 = t^2
    ab = make_load({'load': 'base', 'profile': road, 'base_form': 'absolute',
                    'stiffness': 10.0, 'damping': 2.0})
    # U0 = t^2 sampled: at t = 1.5, U0 interpolates 2.5, U0' = 3 (exact for a quadratic)
    assert ab(1.5) == pytest.approx(10.0 * 2.5 + 2.0 * 3.0, rel=1e-12)
    assert ab.mass is None and ab.stiffness == 10.0


@pytest.mark.parametrize('params, message', [
    ({}, "load must be one of ('step', 'ramp', 'sine', 'profile', 'base'), got None"),
    ({'load': 'step'}, "force [N] is required for load 'step'"),
    ({'load': 'ramp', 'force': 1.0}, "rise_time [s] is required for load 'ramp'"),
    ({'load': 'ramp', 'rise_time': 1.0}, "force [N] is required for load 'ramp'"),
    ({'load': 'sine', 'force': 1.0, 'frequency': None},
     "frequency [Hz] is required for load 'sine'"),
    ({'load': 'sine', 'frequency': 1.0}, "force [N] is required for load 'sine'"),
    ({'load': 'profile'}, "profile [CSV path] is required for load 'profile'"),
    ({'load': 'base'}, "profile [CSV path] is required for load 'base'"),
])
def test_make_load_refusals_in_full(params, message):
    assert _message(make_load, params) == message


def test_every_load_gives_float_for_float_and_float_arrays_for_arrays():
    base = BaseExcitation(T3, [0.0, 1.0, 4.0], mass=2.0)
    loads = [StepLoad(1.0), RampLoad(2.0, 1.0), SineLoad(1.0, 1.0),
             ProfileLoad([0.0, 2.0], [0.0, 4.0]), base,
             BaseExcitation(T3, [0.0, 1.0, 4.0], form='absolute', stiffness=3.0, damping=1.0)]
    calls = [*loads, base.displacement_at, base.velocity_at, base.acceleration_at]
    for f in calls:
        assert type(f(1)) is float and type(f(np.float64(0.5))) is float
        out = f(np.array([0, 1, 2]))          # integer times: float arithmetic all the same
        assert isinstance(out, np.ndarray) and out.dtype == float and out.shape == (3,)
        assert out[1] == f(1.0)
    # the integer 1 is a time, not a truth value: the ramp is half-way at t = 0.5 s
    assert RampLoad(2.0, 1.0)(np.array([0, 1]) / 2).tolist() == [0.0, 1.0]
    # the road is at rest outside its record: U0 held, U0' = U0'' = 0
    assert base.displacement_at(-1.0) == 0.0 and base.displacement_at(9.0) == 4.0
    assert base.velocity_at(-1.0) == 0.0 and base.velocity_at(9.0) == 0.0
    assert base.acceleration_at(-1.0) == 0.0 and base.acceleration_at(9.0) == 0.0
    assert base.velocity_at(1.0) == pytest.approx(2.0, rel=1e-12)
    assert base.acceleration_at(1.0) == pytest.approx(2.0, rel=1e-12)


def test_samples_are_stored_as_float_arrays():
    profile = ProfileLoad([0, 1], [0, 3])
    assert profile.time.dtype == float and profile.force.dtype == float
    base = BaseExcitation([0, 1, 2], [0, 1, 4], mass=1)
    assert base.time.dtype == float and base.displacement.dtype == float
    assert type(base.mass) is float
    assert profile(0.5) == 1.5 and base.displacement_at(1.5) == 2.5


def test_constructors_store_floats():
    for load, fields in ((StepLoad(5, 1), ('force', 't0')),
                         (RampLoad(8, 2, 1), ('force', 'rise_time', 't0')),
                         (SineLoad(3, 2, 1), ('amplitude', 'frequency', 't0')),
                         (ProfileLoad([0, 1], [0, 1], t0=1), ('t0',)),
                         (BaseExcitation(T3, [0, 1, 2], mass=2, damping=1, t0=1),
                          ('mass', 'damping', 't0')),
                         (BaseExcitation(T3, [0, 1, 2], form='absolute', stiffness=3),
                          ('stiffness',))):
        for name in fields:
            assert type(getattr(load, name)) is float, (load, name)


def test_a_shifted_road_moving_from_its_start():
    """U0 = t on [0, 2] s, shifted by t0 = 1 s (so it runs from 1 s to 3 s); the
    velocity is 1 m/s inside the record and 0 outside it, on both sides."""
    base = BaseExcitation(T3, [0.0, 1.0, 2.0], mass=1.0, t0=1.0)
    assert base.displacement_at(2.0) == 1.0 and base.displacement_at(0.5) == 0.0
    assert base.velocity_at(2.0) == pytest.approx(1.0, rel=1e-12)
    assert base.velocity_at(0.5) == 0.0 and base.velocity_at(3.5) == 0.0
    assert base.acceleration_at(0.5) == 0.0 and base.acceleration_at(3.5) == 0.0
    absolute = BaseExcitation(T3, [0.0, 1.0, 2.0], form='absolute', stiffness=10.0,
                              damping=2.0, t0=1.0)
    assert absolute(2.0) == pytest.approx(10.0 * 1.0 + 2.0 * 1.0, rel=1e-12)
    assert absolute(0.5) == 0.0


def test_road_derivatives_of_a_sampled_sine():
    """U0 = sin(t) sampled every 10 ms: U0' by second-order differences is within 4e-5 of
    cos(t) everywhere, ends included (measured 3.3e-5 at t = 0); U0'' within 2e-5 of -sin(t)
    inside the record (measured 1.6e-5), and within 1e-2 at its ends, where the difference of a
    one-sided difference is first order (measured 7.5e-3 and 4.1e-3)."""
    t = np.linspace(0.0, 1.0, 101)
    base = BaseExcitation(t, np.sin(t), mass=1.0)
    for x in (0.0, 0.5, 1.0):
        assert abs(base.velocity_at(x) - math.cos(x)) < 4e-5, x
    assert abs(base.acceleration_at(0.5) + math.sin(0.5)) < 2e-5
    for x in (0.0, 1.0):
        assert abs(base.acceleration_at(x) + math.sin(x)) < 1e-2, x
