"""Which exit the entry keeps time with (bearing_health.element_jitter, physics.md A4)."""

import math

from bearing_health import signal as sig
from bearing_health.aliasing import decide_aliasing
from bearing_health.bearing import fault_frequencies, preset
from bearing_health.element_jitter import entry_alignment, LONGER_DB
from bearing_health.events import detect_events, EventOptions
from estimator_synthetic import spall_signal
import numpy as np
import pytest

FS = 51200.0
PASS_HZ = 107.5
PERIOD = 1.0 / PASS_HZ


def _contrast(x, exits, gap_s):
    whitened, _ = sig.whiten(x)
    return entry_alignment(whitened, FS, exits, gap_s, 3e-4 + 0.05 * PERIOD, 3e-4)


@pytest.mark.parametrize('seed', [1, 2])
@pytest.mark.parametrize('gap_periods', [0.3, 0.6, 0.85])
def test_an_entry_within_one_spacing_keeps_time_with_its_own_exit(gap_periods, seed):
    x, _, exits = spall_signal(gap_s=gap_periods * PERIOD, slip=0.01, seed=seed)
    reading = _contrast(x, exits, gap_periods * PERIOD)
    assert reading.contrast_db > LONGER_DB
    assert reading.passes > 90


@pytest.mark.parametrize('seed', [1, 2])
@pytest.mark.parametrize('gap_periods', [1.25, 1.4, 1.7])
def test_a_longer_spall_entry_keeps_time_with_the_next_exit(gap_periods, seed):
    # Each pass's entry and exit belong to one element; beyond one spacing the last entry
    # before an exit is the next element's, whose exit follows one period later.
    x, _, exits = spall_signal(gap_s=gap_periods * PERIOD, slip=0.01, seed=seed)
    reading = _contrast(x, exits, (gap_periods - 1.0) * PERIOD)
    assert reading.contrast_db < -LONGER_DB
    assert reading.coherence_next * reading.passes > 4.0


def test_a_slip_too_small_to_smear_the_entry_gives_no_vote():
    # 0.05 % of a period: a fraction of a sample at 51.2 kHz, so both alignments add up.
    for gap_periods in (0.6, 1.4):
        x, _, exits = spall_signal(gap_s=gap_periods * PERIOD, slip=0.0005, seed=3)
        reading = _contrast(x, exits, (gap_periods % 1.0) * PERIOD)
        assert abs(reading.contrast_db) < LONGER_DB
        assert not reading.keeps_time_with_next


def test_a_wander_common_to_all_elements_never_reads_as_the_next_exit():
    # A varying cage speed moves every event alike (no element's own jitter): the own exit is
    # then always the nearer in time, so the next exit's alignment is never the better one.
    rng = np.random.default_rng(5)
    for gap_periods in (0.3, 0.6, 0.85, 1.25, 1.4, 1.7):
        x, _, exits = spall_signal(gap_s=gap_periods * PERIOD, slip=0.0, seed=4)
        t = np.arange(x.size) / FS
        knots = np.arange(0.0, t[-1] + PERIOD, PERIOD)
        wander = np.cumsum(rng.normal(0.0, 0.01 * PERIOD, knots.size))
        warp = np.interp(t, knots, wander)
        warped = np.interp(t + warp, t, x)  # an event at s now shows at s - warp
        moved = exits - np.interp(exits, knots, wander)
        reading = _contrast(warped, moved, (gap_periods % 1.0) * PERIOD)
        assert reading.contrast_db > -LONGER_DB, gap_periods


def test_too_few_passes_no_window_or_a_silent_record_give_no_reading():
    x, _, exits = spall_signal(gap_s=0.6 * PERIOD, slip=0.01, seed=1, duration_s=0.08)
    assert _contrast(x, exits, 0.6 * PERIOD) is None
    x, _, exits = spall_signal(gap_s=0.6 * PERIOD, slip=0.01, seed=1)
    whitened, _ = sig.whiten(x)
    assert entry_alignment(whitened, FS, exits, 1e-4, 1e-4, 2e-4) is None
    # A guard over the gap leaves no entry in the window; a silent record, no energy.
    assert entry_alignment(whitened, FS, exits, 1e-3, 1e-3, 1.2e-3) is None
    assert entry_alignment(np.zeros_like(whitened), FS, exits, 1e-3, 1e-3, 2e-4) is None


@pytest.mark.parametrize('pass_hz', [107.3, 107.7])
def test_the_events_read_a_longer_spall_entry_on_the_next_exit(pass_hz):
    period = 1.0 / pass_hz
    gap = 1.4 * period
    x, entries, exits = spall_signal(gap_s=gap, slip=0.01, seed=2, pass_hz=pass_hz)
    events = detect_events(x, FS, period, EventOptions(pivot_s=1.5e-4))
    assert events.diagnostics['entry_aligned_on_next_exit']
    # The aliased gap, to a few samples (the textbook signal reads about 1.5 samples long
    # within one spacing too).
    assert events.gap_s == pytest.approx(gap - period, abs=3.0 / FS)
    # Each entry is the NEXT element's: the true exit paired with it follows the pass's exit
    # by one period.
    read = np.isfinite(events.entry_times_s)
    j = np.abs(events.entry_times_s[read, None] - entries[None, :]).argmin(axis=1)
    assert np.mean(np.abs(entries[j] - events.entry_times_s[read]) < 0.05 * period) > 0.9
    assert np.mean(np.abs(exits[j] - events.exit_times_s[read] - period) < 0.1 * period) > 0.9
    short = detect_events(*spall_signal(gap_s=0.6 * period, slip=0.01, seed=2,
                                        pass_hz=pass_hz)[:1], FS, period,
                          EventOptions(pivot_s=1.5e-4))
    assert not short.diagnostics['entry_aligned_on_next_exit']


@pytest.mark.parametrize('gap_periods', [0.6, 1.4])
def test_the_one_spacing_decision_hears_the_element_jitter(gap_periods):
    bearing = preset('6205')
    shaft_hz = PASS_HZ / fault_frequencies(bearing, 1.0).bpfo_hz
    x, entries, exits = spall_signal(gap_s=gap_periods * PERIOD, slip=0.01, seed=1)
    gap_angle = 2.0 * math.pi / bearing.n_elements * (gap_periods % 1.0)
    decision = decide_aliasing(x, FS, bearing, shaft_hz, 1000.0, gap_angle,
                               exit_times_s=exits, entry_times_s=entries)
    decided_by_jitter = decision.evidence.get('decided_by') == 'element jitter'
    assert decided_by_jitter == (gap_periods > 1.0)
    if decided_by_jitter:
        assert decision.beyond_one_spacing and decision.confidence >= 0.75
        assert decision.evidence['entry_own_over_next_exit_db'] < -LONGER_DB
