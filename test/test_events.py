"""Tests of bearing_health.events on physics-built synthetic spall signals."""

from bearing_health import events as ev
from bearing_health.errors import SignalError
from estimator_synthetic import spall_signal
import numpy as np
import pytest

FS = 51200.0
PASS_HZ = 107.5
PIVOT_S = 1.5e-4


OPTIONS = ev.EventOptions(pivot_s=PIVOT_S)


@pytest.mark.parametrize('gap_s', [3e-4, 6e-4, 2e-3, 5e-3])
def test_gap_from_de_stress_onset_to_impact(gap_s):
    x, entries, exits = spall_signal(FS, 1.0, PASS_HZ, gap_s, PIVOT_S, snr_db=10.0, seed=4)
    events = ev.detect_events(x, FS, 1.0 / PASS_HZ, OPTIONS)
    # The entry marker is the de-stress onset (the element centre at the entry edge).
    # Measured: with the band kernel's lead added back, the exit onset of this clean single
    # impulse is read 0.03-0.05 ms early, the gap 0.02-0.05 ms short.
    assert gap_s - 0.07e-3 < events.gap_s < gap_s + 4.0 / FS
    assert events.passes_used >= 0.9 * len(exits)
    matched = [np.min(np.abs(exits - t)) for t in events.exit_times_s]
    assert np.median(matched) < 0.06e-3
    matched = [np.min(np.abs(entries - t)) for t in events.entry_times_s if np.isfinite(t)]
    assert np.median(matched) < 0.1 * gap_s + 4.0 / FS


def test_robust_to_missing_passes_and_slip():
    x, _, exits = spall_signal(FS, 1.0, PASS_HZ, 1e-3, PIVOT_S, slip=0.02, snr_db=6.0,
                               seed=5, missing=0.3)
    events = ev.detect_events(x, FS, 1.0 / PASS_HZ, OPTIONS)
    assert 1e-3 - 0.04e-3 < events.gap_s < 1e-3 + 4.0 / FS
    assert events.exit_times_s.size <= len(exits) + 2
    assert events.passes_used < events.passes_expected


def test_noise_alone_or_low_rate_raises_signal_error():
    noise = np.random.default_rng(0).normal(size=int(FS))
    with pytest.raises(SignalError):
        ev.detect_events(noise, FS, 1.0 / PASS_HZ)
    x, _, _ = spall_signal(FS, 1.0, PASS_HZ, 1e-3, PIVOT_S)
    with pytest.raises(SignalError, match='too low'):
        ev.detect_events(x[::40], FS / 40, 1.0 / PASS_HZ)
