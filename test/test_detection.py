"""Tests of bearing_health.detection: fault family decision in the squared-envelope spectrum."""

import math

from bearing_health import detection as det
from bearing_health import signal as sig
from bearing_health.bearing import fault_frequencies, preset
import numpy as np
import pytest

FS = 20000.0
SHAFT_HZ = 29.95


def _impulse_train(times_s, n, fs, carrier_hz=4000.0, decay_s=3e-4, amplitudes=None):
    t = np.arange(n) / fs
    out = np.zeros(n)
    for k, t0 in enumerate(times_s):
        i = int(t0 * fs)
        m = min(n - i, int(8 * decay_s * fs))
        if m <= 0:
            continue
        tau = t[:m]
        a = 1.0 if amplitudes is None else amplitudes[k]
        out[i:i + m] += a * np.exp(-tau / decay_s) * np.sin(2 * math.pi * carrier_hz * tau)
    return out


def _spectrum(x):
    w, _ = sig.whiten(x)
    env = sig.squared_envelope(w, FS, (2000.0, 6000.0))
    return sig.envelope_spectrum(env, FS, max_hz=1000.0)


@pytest.fixture(scope='module')
def bearing():
    return preset('6205')


def test_outer_race_comb_with_speed_error(bearing):
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(0)
    n = int(4 * FS)
    true_bpfo = ff.bpfo_hz * 1.007  # 0.7 % speed error
    times = np.cumsum(np.full(500, 1 / true_bpfo) * (1 + 0.01 * rng.standard_normal(500)))
    x = _impulse_train(times, n, FS) + rng.normal(0, 0.2, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ)
    assert found.fault_type == det.OUTER_RACE
    assert abs(found.fundamental_hz / true_bpfo - 1) < 0.002
    assert found.confidence > 0.5


def test_inner_race_comb_with_shaft_modulation_is_not_outer_race(bearing):
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(1)
    n = int(4 * FS)
    times = np.arange(0.01, 4.0, 1 / ff.bpfi_hz)
    # Load-zone modulation at the shaft speed.
    amps = 0.2 + np.clip(np.cos(2 * math.pi * SHAFT_HZ * times), 0, None)
    x = _impulse_train(times, n, FS, amplitudes=amps) + rng.normal(0, 0.1, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ)
    assert found.fault_type == det.INNER_RACE
    assert found.scores[det.INNER_RACE].sidebands_db


def test_noise_only_is_no_fault(bearing):
    x = np.random.default_rng(2).normal(size=int(4 * FS))
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, threshold_db=10.0)
    assert found.fault_type == det.NONE
    assert math.isnan(found.fundamental_hz)


def test_refine_frequency_locates_comb(bearing):
    freqs = np.arange(0, 1000, 0.05)
    f0 = 107.31
    amp = sum(np.exp(-0.5 * ((freqs - k * f0) / 0.1) ** 2) / k for k in range(1, 5))
    assert abs(det.refine_frequency(freqs, amp, 107.0, tolerance=0.01) - f0) < 0.02


def test_comb_fundamental_is_the_comb_not_a_sub_or_superharmonic():
    df = 0.25
    amp = np.random.default_rng(4).rayleigh(1.0, 8000)
    f0 = 107.3
    for k in range(1, 6):
        amp[int(round(k * f0 / df))] += 30.0
    found, score = det.strongest_comb(np.arange(amp.size) * df, amp, 10.0, 300.0)
    assert found == pytest.approx(f0, abs=df)
    assert score > 20.0
    # Noise alone: no comb stands out.
    noise = np.random.default_rng(5).rayleigh(1.0, 8000)
    _, noise_score = det.strongest_comb(np.arange(noise.size) * df, noise, 10.0, 300.0)
    assert noise_score < 10.0


def test_row_medians_ignore_nan_as_numpy():
    rng = np.random.default_rng(5)
    for rows, cols in ((4, 7), (3, 8), (2, 1), (5, 0)):
        values = rng.normal(size=(rows, cols))
        values[rng.random((rows, cols)) < 0.3] = np.nan
        if cols:
            values[0] = np.nan  # an all-NaN row: NaN
            expected = np.array([np.nan] + [np.median(r[~np.isnan(r)]) if np.any(~np.isnan(r))
                                            else np.nan for r in values[1:]])
        else:
            expected = np.full(rows, np.nan)
        assert np.array_equal(det._nanmedian_rows(values), expected, equal_nan=True)
