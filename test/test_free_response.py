"""Damped-mode readings of short free-response windows (free_response.py): known values."""

import math

from bearing_health.free_response import (dominant_mode, fixed_mode_residuals, has_mode,
                                          parabolic_minimum, segment_modes, spectral_peak_hz,
                                          window_bounds, window_matrix)
import numpy as np

FS_HZ = 10000.0
MODE_HZ = 1480.0
ZETA = 0.03


def _ringing_windows(n_windows=40, window_s=0.004, spacing_s=0.01, noise=0.01, seed=3):
    """Return a damped mode restarted with random amplitude and phase per window, plus noise."""
    rng = np.random.default_rng(seed)
    y = noise * rng.standard_normal(int(n_windows * spacing_s * FS_HZ) + 10)
    w = 2.0 * math.pi * MODE_HZ
    windows = []
    for k in range(n_windows):
        start = k * spacing_s + 0.001
        i0 = int(math.ceil(start * FS_HZ))
        t = np.arange(int(window_s * FS_HZ)) / FS_HZ
        amp, phase = rng.uniform(0.5, 2.0), rng.uniform(0.0, 2.0 * math.pi)
        y[i0:i0 + t.size] += amp * np.exp(-ZETA * w * t) * np.cos(w * math.sqrt(1 - ZETA ** 2)
                                                                  * t + phase)
        windows.append((i0 / FS_HZ, (i0 + t.size) / FS_HZ))
    return y, windows


def test_window_bounds_keeps_only_windows_inside_the_record():
    starts, lengths = window_bounds(100, 1000.0, [(0.01, 0.02), (-0.01, 0.02), (0.09, 0.2),
                                                  (0.05, 0.05)])
    assert starts.tolist() == [10] and lengths.tolist() == [10]


def test_joint_linear_prediction_reads_the_mode_and_its_damping():
    y, windows = _ringing_windows()
    modes = segment_modes(y, FS_HZ, window_bounds(y.size, FS_HZ, windows), 8)
    mode = dominant_mode(modes, 500.0, 4000.0)
    assert mode is not None
    freq_hz, zeta, _ = mode
    assert abs(freq_hz / (MODE_HZ * math.sqrt(1 - ZETA ** 2)) - 1.0) < 0.005
    assert abs(zeta / ZETA - 1.0) < 0.2
    assert has_mode(modes, MODE_HZ, 0.5 * mode[2])
    assert not has_mode(modes, 1.2 * MODE_HZ, 0.5 * mode[2])


def test_no_windows_long_enough_give_no_modes():
    y, windows = _ringing_windows(window_s=0.0008)  # 8 samples: not above order + 2
    assert segment_modes(y, FS_HZ, window_bounds(y.size, FS_HZ, windows), 8) == []


def test_spectral_peak_of_the_windows_near_a_guess():
    y, windows = _ringing_windows(window_s=0.008, spacing_s=0.012, noise=0.0)
    peak = spectral_peak_hz(y, FS_HZ, windows, 1.1 * MODE_HZ)
    assert abs(peak / MODE_HZ - 1.0) < 0.01
    # A guess whose search range (0.8-1.25 x) holds no peak inside: None, not an edge value.
    assert spectral_peak_hz(y, FS_HZ, windows, 2.2 * MODE_HZ) is None


def test_fixed_mode_fit_is_least_at_the_true_frequency_under_two_periods():
    y, windows = _ringing_windows(window_s=0.0012, noise=0.002)  # 1.8 periods a window
    data, mask = window_matrix(y, FS_HZ, windows, 6)
    log_scan = np.linspace(math.log(0.7 * MODE_HZ), math.log(1.3 * MODE_HZ), 61)
    res = fixed_mode_residuals(data, mask, FS_HZ, np.exp(log_scan), ZETA)
    best_hz = math.exp(parabolic_minimum(log_scan, res.sum(axis=0)))
    assert res.shape == (len(windows), log_scan.size)
    assert abs(best_hz / MODE_HZ - 1.0) < 0.01


def test_parabolic_minimum_finds_the_vertex_between_grid_points():
    x = np.linspace(0.0, 1.0, 11)
    assert abs(parabolic_minimum(x, (x - 0.437) ** 2) - 0.437) < 1e-12
    assert parabolic_minimum(x, x) == 0.0  # least value on an edge: the edge
