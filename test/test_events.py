"""Tests of bearing_health.events on physics-built synthetic spall signals."""

from bearing_health import coherent_mean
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


def _ringing(n, at, fs_hz=FS, f_hz=15000.0, decay_s=2e-4):
    """Return a decaying 15 kHz impulse response starting at fractional sample ``at``."""
    t = (np.arange(n) - at) / fs_hz
    return np.exp(-np.clip(t, 0.0, None) / decay_s) * np.sin(2 * np.pi * f_hz * t) * (t >= 0)


def test_fractional_delays_recover_sub_sample_shifts():
    rng = np.random.default_rng(7)
    true = rng.uniform(-2.0, 2.0, 30)
    centres = 200 + 400 * np.arange(true.size)
    x = np.zeros(centres[-1] + 400)
    for c, d in zip(centres, true):
        x += _ringing(x.size, c + d)
    x += rng.normal(0.0, 0.05, x.size)
    delays = coherent_mean.fractional_delays(x, centres, 16, 48)
    # Delays are relative (median 0): compare after removing the median of the truth.
    assert np.max(np.abs(delays - (true - np.median(true)))) < 0.15


def _hump(i, onset, pivot_n):
    u = np.clip((i - onset) / pivot_n, 0.0, 1.0)
    return u * np.sqrt(1.0 - u * u)


def _hump_ensemble(onset, pivot_n, size=600, noise=0.02, ripple=0.0, seed=3):
    """
    Return the coherent-mean spectrum of a whitened de-stress hump starting at ``onset``.

    The hump u sqrt(1 - u^2) (the load rate over the entry corner) is followed by the swing
    back of opposite sign that a whitened (zero-mean) signal shows after it.
    """
    rng = np.random.default_rng(seed)
    i = np.arange(size)
    y = _hump(i, onset, pivot_n) - 0.5 * _hump(i, onset + 1.5 * pivot_n, 2 * pivot_n)
    y += ripple * np.sin(2 * np.pi * i / 37.0)
    y += rng.normal(0.0, noise, size)
    return np.fft.rfft(y), size


@pytest.mark.parametrize('pivot_n', [5, 12, 40])
def test_coherent_entry_reads_the_de_stress_onset(pivot_n):
    # As the estimator calls it: high-pass edge at the entry band's lower edge, 0.05 x
    # (2 / pivot).
    spec, size = _hump_ensemble(400.3, pivot_n)
    entry = coherent_mean.coherent_entry(spec, size, slice(0, size), FS, 0.1 * FS / pivot_n,
                                         0, 400 + 3 * pivot_n, pivot_n / FS)
    # (A 40-sample pivot reads 1.0 sample early, 2.5 % of the pivot: 0.9 before the edges were
    # read over the level ahead of the hump.)
    assert entry == pytest.approx(400.3, abs=max(1.0, 0.03 * pivot_n))


def test_coherent_entry_ignores_a_clean_ripple_and_refuses_without_a_hump():
    # A noise-free record's own small ripple is no de-stress (the noise floor is floored at a
    # share of the largest excursion).
    spec, size = _hump_ensemble(400.0, 10, noise=0.0, ripple=0.005)
    entry = coherent_mean.coherent_entry(spec, size, slice(0, size), FS, 200.0, 0, 410, 10 / FS)
    assert entry == pytest.approx(400.0, abs=1.0)
    flat = np.fft.rfft(np.random.default_rng(1).normal(0.0, 1.0, 600))
    with pytest.raises(SignalError):
        coherent_mean.coherent_entry(flat, 600, slice(0, 600), FS, 200.0, 0, 410, 10 / FS)


def test_coherent_entry_finds_a_shallow_long_de_stress_before_its_swing():
    # A long de-stress under the detection level (its peak 2.25 noise deviations a sample),
    # ended by a strong swing of the other sign (as the simulator shows at high load): the
    # entry is the shallow hump's onset. Over 20 noise draws the check reads it within a
    # quarter pivot in 9 (one seed alone had passed as this test; the others read the swing,
    # a pivot late); without the check, 2. At 4.5 deviations the hump stands on its own.
    i = np.arange(700)
    pivot_n = 40
    right = {True: 0, False: 0}
    for seed in range(20):
        y = (0.045 * _hump(i, 400.0, pivot_n) - 0.4 * _hump(i, 400.0 + pivot_n, pivot_n)
             + 0.2 * _hump(i, 400.0 + 2 * pivot_n, 2 * pivot_n))  # zero mean, as whitened
        y += np.random.default_rng(seed).normal(0.0, 0.01, i.size)
        args = (np.fft.rfft(y), i.size, slice(0, i.size), FS, 0.1 * FS / pivot_n, 0,
                400 + 3 * pivot_n, pivot_n / FS)
        for check in (True, False):
            entry = coherent_mean.coherent_entry(*args, broad_check=check)
            right[check] += abs(entry - 400.0) <= 0.25 * pivot_n
    assert right[True] >= 8 and right[True] >= 3 * right[False]


def test_arrivals_split_at_valleys_under_the_level_or_half_the_peak():
    energy = np.array([0, 5, 9, 5, 0.5, 0, 20, 60, 45, 58, 100, 40, 39, 100.0])
    parts = ev._arrivals(energy, 0.5, energy.size - 1, level=1.0)
    # 9 then a dip under the level; 60 -> 45 (above half) stays one arrival; 100 -> 40 splits.
    assert [round(p[1]) for p in parts] == [9, 100, 100]
    assert parts[1][0] == pytest.approx(5.05)  # rises through the level between 5 and 6
    assert parts[2][2] == pytest.approx(39.0)  # after a valley: through the valley's own level


def _kernel_burst(peaks, size=256):
    """Squared envelope of impulses (index, power) through the 6.4-25.6 kHz timing band."""
    kernel = ev._band_kernel(1 << 12, FS, (6400.0, 25600.0))
    mid = kernel.size // 2
    i = np.arange(size)
    out = np.full(size, 1e-6)
    for at, power in peaks:
        out += power * kernel[np.clip(mid + i - at, 0, kernel.size - 1)]
    return out, kernel


def _first_real_onset(energy, kernel, level, stop):
    onset = ev._burst_onset(energy, 0, stop, level, 10)
    parts = ev._arrivals(energy, onset, stop, level)
    burst = ev._Burst(energy, stop, 0.0, kernel, 1.0, True, parts)
    return onset, parts[ev._past_sidelobes(burst, parts)][0]


def test_a_kernel_sidelobe_is_no_onset_but_a_first_touch_is():
    energy, kernel = _kernel_burst([(120, 100.0)])
    level = 0.01 * 100.0
    onset, start = _first_real_onset(energy, kernel, level, 120)
    assert onset < 115  # the sidelobe (3 % five samples early) crosses the level
    assert 115.5 < start < 117  # the main lobe's own crossing
    # A real first touch, 20 % of the burst six samples earlier, is kept.
    energy, kernel = _kernel_burst([(114, 20.0), (120, 100.0)])
    _, start = _first_real_onset(energy, kernel, level, 120)
    assert 110 < start < 114


def test_the_release_transient_is_skipped_only_where_the_path_model_puts_it():
    energy, kernel = _kernel_burst([(100, 5.0), (110, 100.0)], size=160)
    level = 0.5
    onset = ev._burst_onset(energy, 0, 110, level, 20)
    burst = ev._Burst(energy, 110, 1e-6, kernel, 1.0, True,
                      ev._arrivals(energy, onset, 110, level))
    assert ev._exit_onset(burst, 0) == pytest.approx(100.0, abs=1.0)
    # The element leaves the entry corner 10 samples after an entry at 90: skip that arrival.
    moved = ev._past_release(0, ev._exit_onset(burst, 0), 90.0, burst, 10.0)
    assert moved[1] is None
    assert ev._exit_onset(burst, *moved) == pytest.approx(110.0, abs=1.0)
    # Released much later by the model: the early arrival is the exit contact, kept.
    assert ev._past_release(0, ev._exit_onset(burst, 0), 90.0, burst, 30.0) == (0, None)
    # ...unless it opens at the de-stress onset itself: the de-stress's own high-frequency
    # content (a short pivot), weaker than the exit that follows.
    moved = ev._past_release(0, ev._exit_onset(burst, 0), 99.0, burst, 30.0)
    assert ev._exit_onset(burst, *moved) == pytest.approx(110.0, abs=1.0)


def test_the_release_window_runs_from_the_outer_contacts_pivot_to_the_model():
    energy, kernel = _kernel_burst([(101, 5.0), (110, 100.0)], size=160)
    onset = ev._burst_onset(energy, 0, 110, 0.5, 20)
    burst = ev._Burst(energy, 110, 1e-6, kernel, 1.0, True,
                      ev._arrivals(energy, onset, 110, 0.5))
    exit_i = ev._exit_onset(burst, 0)
    # Entry at 90: the model releases at 20 samples, the outer contact's pivot at 11 (where a
    # ring that does not follow lets the element go): the arrival at 101 is the release.
    assert ev._past_release(0, exit_i, 90.0, burst, 20.0) == (0, None)
    moved = ev._past_release(0, exit_i, 90.0, burst, 20.0, 11.0)
    assert ev._exit_onset(burst, *moved) == pytest.approx(110.0, abs=1.0)
    # Before the window's start (pivot 16, tolerance 4): an exit contact, kept.
    assert ev._past_release(0, exit_i, 90.0, burst, 20.0, 16.0) == (0, None)


def test_an_arrival_merged_in_the_release_windows_early_part_is_kept():
    # The first arrival at 101 merges with 105 and 109; entry at 90, the model's release at 14
    # samples (tolerance 2.8) misses it, the outer contact's pivot (11) reaches it. Merged,
    # it may be a short spall's first touch at heavy load: kept, as without the window.
    burst = _merged_burst([(101, 10.0), (105, 40.0), (109, 100.0)], True)
    assert len(burst.parts) == 1
    exit_i = ev._exit_onset(burst, 0)
    assert ev._past_release(0, exit_i, 90.0, burst, 14.0, 11.0) == (0, None)
    assert ev._past_release(0, exit_i, 90.0, burst, 14.0) == (0, None)


def test_a_release_merged_with_the_exit_is_skipped_to_the_first_impulse_after_it():
    # The release at 100 and the first touch at 104 under one arrival (no valley).
    burst = _merged_burst([(100, 10.0), (104, 40.0), (108, 100.0)], True)
    assert len(burst.parts) == 1
    assert ev._exit_onset(burst, 0) == pytest.approx(100.0, abs=0.5)
    k, after = ev._past_release(0, ev._exit_onset(burst, 0), 90.0, burst, 10.0)
    assert (k, after) == (0, pytest.approx(102.0))
    assert ev._exit_onset(burst, k, after) == pytest.approx(104.0, abs=0.5)
    # A "release" stronger than all that follows is the exit contact itself: kept.
    burst = _merged_burst([(100, 100.0), (104, 40.0)], True, stop=100)
    moved = ev._past_release(0, ev._exit_onset(burst, 0), 90.0, burst, 10.0)
    assert ev._exit_onset(burst, *moved) == pytest.approx(100.0, abs=0.5)


def _merged_burst(peaks, deconvolve, level=4.0, stop=None):
    energy, kernel = _kernel_burst(peaks, size=160)
    stop = max(at for at, _ in peaks) if stop is None else stop
    onset = ev._burst_onset(energy, 0, stop, level, 20)
    return ev._Burst(energy, stop, 1e-6, kernel, 1.0, deconvolve,
                     ev._arrivals(energy, onset, stop, level))


def test_a_light_first_touch_merged_with_its_bounce_is_read_at_its_own_time():
    # One impulse: the onset plus the kernel lead is the impulse, either way.
    for deconvolve in (False, True):
        assert ev._exit_onset(_merged_burst([(104, 100.0)], deconvolve), 0) == \
            pytest.approx(104.0, abs=0.3)
    # A touch at 1/10 of the power 3 samples before the bounce: one arrival (no valley).
    peaks = [(101, 10.0), (104, 100.0)]
    assert len(_merged_burst(peaks, True).parts) == 1
    assert ev._exit_onset(_merged_burst(peaks, True), 0) == pytest.approx(101.0, abs=0.5)
    # Without the deconvolution the edge's slow climb still says the onset level is a larger
    # share of a weaker first impulse than of the peak: a smaller lead, an earlier reading.
    burst = _merged_burst(peaks, False)
    onset, peak, level = burst.parts[0]
    share = ev._first_impulse_fraction(burst, 0)
    assert share > (level - burst.base) / (peak - burst.base)
    assert ev._exit_onset(burst, 0) < 104.0


def test_deconvolution_finds_the_impulses_above_the_threshold_only():
    burst = _merged_burst([(90, 3.0), (101, 10.0), (104, 100.0)], True)
    found = sorted(ev._impulses(burst, 80.0, 5.0))
    assert [t for t, _ in found] == pytest.approx([101.0, 104.0], abs=0.3)
    assert [p for _, p in found] == pytest.approx([10.0, 100.0], rel=0.1)
    assert sorted(ev._impulses(burst, 80.0, 1.0))[0][0] == pytest.approx(90.0, abs=0.3)


def test_arrivals_stop_at_stop_and_step_over_nan():
    # A valley with no rise before stop (the last index) is one arrival, read to stop only.
    parts = ev._arrivals(np.array([0, 5, 9, 5, 0.5, 0, 0.6, 0.3]), 0.5, 7, level=1.0)
    assert parts == [(0.5, 9.0, 1.0)]
    parts = ev._arrivals(np.array([0, 5, np.nan, 5, 0.5, 0, 20, 30.0]), 0.5, 7, level=1.0)
    assert len(parts) == 2 and parts[1][1] == 30.0


def test_an_empty_band_is_refused_with_its_range():
    with pytest.raises(SignalError, match='empty event band'):
        ev._band_kernel(256, 1000.0, (600.0, 700.0))


def test_train_located_off_the_high_band_burst_moves_onto_it():
    period = 200
    energy = np.ones(20 * period)
    located = np.arange(1, 19) * period + 0.3
    energy[located.astype(int)] += 2.0  # what the kurtogram band found: weak up here
    energy[located.astype(int) + 30] += 100.0  # the re-stress, 30 samples later
    moved = ev._onto_high_band_burst(located, energy, period, 5)
    np.testing.assert_allclose(moved, located + 30.0)
    # A train on its own burst (the exit a few samples off the located peak) stays put.
    energy[located.astype(int) + 3] += 50.0
    np.testing.assert_array_equal(ev._onto_high_band_burst(located, energy, period, 5),
                                  located)


def test_a_floor_landing_before_the_exit_burst_is_found_but_no_sidelobe_of_it():
    # A landing (power 20) 50 samples before an exit burst (100) at 120.
    burst = _merged_burst([(70, 20.0), (120, 100.0)], True, level=1.0)
    landing = ev._floor_landing(burst, 40.0, 112.0, 1.0)
    assert 66.0 < landing < 70.0
    # Nothing there: the exit burst's own kernel spread ahead is no landing.
    burst = _merged_burst([(120, 100.0)], True, level=1.0)
    assert burst.energy[115] > 1.0  # the spread does cross the level before the window ends
    assert ev._floor_landing(burst, 40.0, 117.0, 1.0) is None
    # A landing under the level is not read.
    burst = _merged_burst([(70, 0.5), (120, 100.0)], True, level=1.0)
    assert ev._floor_landing(burst, 40.0, 112.0, 1.0) is None


def test_an_empty_landing_window_reads_no_landing():
    burst = _merged_burst([(70, 20.0), (120, 100.0)], True, level=1.0)
    assert ev._floor_landing(burst, 90.0, 80.0, 1.0) is None  # window closed (lo > hi)
    # A window reaching past the burst's peak stops there.
    assert ev._floor_landing(burst, 100.0, 200.0, 1.0) is None


def test_a_window_opening_in_the_previous_ring_down_starts_where_it_has_died():
    quiet = np.full(200, 1.0)
    assert ev._ring_down_end(quiet, 0, 200, 10) == 0  # nothing rings: the window's start
    ringing = quiet.copy()
    ringing[:60] = 100.0 * np.exp(-np.arange(60) / 8.0) + 1.5  # decays, then the floor
    end = ev._ring_down_end(ringing, 0, 200, 10)
    assert 10 < end <= 30 and np.all(ringing[end:] <= 10.0 * np.median(ringing))
    # A beat that dips under the level on the way does not end it.
    beating = ringing.copy()
    beating[:60] *= 1.0 + 0.99 * np.cos(np.arange(60) * 2.0 * np.pi / 12.0)
    assert beating[6] < np.median(beating)  # a dip to the floor inside the ring-down
    assert ev._ring_down_end(beating, 0, 200, 10) >= end


def test_an_impact_at_the_entry_reading_is_no_de_stress():
    # An arrival (power 20) at an entry reading 50 samples before the exit burst: an impact.
    burst = _merged_burst([(70, 20.0), (120, 100.0)], True, level=1.0)
    assert ev._impact_at(burst, 70.0, 6, 1.0, 0, 112.0)
    # The window's start bounds the look back (the previous pass's tail lies before it).
    assert not ev._impact_at(burst, 60.0, 6, 1.0, 62, 112.0)
    assert not ev._impact_at(burst, float('nan'), 6, 1.0, 0, 112.0)
    # Nothing in the timing band there (a smooth de-stress): no impact.
    burst = _merged_burst([(120, 100.0)], True, level=1.0)
    assert not ev._impact_at(burst, 70.0, 6, 1.0, 0, 112.0)
    # Only the exit burst's own spread near a reading just before it: no impact either.
    assert not ev._impact_at(burst, 110.0, 6, 1.0, 0, 117.0)


def test_a_train_on_the_entry_moves_onto_the_exit_burst_beyond_the_window_after_it():
    # The kurtogram's band held the de-stress's mode: the train sat on the entries, and the
    # exit burst 40 samples later lay inside the check's reach (45) but past the window that
    # the exit is looked for in (21 after the impact): it stayed, and the exit was read on
    # the entry's own response (a 1 ms gap read 0.23-0.47 ms).
    period_n, n_passes = 400, 30
    energy = np.full(period_n * (n_passes + 2), 1.0)
    entries = period_n * np.arange(1, n_passes + 1)
    energy[entries] += 5.0
    energy[entries + 40] += 200.0
    moved = ev._onto_high_band_burst(entries.astype(float), energy, period_n, 45, 21)
    assert np.allclose(moved, entries + 40)
    # Within the window after the impact, the train stays (the exit onset is read there).
    kept = ev._onto_high_band_burst(entries.astype(float), energy, period_n, 45, 45)
    assert np.allclose(kept, entries)
