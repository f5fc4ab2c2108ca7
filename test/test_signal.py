"""Tests of bearing_health.signal: checks, AR whitening, kurtogram, envelopes, speed."""

import math

from bearing_health import signal as sig
from bearing_health.errors import SignalError
import numpy as np
import pytest
from scipy import fft as sp_fft
from scipy import signal as sps


def test_check_signal_rejects_bad_input():
    fs = 1000.0
    good = np.random.default_rng(0).normal(size=2000)
    assert sig.check_signal(good, fs).dtype == np.float64
    with pytest.raises(SignalError, match='non-finite'):
        sig.check_signal(np.r_[good, np.nan], fs)
    with pytest.raises(SignalError, match='constant'):
        sig.check_signal(np.full(2000, 3.0), fs)
    with pytest.raises(SignalError, match='clipped'):
        sig.check_signal(np.clip(good, -0.5, 0.5), fs)
    with pytest.raises(SignalError, match='at least'):
        sig.check_signal(good[:10], fs)
    with pytest.raises(SignalError, match='sample rate'):
        sig.check_signal(good, 0.0)
    with pytest.raises(SignalError, match='one channel'):
        sig.check_signal(np.stack([good, 0.5 * good], axis=1), fs)  # not interleaved
    assert sig.check_signal(good[:, None], fs).shape == good.shape  # a single column is one
    with pytest.raises(SignalError, match='real numbers'):
        sig.check_signal(good + 1j * good, fs)
    with pytest.raises(SignalError, match='real numbers'):
        sig.check_signal(None, fs)
    with pytest.raises(SignalError, match='overflow'):
        sig.check_signal(1e200 * good, fs)


def test_ar_fit_recovers_known_model_and_whitens():
    rng = np.random.default_rng(1)
    e = rng.normal(size=40000)
    a = [1.0, -1.6, 0.9]  # a resonant AR(2)
    x = sps.lfilter([1.0], a, e)
    model = sig.fit_ar(x, max_order=30)
    assert 2 <= model.order <= 8  # AIC picks a low order for an AR(2)
    residual, _ = sig.whiten(x, model)
    assert np.allclose(model.coefficients[1:3], a[1:], atol=0.05)
    # Whitened: the residual's normalised autocorrelation vanishes beyond lag 0.
    r = sig.autocorrelation(residual[100:], 5)
    assert np.all(np.abs(r[1:] / r[0]) < 0.03)
    assert abs(np.var(residual[100:]) - 1.0) < 0.05


def test_kurtogram_finds_the_impulsive_band():
    fs = 48000.0
    rng = np.random.default_rng(2)
    n = 48000
    x = rng.normal(size=n)
    impulses = np.zeros(n)
    impulses[::480] = 30.0
    sos = sps.butter(4, [9000, 11000], btype='band', fs=fs, output='sos')
    x += sps.sosfilt(sos, impulses)
    kurt = sig.fast_kurtogram(x, fs, max_level=5)
    lo, hi = kurt.band_hz
    assert lo < 10000 < hi and hi - lo <= 12000
    assert kurt.best_kurtosis > 1.0
    # Gaussian noise alone: kurtosis of the complex envelope near 0 everywhere.
    noise = sig.fast_kurtogram(rng.normal(size=n), fs, max_level=4)
    assert abs(noise.best_kurtosis) < 0.3


def test_squared_envelope_of_modulated_carrier():
    fs = 20000.0
    t = np.arange(20000) / fs
    x = (1.0 + 0.5 * np.cos(2 * math.pi * 37.0 * t)) * np.cos(2 * math.pi * 3000.0 * t)
    env = sig.squared_envelope(x, fs, (2000.0, 4000.0))
    expected = (1.0 + 0.5 * np.cos(2 * math.pi * 37.0 * t)) ** 2
    assert np.allclose(env[1000:-1000], expected[1000:-1000], rtol=0.02, atol=0.02)
    freqs, amp = sig.envelope_spectrum(env, fs, max_hz=200.0)
    assert abs(freqs[np.argmax(amp)] - 37.0) < 1.0


def test_the_decimated_squared_envelope_has_the_full_rate_envelope_spectrum():
    rng = np.random.default_rng(4)
    fs, n = 20000.0, 30000
    x = rng.normal(size=n)
    x[::173] += 15.0  # an impulse train at 115.6 Hz
    spectrum = sp_fft.rfft(x)
    for band in ((2000.0, 3000.0), (1000.0, 9000.0), (6000.0, 6300.0)):
        full = sig.envelope_spectrum(sig.squared_envelope_rfft(spectrum, n, fs, band), fs, 600.0)
        env, rate = sig.squared_envelope_decimated(spectrum, n, fs, band, 600.0)
        assert rate < fs and env.size == round(n * rate / fs)
        freqs, amp = sig.envelope_spectrum(env, rate, 600.0)
        np.testing.assert_array_equal(freqs, full[0])
        np.testing.assert_allclose(amp, full[1], atol=1e-3 * full[1].max())
    # Every positive frequency: nothing to gain, the full-rate envelope itself.
    env, rate = sig.squared_envelope_decimated(spectrum, n, fs, None, 600.0)
    assert rate == fs
    np.testing.assert_array_equal(env, sig.squared_envelope_rfft(spectrum, n, fs))


def test_band_bins_count_as_a_search_of_the_bin_frequencies():
    # The band edges count bins without an array of their frequencies: the same products,
    # so the same bins as numpy's search, on and off the bin frequencies.
    rng = np.random.default_rng(3)
    for n, fs_hz in ((51200, 51200.0), (48000, 48000.0), (12345, 25600.0), (7, 1000.0)):
        size = n // 2 + 1
        freqs = np.arange(size) * (fs_hz / n)
        edges = list(rng.uniform(-5.0, fs_hz, 200)) + list(freqs[rng.integers(0, size, 50)])
        edges += [0.0, 0.5 * fs_hz, fs_hz / 8.0, math.nan, math.inf, -math.inf]
        for f_hz in edges:
            found = np.searchsorted(freqs, f_hz, side='right')
            assert sig._bins_up_to(size, fs_hz / n, f_hz) == found


def test_squared_envelope_of_any_complex_precision():
    # The in-place sum of squares is for contiguous complex128 temporaries; others as |c|^2.
    c = sp_fft.ifft(np.arange(1, 513, dtype=np.complex64).reshape(2, 256), axis=1)
    assert np.allclose(sig._power(c.copy()), np.abs(c) ** 2)
    strided = (np.arange(8) * (1.0 + 1.0j))[::2]  # a view: left as it is
    expected = np.abs(strided) ** 2
    assert np.allclose(sig._power(strided), expected)
    assert np.allclose(np.abs(strided) ** 2, expected)
    spectrum = sp_fft.rfft(np.random.default_rng(0).standard_normal(4096).astype(np.float32))
    single = sig.fast_kurtogram(np.zeros(4096), 1000.0, spectrum=spectrum)
    double = sig.fast_kurtogram(np.zeros(4096), 1000.0, spectrum=spectrum.astype(np.complex128))
    assert single.best_kurtosis == pytest.approx(double.best_kurtosis)


def test_glitch_repair_touches_only_isolated_spikes_above_the_signal():
    rng = np.random.default_rng(4)
    # A band-limited impulsive signal: decaying 12 kHz bursts over noise, sampled at 51.2 kHz.
    n = 51200
    x = rng.normal(0.0, 0.1, n)
    t = np.arange(400) / 51200.0
    for start in range(300, n - 400, 4765):
        x[start:start + 400] += 8.0 * np.exp(-t / 2e-4) * np.sin(2 * math.pi * 12e3 * t)
    same, count = sig.repair_glitches(x)
    assert count == 0 and same is x
    spiked = x.copy()
    spiked[[5000, 20001]] = [40.0, -35.0]
    repaired, count = sig.repair_glitches(spiked)
    assert count == 2
    assert repaired[5000] == pytest.approx(0.5 * (x[4999] + x[5001]))
    assert np.array_equal(np.delete(repaired, [5000, 20001]), np.delete(x, [5000, 20001]))
    # A spike no higher than twice the signal's own peaks is left (an under-sampled impact can
    # stand alone too), and so are the ends and a constant signal.
    lower = x.copy()
    lower[5000] = 1.5 * np.abs(x).max()
    assert sig.repair_glitches(lower)[1] == 0
    ends = x.copy()
    ends[[0, -1]] = 100.0
    assert sig.repair_glitches(ends)[1] == 0
    assert sig.repair_glitches(np.ones(100))[1] == 0


def test_a_tiny_but_varying_signal_is_not_called_constant():
    x = 1e-16 * np.random.default_rng(5).normal(size=4096)
    assert sig.check_signal(x, 51200.0).size == 4096
    with pytest.raises(SignalError, match='constant'):
        sig.check_signal(np.full(4096, 3.0), 51200.0)
    # Under 1e-30 (the 1e100 ceiling's mirror) it is a dead channel: at 1e-40 the whitening
    # had read a spall as a healthy bearing.
    with pytest.raises(SignalError, match='dead channel'):
        sig.check_signal(1e-24 * x, 51200.0)


def test_glitch_repair_beyond_the_screen_on_quantised_data_and_real_impacts():
    rng = np.random.default_rng(6)
    x = rng.normal(0.0, 1.0, 51200)
    many = x.copy()
    at = np.arange(40) * 1000 + 500
    many[at] = 80.0  # (40 glitches: more than the 32 samples first screened)
    assert sig.repair_glitches(many)[1] == 40
    # Quantised data (a MAD of 0): a lone count among zeros is no glitch while other samples
    # reach it; one 40 counts out is.
    counts = np.round(rng.normal(0.0, 0.3, 51200))
    counts[1000:1005] = [0.0, 0.0, 1.0, 0.0, 0.0]
    assert sig.repair_glitches(counts)[1] == 0
    counts[1002] = 40.0
    assert sig.repair_glitches(counts)[1] == 1
    # A single impact at a sub-sample time through a 0.45 fs anti-alias filter is nearly one
    # sample (neighbours a tenth of it): not a glitch unless twice every other sample.
    taps = np.sinc(0.9 * (np.arange(-32, 33) - 0.3)) * np.hanning(65)
    impact = np.zeros(51200)
    impact[20000:20065] = 30.0 * taps / taps.max()
    assert sig.repair_glitches(0.1 * x + impact + np.roll(impact, 9000))[1] == 0
