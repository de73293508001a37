"""Road inputs: the ISO 8608 generator's PSD, the bump, the profile file, the wheel delays."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from airspring_core.roads import ISO8608_N0, iso8608_psd, make_road
from airspring_core.structures import full_car


def test_iso8608_class_means_are_the_standards():
    # Gd(n0) = 16 * 4^k 1e-6 m^3: A 16e-6, B 64e-6, C 256e-6 ... H 262144e-6
    values = [iso8608_psd(ISO8608_N0, c) for c in 'ABCDEFGH']
    np.testing.assert_allclose(values, [16e-6 * 4 ** k for k in range(8)], rtol=1e-15)
    assert iso8608_psd(1.0, 'A') == pytest.approx(16e-6 * 0.01, rel=1e-15)   # w = 2


@pytest.mark.parametrize('road_class, seed', [('A', 7), ('C', 8), ('H', 9)])
def test_generated_profile_has_the_class_psd_in_every_third_octave_band(road_class, seed):
    # Welch (Hann, 500 m segments) on an 8 km realisation, third-octave bands 0.044-2.8
    length, n_min, n_max, dx = 8000.0, 0.011, 2.83, 0.05
    road = make_road({'road': 'iso8608', 'road_class': road_class, 'seed': seed,
                      'road_length': length, 'road_n_min': n_min, 'road_n_max': n_max})
    x = np.arange(0.0, length, dx)
    h, _ = road.elevation(0, x)
    n, g = welch(h, fs=1.0 / dx, window='hann', nperseg=int(500.0 / dx))
    worst = 0.0
    centres = 10.0 ** (np.arange(-12, 5) / 10.0)          # third-octave centres [cycles/m]
    for centre in centres:
        lo, hi = centre / 2 ** (1 / 6), centre * 2 ** (1 / 6)
        if lo < 4.0 * n_min or hi > n_max:
            continue
        band = (n >= lo) & (n < hi)
        measured = np.trapezoid(g[band], n[band])
        grid = np.linspace(n[band][0], n[band][-1], 2001)
        expected = np.trapezoid(iso8608_psd(grid, road_class), grid)
        worst = max(worst, abs(measured / expected - 1.0))
    print(f'class {road_class} seed {seed}: worst third-octave band PSD error {worst:.2%}')
    assert worst < 0.10


def test_left_and_right_tracks_are_independent_and_the_seed_repeats():
    params = {'road': 'iso8608', 'road_class': 'B', 'seed': 3, 'road_length': 2000.0}
    x = np.arange(0.0, 2000.0, 0.1)
    left, _ = make_road(params).elevation(0, x)
    right, _ = make_road(params).elevation(1, x)
    again, _ = make_road(params).elevation(0, x)
    other, _ = make_road(dict(params, seed=4)).elevation(0, x)
    assert np.array_equal(left, again)
    assert abs(np.corrcoef(left, right)[0, 1]) < 0.2
    assert abs(np.corrcoef(left, other)[0, 1]) < 0.2
    # variance: Parseval on the generated harmonics n_i = i / L (sum of Gd(n_i) / L), and
    # close to the integral of Gd over the band (the sum's steps at the steep low end)
    n = np.arange(1, 2.83 * 2000.0 + 1) / 2000.0
    n = n[(n >= 0.011) & (n <= 2.83)]
    assert np.var(left) == pytest.approx(np.sum(iso8608_psd(n, 'B')) / 2000.0, rel=1e-3)
    grid = np.linspace(0.011, 2.83, 20001)
    assert np.var(left) == pytest.approx(np.trapezoid(iso8608_psd(grid, 'B'), grid), rel=0.03)


def test_slope_is_the_derivative_of_the_elevation():
    road = make_road({'road': 'iso8608', 'road_class': 'D', 'seed': 1})
    x = np.linspace(10.0, 20.0, 2001)
    h, slope = road.elevation(0, x)
    np.testing.assert_allclose(slope[1:-1], np.gradient(h, x)[1:-1], rtol=0,
                               atol=2e-3 * np.max(np.abs(slope)))


def test_cosine_bump_height_length_and_rear_delay():
    car = full_car({'road': 'bump', 'bump_height': 0.04, 'bump_length': 0.5,
                    'bump_start': 3.0, 'speed': 10.0, 'cg_to_front_axle': 1.2,
                    'cg_to_rear_axle': 1.5})
    # front wheels (lead = wheelbase 2.7 m) reach the bump top at x = 3.25 m
    t_front = (3.25 - 2.7) / 10.0
    z, zdot = car.road_input(t_front)
    np.testing.assert_allclose(z, [0.04, 0.04, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(zdot, 0.0, atol=1e-12)
    z_rear, _ = car.road_input(t_front + 2.7 / 10.0)          # rear follows by wheelbase/speed
    np.testing.assert_allclose(z_rear, [0.0, 0.0, 0.04, 0.04], atol=1e-15)
    z_half, zdot_half = car.road_input((3.125 - 2.7) / 10.0)
    assert z_half[0] == pytest.approx(0.02, rel=1e-12)
    assert zdot_half[0] == pytest.approx(0.02 * 2.0 * math.pi / 0.5 * 10.0, rel=1e-12)


@pytest.mark.parametrize('kind', ['bump', 'sine', 'flat', 'iso8608'])
def test_wheel_input_is_each_wheel_s_track_elevation_bit_for_bit(kind):
    road = make_road({'road': kind, 'bump_start': 3.0, 'bump_length': 0.5, 'speed': 10.0,
                      'road_frequency': 2.0, 'road_amplitude': 0.01})
    tracks, leads = [0, 1, 0, 1], np.array([2.7, 2.7, 0.0, 0.0])
    for t in np.linspace(0.0, 1.0, 101):
        z, zdot = road.wheel_input(t, tracks, leads)
        for j, track in enumerate(tracks):
            h, slope = road.elevation(track, np.array([10.0 * t + leads[j]]))
            assert z[j] == h[0] and zdot[j] == 10.0 * slope[0]
    with pytest.raises(ValueError, match=r"^road: a wheel's track must be 0 \(left\) or 1 "
                                         r"\(right\), got \[0, 2\]$"):
        road.wheel_input(0.1, [0, 2], [0.0, 0.0])


def test_a_wheel_off_a_profile_road_is_refused_beside_a_wheel_at_nan(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text(''.join(f'{a},0.0,0.0\n' for a in range(51)))
    road = make_road({'road': 'profile', 'road_profile': str(path), 'speed': 5.0})
    with pytest.raises(ValueError, match='a wheel at x = 60 m is off the profile road'):
        road.wheel_input(12.0, [0, 0], [math.nan, 0.0])


def test_sine_road_is_a_sine_of_the_road_frequency_in_time():
    road = make_road({'road': 'sine', 'road_amplitude': 0.01, 'road_frequency': 2.0,
                      'speed': 15.0})
    z, zdot = road.wheel_input(0.1, [0, 1], [0.0, 0.0])
    np.testing.assert_allclose(z, 0.01 * math.sin(2 * math.pi * 2.0 * 0.1), rtol=1e-12)
    np.testing.assert_allclose(zdot, 0.01 * 4 * math.pi * math.cos(0.4 * math.pi), rtol=1e-12)


def test_profile_csv_gives_both_tracks_and_refuses_to_run_off_its_end(tmp_path):
    path = tmp_path / 'road.csv'
    x = np.linspace(0.0, 50.0, 501)
    rows = ['distance,left,right'] + [f'{a},{0.01 * math.sin(a)},{-0.01 * math.sin(a)}'
                                      for a in x]
    path.write_text('\n'.join(rows) + '\n')
    road = make_road({'road': 'profile', 'road_profile': str(path), 'speed': 5.0})
    h, slope = road.elevation(1, np.array([1.0, 2.0]))
    np.testing.assert_allclose(h, -0.01 * np.sin([1.0, 2.0]), atol=1e-7)
    np.testing.assert_allclose(slope, -0.01 * np.cos([1.0, 2.0]), atol=1e-5)
    # each wheel on its own track: x = 5 m/s * 0.2 s + lead = 3, 3, 1, 1 m
    z, zdot = road.wheel_input(0.2, [0, 1, 0, 1], [2.0, 2.0, 0.0, 0.0])
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    np.testing.assert_allclose(z, 0.01 * sign * np.sin([3.0, 3.0, 1.0, 1.0]), atol=1e-7)
    np.testing.assert_allclose(zdot, 5.0 * 0.01 * sign * np.cos([3.0, 3.0, 1.0, 1.0]),
                               atol=5e-5)
    with pytest.raises(ValueError, match='a wheel at x = 60 m is off the profile road, which '
                                         'runs from 0 m to 50 m'):
        road.wheel_input(12.0, [0], [0.0])
    with pytest.raises(ValueError, match="road_profile: cannot read '/no/such.csv'"):
        make_road({'road': 'profile', 'road_profile': '/no/such.csv'})
    bad = tmp_path / 'bad.csv'
    bad.write_text('0,0\n1,0\n1,0\n2,0\n')
    with pytest.raises(ValueError, match=r"bad.csv' line 3: distances must increase, got "
                                         r"1.0 m after 1.0 m$"):
        make_road({'road': 'profile', 'road_profile': str(bad)})
    bad.write_text('distance_m,left_m,right_m\n0,0,0\n# a comment\n1,nan,0\n2,0,0\n3,0,0\n')
    with pytest.raises(ValueError, match=r"bad.csv' line 4: left must be finite, got "
                                         r"\['1', 'nan', '0'\] \[m\]$"):
        make_road({'road': 'profile', 'road_profile': str(bad)})


@pytest.mark.parametrize('params, message', [
    ({'road': 'sine', 'road_frequency': -1.0}, 'road_frequency must be positive, got -1.0 Hz'),
    ({'road': 'bump', 'bump_height': -0.1}, 'bump_height must be non-negative, got -0.1 m'),
    ({'road': 'iso8608', 'seed': 1.5}, 'seed must be a non-negative integer, got 1.5'),
    ({'road': 'iso8608', 'road_n_min': 3.0}, 'road_n_min must be positive and below'),
    ({'road': 'iso8608', 'road_length': 10.0}, 'road_length must hold at least one'),
])
def test_road_parameters_are_checked(params, message):
    with pytest.raises(ValueError, match=message):
        make_road(params)
