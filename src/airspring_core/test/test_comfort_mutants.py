"""What the comfort and test-quality figures must be where the first tests did not look
(docs/testing.md, "`comfort` and `schemes.algorithmic_energy`").

* Wk's phase, not only its gain: the weighted record equals the standard's analog filter
  (built here from the ISO 2631-1 / ISO 8041 parameters) integrated in time by scipy's lsim,
  a causal computation independent of the code's frequency-domain product.
* float32 records (a ROS message's float32 fields) give the float64 figures.
* The PSD's frequency axis and a tone's density in the periodogram branch; its refusals.
* Per-corner metrics: the start sample kept, two samples enough, wheel lift at exactly 0 N.
* The energy balance error of one-step records worked out by hand, with static loads and the
  algorithmic term; a central difference under a time-varying load from a moving start.
* The tracking error of two specimens of different spans; a constant command warns nothing.
"""
import math
import re
import types
import warnings

import numpy as np
import pytest
from scipy import signal

from airspring_core.comfort import (EnergyBalance, acceleration_psd, energy_balance,
                                    quality_figures, run_quality, tracking_error,
                                    vehicle_metrics, wk_response, wk_weighted)
from airspring_core.structure import Structure
from airspring_core.structures import quarter_car, sdof


def _wk_analog():
    """Numerator and denominator of Wk(s) from the standard's parameters (ISO 2631-1:1997
    Table A.2 / ISO 8041): band limiting, acceleration-velocity transition, upward step."""
    w = {k: 2.0 * math.pi * f for k, f in
         {'f1': 0.4, 'f2': 100.0, 'f3': 12.5, 'f4': 12.5, 'f5': 2.37, 'f6': 3.35}.items()}
    q1 = q2 = 1.0 / math.sqrt(2.0)
    q4, q5, q6 = 0.63, 0.91, 0.91
    num = np.polymul(np.polymul([1.0, 0.0, 0.0], [w['f2'] ** 2]),
                     np.polymul([1.0 / w['f3'], 1.0], [1.0, w['f5'] / q5, w['f5'] ** 2]))
    den = np.polymul(np.polymul([1.0, w['f1'] / q1, w['f1'] ** 2],
                                [1.0, w['f2'] / q2, w['f2'] ** 2]),
                     np.polymul([1.0 / w['f4'] ** 2, 1.0 / (q4 * w['f4']), 1.0],
                                [1.0, w['f6'] / q6, w['f6'] ** 2]))
    return num, den


def test_wk_weighting_equals_the_standards_analog_filter_in_time_phase_included():
    # Seven tones, each a whole number of periods in 20 s (the FFT product takes the record
    # as one period); an odd number of samples, so irfft must be told the length. lsim
    # starts from rest: after 12 s its slowest pole (0.4 Hz, Q 0.71, decay 1.78 /s) has
    # left 5e-10 of the start.
    n = 199_999
    dt = 20.0 / n
    t = np.arange(n) * dt
    tones = (0.5, 1.5, 2.5, 4.0, 8.0, 12.5, 40.0)
    record = sum(np.sin(2 * math.pi * f * t + 0.3 * i) for i, f in enumerate(tones))
    weighted = wk_weighted(record, dt)
    assert weighted.shape == (n,)
    _, reference, _ = signal.lsim(signal.lti(*_wk_analog()), record, t)
    tail = t >= 12.0
    worst = np.max(np.abs(weighted[tail] - reference[tail]))
    print(f'Wk: frequency-domain weighting against lsim of the analog filter, 7 tones of '
          f'1 m/s^2: worst difference {worst:.2e} m/s^2')
    assert worst < 2e-4  # lsim interpolates its input linearly: (w dt)^2 / 8 = 8e-5 at 40 Hz
    # the gain alone does not see a sign error in a damping term: the phase differs here
    h = wk_response(np.array(tones))
    _, h_ref = signal.freqs(*_wk_analog(), worN=2 * math.pi * np.array(tones))
    np.testing.assert_allclose(np.angle(h), np.angle(h_ref), atol=1e-9)


def test_wk_of_a_float32_record_is_the_float64_figure():
    rng = np.random.default_rng(3)
    record = rng.standard_normal(1000).astype(np.float32)
    f = np.array([0.5, 4.0, 12.5, 80.0], dtype=np.float32)
    h = wk_response(f)
    assert h.dtype == np.complex128
    np.testing.assert_allclose(h, wk_response(f.astype(float)), rtol=1e-14)
    weighted = wk_weighted(record, 1e-3)
    assert weighted.dtype == np.float64
    np.testing.assert_allclose(weighted, wk_weighted(record.astype(float), 1e-3), rtol=1e-12,
                               atol=1e-14)


def test_psd_of_a_float32_record_is_the_float64_figure():
    record = np.random.default_rng(4).standard_normal(5000).astype(np.float32)
    _, p = acceleration_psd(record, 1e-3)
    _, p64 = acceleration_psd(record.astype(float), 1e-3)
    assert p.dtype == np.float64
    np.testing.assert_allclose(p, p64, rtol=1e-12)


def test_psd_periodogram_of_a_tone_on_a_bin():
    # n dt = 1.2 s < one 2 s segment: the periodogram, bins k / (n dt). A tone of amplitude A
    # on bin k has the one-sided density A^2 n dt / 2 there (its variance A^2 / 2 in one bin).
    dt, n, k, amplitude = 1e-3, 1200, 30, 1.5
    t = np.arange(n) * dt
    f, p = acceleration_psd(amplitude * np.sin(2 * math.pi * k / (n * dt) * t), dt)
    np.testing.assert_allclose(f, np.arange(n // 2 + 1) / (n * dt), rtol=1e-12)
    assert p[k] == pytest.approx(amplitude ** 2 * n * dt / 2.0, rel=1e-9)
    assert np.max(np.delete(p, k)) < 1e-20 * p[k] + 1e-24


def test_psd_of_a_record_exactly_one_segment_long_is_its_periodogram():
    # 2000 samples at 1 ms: one 2 s segment; the periodogram sums to the variance exactly for
    # any record, a Hann window (Welch) would not
    x = np.random.default_rng(5).standard_normal(2000)
    f, p = acceleration_psd(x, 1e-3)
    assert f[1] == pytest.approx(0.5)
    assert np.sum(p) * (f[1] - f[0]) == pytest.approx(np.var(x), rel=1e-12)


def test_psd_segment_length_has_a_floor_of_eight_samples():
    # segment 4 ms at 1 ms asks for 4 samples; 8 are taken: 9 samples > 8, Welch with 8-sample
    # segments, bins of 1 / (8 dt) = 125 Hz
    f, _ = acceleration_psd(np.sin(np.arange(9.0)), 1e-3, segment=0.004)
    np.testing.assert_allclose(f, [0.0, 125.0, 250.0, 375.0, 500.0])
    # exactly 8 samples are accepted (the periodogram)
    f, _ = acceleration_psd(np.sin(np.arange(8.0)), 1e-3)
    np.testing.assert_allclose(f, [0.0, 125.0, 250.0, 375.0, 500.0])


@pytest.mark.parametrize('record, shape', [(np.zeros((4, 4)), '(4, 4)'), (np.zeros(7), '(7,)')])
def test_psd_refuses_a_record_not_1d_or_shorter_than_8(record, shape):
    message = ('acceleration must be 1-D with at least 8 samples and dt > 0 s, got shape '
               f'{shape} and dt = 0.001 s')
    with pytest.raises(ValueError, match=re.escape(message) + '$'):
        acceleration_psd(record, 1e-3)


def _quarter_record(wheel):
    """A quarter car on a flat road and a record with the given wheel heights [m] (body at
    rest, body accelerations 1, 2, ... m/s^2), at t = 0, 0.1, 0.2, ... s."""
    v = quarter_car({'tyre_damping': 0.0})
    n = len(wheel)
    u = np.column_stack([np.zeros(n), wheel])
    a = np.column_stack([np.arange(1.0, n + 1.0), np.zeros(n)])
    run = types.SimpleNamespace(t=np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5][:n]), u=u,
                                v=np.zeros((n, 2)), a=a)
    return v, run


def _exactly(static, kt):
    """A wheel height u [m] with static + kt (0 - u) == 0.0 exactly, in floats."""
    u = static / kt
    for _ in range(64):
        rest = static + kt * (0.0 - u)
        if rest == 0.0:
            return u
        u = np.nextafter(u, np.inf if rest > 0.0 else -np.inf)
    raise AssertionError('no float wheel height cancels the static tyre load')


def test_wheel_lift_counts_exactly_zero_contact_force_and_no_more():
    v, _ = _quarter_record([0.0])
    static, kt = float(v.static_tyre_load[0]), float(v.tyre_stiffness[0])
    zero = _exactly(static, kt)
    # contact force: static, 0 N exactly, 0.5 N, 3 x static (compressed), -100 N (lifted)
    wheel = [0.0, zero, (static - 0.5) / kt, -2.0 * static / kt, (static + 100.0) / kt]
    v, run = _quarter_record(wheel)
    total = static + v.tyre_load(run.t, run.u, run.v)[:, 0]
    assert total[1] == 0.0 and 0.0 < total[2] <= 1.0 and total[3] > 0.0 and total[4] < 0.0
    m = vehicle_metrics(v, run)
    assert m['wheel_lift_fraction']['corner'] == pytest.approx(2.0 / 5.0, abs=1e-15)


def test_metrics_keep_the_start_sample_and_need_two():
    v, run = _quarter_record([0.0, 0.001, 0.002, 0.003, 0.004, 0.005])
    # start on a sample: it is kept (body accelerations 3, 4, 5, 6 m/s^2)
    m = vehicle_metrics(v, run, start=0.2)
    assert m['body_acceleration_rms'] == pytest.approx(math.sqrt((9 + 16 + 25 + 36) / 4),
                                                       rel=1e-15)
    assert m['suspension_travel_peak']['corner'] == pytest.approx(0.005, rel=1e-15)
    # two samples are enough (5, 6 m/s^2)
    m = vehicle_metrics(v, run, start=0.4)
    assert m['body_acceleration_rms'] == pytest.approx(math.sqrt((25 + 36) / 2), rel=1e-15)
    with pytest.raises(ValueError, match=r'^start must leave at least 2 samples, got 0\.45 s$'):
        vehicle_metrics(v, run, start=0.45)


# One-step records worked out by hand from the definition (comfort.EnergyBalance): error =
# (W_in - dT - D - dE_K - W_r) / max |W_in|, the static loads taken from f and r, the
# algorithmic term c a' M a / 2 in the stored energy. Constant loads, v = 0 at both ends.
#
# One DOF: m = 2 kg, f = 3 N, r = 1 N, static 2 N, u 0 -> 1 m, a 0 -> 1 m/s^2.
#   W_in = (3 - 2) 1 = 1 J, W_r = (1 - 2) 1 = -1 J, algorithmic c 2 1 / 2 = c J
#   c = 0: error = (1 + 1) / 1 = 2;  c = 1 s^2: (1 - 1 + 1) / 1 = 1
#   (the static loads ignored, c = 0: (3 - 1) / 3 = 2/3: they cancel in the residual, not
#   in the scale)
# Two DOFs, two specimens, L = I: M = diag(2, 1) kg, f = (3, 5) N, r = (1, 4) N, static
# (2, 3) N, u 0 -> (1, 2) m, a 0 -> (1, 1) m/s^2.
#   W_in = 1 + 2 2 = 5 J, W_r = -1 + 1 2 = 1 J, algorithmic c (2 + 1) / 2 = 1.5 c J
#   c = 0: error = (5 - 1) / 5 = 0.8;  c = 1 s^2: (5 - 1.5 - 1) / 5 = 0.5
ONE = {'structure': lambda: sdof({'mass': 2.0}, lambda t: 3.0), 'static': [2.0],
       'r': ([1.0], [1.0]), 'u': ([0.0], [1.0]), 'a': ([0.0], [1.0]),
       'error': {0.0: 2.0, 1.0: 1.0}}
TWO = {'structure': lambda: Structure(mass=np.diag([2.0, 1.0]), damping=np.zeros((2, 2)),
                                      stiffness=np.zeros((2, 2)), coupling=np.eye(2),
                                      load=lambda t: np.array([3.0, 5.0]), dofs=('a', 'b'),
                                      specimens=('p', 'q'), name='two'),
       'static': [2.0, 3.0], 'r': ([1.0, 4.0], [1.0, 4.0]), 'u': ([0.0, 0.0], [1.0, 2.0]),
       'a': ([0.0, 0.0], [1.0, 1.0]), 'error': {0.0: 0.8, 1.0: 0.5}}


def _record(case):
    n = len(case['u'][0])
    return types.SimpleNamespace(
        t=np.array([0.0, 0.01]), u=np.array(case['u']), v=np.zeros((2, n)),
        a=np.array(case['a']), r=np.array(case['r']), command=np.array(case['u']),
        measured=np.array(case['u']))


@pytest.mark.parametrize('case', [ONE, TWO], ids=['one DOF', 'two DOFs'])
@pytest.mark.parametrize('c', [0.0, 1.0])
def test_energy_error_of_a_one_step_record_by_hand(case, c):
    s = case['structure']()
    run = _record(case)
    expected = case['error'][c]
    error = energy_balance(s, run, case['static'], algorithmic=c)
    np.testing.assert_allclose(error, [0.0, expected], rtol=1e-15)
    q = run_quality(s, run, case['static'], algorithmic=c)
    assert q['energy_error_peak'] == pytest.approx(expected, rel=1e-15)
    assert q['energy_error_nrms'] == pytest.approx(expected / math.sqrt(2.0), rel=1e-15)
    b = EnergyBalance(s, 0.0, case['u'][0], [0.0] * len(case['u'][0]), case['r'][0],
                      case['static'], a0=case['a'][0], algorithmic=c)
    assert b.error == 0.0 and b.scale == 0.0  # nothing put in yet
    assert b.add(0.01, case['u'][1], [0.0] * len(case['u'][1]), case['r'][1],
                 a=case['a'][1]) == pytest.approx(expected, rel=1e-15)


def test_energy_balance_takes_columns_of_values():
    # (n, 1) and (k, 1) columns are the vectors they hold (as the scalar path's reshape)
    s = TWO['structure']()
    b = EnergyBalance(s, 0.0, np.zeros((2, 1)), np.zeros((2, 1)), np.array([[1.0], [4.0]]),
                      TWO['static'], a0=np.zeros((2, 1)), algorithmic=1.0)
    error = b.add(0.01, np.array([[1.0], [2.0]]), np.zeros((2, 1)), np.array([[1.0], [4.0]]),
                  a=np.ones((2, 1)))
    assert error == pytest.approx(0.5, rel=1e-15)


def test_energy_balance_of_one_dof_refuses_two_values():
    s = ONE['structure']()
    b = EnergyBalance(s, 0.0, [0.0], [0.0], [1.0], ONE['static'])
    with pytest.raises(ValueError, match=re.escape('cannot reshape array of size 2 into shape '
                                                   '(1,)')):
        b.add(0.01, np.array([1.0, 2.0]), [0.0], [1.0])


def test_energy_balance_messages_name_the_missing_accelerations():
    s = ONE['structure']()
    with pytest.raises(ValueError, match='^' + re.escape(
            'EnergyBalance: algorithmic = -2.5e-07 s^2 needs the accelerations a0 [m/s^2]')
            + '$'):
        EnergyBalance(s, 0.0, [0.0], [0.0], [0.0], algorithmic=-2.5e-7)
    b = EnergyBalance(s, 0.0, [0.0], [0.0], [0.0], a0=[0.0], algorithmic=-2.5e-7)
    with pytest.raises(ValueError, match='^' + re.escape(
            'EnergyBalance.add: the accelerations a [m/s^2] are needed (algorithmic = '
            '-2.5e-07 s^2)') + '$'):
        b.add(0.01, [0.0], [0.0], [0.0])


def _central_difference(m, k, load, dt, n, u0, v0):
    """A central difference (beta = 0, gamma = 1/2) written out by hand on one mass with a
    linear spring: t, u, v, a, r (n+1,)."""
    t = np.arange(n + 1) * dt
    u, v, a = [u0], [v0], [(load(0.0) - k * u0) / m]
    for i in range(1, n + 1):
        u.append(u[-1] + dt * v[-1] + 0.5 * dt * dt * a[-1])
        a.append((load(t[i]) - k * u[-1]) / m)
        v.append(v[-1] + 0.5 * dt * (a[-2] + a[-1]))
    u = np.array(u)
    return t, u, np.array(v), np.array(a), k * u


def test_central_difference_from_a_moving_start_under_a_varying_load_balances():
    # c = -dt^2/4 closes the central difference's balance to round-off with any load; from
    # u0, v0 != 0 and f(t) = 1000 + 600 sin(40 t) N every initial value counts
    m, k, dt = 50.0, 31200.0, 1e-3
    load = lambda t: 1000.0 + 600.0 * math.sin(40.0 * t)  # noqa: E731
    t, u, v, a, r = _central_difference(m, k, load, dt, 400, 0.01, 0.2)
    s = sdof({'mass': m}, load)
    run = types.SimpleNamespace(t=t, u=u, v=v, a=a, r=r, command=u[:, None],
                                measured=u[:, None])
    c = -0.25 * dt * dt
    balanced = energy_balance(s, run, algorithmic=c)
    plain = energy_balance(s, run)
    print(f'central difference, varying load: energy error peak {np.max(np.abs(balanced)):.1e}'
          f' with c = -dt^2/4, {np.max(np.abs(plain)):.1e} without')
    assert np.max(np.abs(balanced)) < 1e-12
    assert np.max(np.abs(plain)) > 1e-6
    q = run_quality(s, run, algorithmic=c)
    assert q['energy_error_peak'] < 1e-12
    assert q['energy_error_peak'] == pytest.approx(np.max(np.abs(balanced)), rel=1e-12)


def test_tracking_error_per_specimen_over_its_own_span():
    # a constant 0.25 m miss; spans 2 m and 8 m: NRMS 0.125 and 0.03125, peak 0.25 m
    command = np.array([[0.0, 0.0], [1.0, 4.0], [2.0, 8.0], [1.0, 4.0]])
    q = quality_figures([0.0, 0.5, -1.0, 0.5], command, command - 0.25, ['p', 'q'])
    assert q['tracking_error_nrms'] == {'p': 0.125, 'q': 0.03125}
    assert q['tracking_error_peak'] == {'p': 0.25, 'q': 0.25}
    assert q['energy_error_peak'] == 1.0
    assert q['energy_error_nrms'] == pytest.approx(math.sqrt(1.5 / 4.0), rel=1e-15)


@pytest.mark.parametrize('miss', [0.0, 0.1])
def test_tracking_error_of_a_constant_command_is_zero_and_silent(miss):
    command = np.full((3, 1), 0.05)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        q = tracking_error(command, command - miss, ['x'])
    assert q == {'nrms': {'x': 0.0}, 'peak': {'x': pytest.approx(miss, rel=1e-12)}}


def test_float32_records_give_the_float64_figures():
    # A record read as float32 (a message's float32 fields) gives the figures of its values
    # in float64: every input is cast before any arithmetic (a float32 span, residual or
    # sum of squares would round at 1e-7)
    rng = np.random.default_rng(6)
    command = rng.standard_normal((50, 2)).astype(np.float32)
    measured = (command + 1e-3 * rng.standard_normal((50, 2))).astype(np.float32)
    energy = rng.standard_normal(50).astype(np.float32)
    q32 = quality_figures(energy, command, measured, ['p', 'q'])
    q64 = quality_figures(energy.astype(float), command.astype(float), measured.astype(float),
                          ['p', 'q'])
    for key in ('energy_error_nrms', 'energy_error_peak'):
        assert q32[key] == pytest.approx(q64[key], rel=1e-14)
    for key in ('tracking_error_nrms', 'tracking_error_peak'):
        for name in ('p', 'q'):
            assert q32[key][name] == pytest.approx(q64[key][name], rel=1e-14)
    # the balance's array path: u, v, r of two damped DOFs and two specimens, no static loads
    s = Structure(mass=np.diag([2.0, 1.0]), damping=np.diag([30.0, 10.0]),
                  stiffness=np.diag([100.0, 50.0]), coupling=np.eye(2),
                  load=lambda t: np.array([3.0, 5.0]), dofs=('a', 'b'), specimens=('p', 'q'),
                  name='two, damped')
    u, v, r = (np.array(x, dtype=np.float32) for x in ([[0.1, 3.7], [7.3, 0.013]],
                                                       [[0.3, 2.9], [5.1, 0.071]],
                                                       [[1.7, 0.37], [0.019, 9.1]]))
    for x in (u, v, r):  # values whose float32 sums and differences round
        assert np.all(x[1] + x[0] != x[1].astype(float) + x[0].astype(float))
        assert np.all(x[1] - x[0] != x[1].astype(float) - x[0].astype(float))

    def one_step(cast):
        b = EnergyBalance(s, 0.0, cast(u[0]), cast(v[0]), cast(r[0]))
        return b.add(0.01, cast(u[1]), cast(v[1]), cast(r[1]))
    assert one_step(lambda x: x) == pytest.approx(one_step(lambda x: x.astype(float)),
                                                  rel=1e-14)
    # a float32 time record: the load is evaluated at the float64 times
    m, k, dt = 50.0, 31200.0, 1e-3
    load = lambda t: 1000.0 + 600.0 * math.sin(40.0 * t)  # noqa: E731
    t, u, v, a, r = _central_difference(m, k, load, dt, 400, 0.01, 0.2)
    t32 = t.astype(np.float32)
    error32 = energy_balance(sdof({'mass': m}, load),
                             types.SimpleNamespace(t=t32, u=u, v=v, a=a, r=r))
    error64 = energy_balance(sdof({'mass': m}, load),
                             types.SimpleNamespace(t=t32.astype(float), u=u, v=v, a=a, r=r))
    np.testing.assert_allclose(error32, error64, rtol=1e-14, atol=1e-18)
